//! Whole runs (`simulate`), tick-by-tick stepping (`System`) and the control structure without a
//! plant, for a plant or driver written in Python (`Controller`).

use easc_core::control::{LoopController, LoopOutput};
use easc_core::plant::MassDamper;
use easc_core::ports::Position;
use easc_core::sequence::{SequenceController, SequenceFeedback, SequenceOutput};
use easc_core::{
    with_scenario, with_variant, AnyScenario, ScenarioConfig, Summary, System, TickRecord,
};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1};
use pyo3::exceptions::{PyMemoryError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::errors::{core_err, guard};
use crate::scenario::PyScenarioConfig;

/// Names of the time-series columns, in CSV order.
pub const COLUMNS: [&str; 13] = [
    "t",
    "sp",
    "x",
    "x_model",
    "v",
    "F",
    "dH_budget",
    "dH_ex",
    "E_tank",
    "E_kin",
    "E_pot",
    "rate",
    "in_window",
];

/// The summary as a dict with the same keys as `summary.json` (`goal_reached_s` may be None,
/// `ticks` is an int).
pub fn summary_dict<'py>(py: Python<'py>, s: &Summary) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in s.fields() {
        match (k, v) {
            ("ticks", _) => d.set_item(k, s.ticks)?,
            (_, Some(x)) => d.set_item(k, x)?,
            (_, None) => d.set_item(k, py.None())?,
        }
    }
    Ok(d)
}

fn per_dof<'py, const N: usize>(
    py: Python<'py>,
    trace: &[TickRecord<N>],
    f: impl Fn(&TickRecord<N>) -> [f64; N],
) -> Bound<'py, PyAny> {
    if N == 1 {
        trace
            .iter()
            .map(|r| f(r)[0])
            .collect::<Vec<f64>>()
            .into_pyarray(py)
            .into_any()
    } else {
        let mut a = Array2::<f64>::zeros((trace.len(), N));
        for (i, r) in trace.iter().enumerate() {
            let v = f(r);
            for j in 0..N {
                a[[i, j]] = v[j];
            }
        }
        a.into_pyarray(py).into_any()
    }
}

fn scalar<'py, const N: usize>(
    py: Python<'py>,
    trace: &[TickRecord<N>],
    f: impl Fn(&TickRecord<N>) -> f64,
) -> Bound<'py, PyArray1<f64>> {
    trace.iter().map(f).collect::<Vec<f64>>().into_pyarray(py)
}

/// The time series as a dict of NumPy arrays (per-DOF signals are `(ticks,)` for one DOF and
/// `(ticks, N)` otherwise).
pub fn columns<'py, const N: usize>(
    py: Python<'py>,
    trace: &[TickRecord<N>],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("t", scalar(py, trace, |r| r.t))?;
    d.set_item("sp", per_dof(py, trace, |r| r.sp))?;
    d.set_item("x", per_dof(py, trace, |r| r.x))?;
    d.set_item("x_model", per_dof(py, trace, |r| r.x_model))?;
    d.set_item("v", per_dof(py, trace, |r| r.v))?;
    d.set_item("F", per_dof(py, trace, |r| r.f))?;
    d.set_item("dH_budget", scalar(py, trace, |r| r.dh_budget))?;
    d.set_item("dH_ex", scalar(py, trace, |r| r.dh_ex))?;
    d.set_item("E_tank", scalar(py, trace, |r| r.e_tank))?;
    d.set_item("E_kin", scalar(py, trace, |r| r.e_kin))?;
    d.set_item("E_pot", scalar(py, trace, |r| r.e_pot))?;
    d.set_item("rate", scalar(py, trace, |r| r.rate))?;
    let w: Vec<bool> = trace.iter().map(|r| r.in_window).collect();
    d.set_item("in_window", w.into_pyarray(py))?;
    Ok(d)
}

type Records<const N: usize> = Vec<TickRecord<N>>;
easc_core::dimension_enum! {
    enum Trace = Records;
}

/// A core error as a Python exception: `MemoryError` for a run refused because it would not fit
/// (the message names the estimate and the limit in bytes), else as [`core_err`].
fn run_err(e: easc_core::Error) -> PyErr {
    match e {
        easc_core::Error::TooLarge { .. } => PyMemoryError::new_err(format!("{e} ({})", e.kind())),
        e => core_err(e),
    }
}

/// Refuse, before any tick runs, an in-memory run of `ticks` ticks whose trace and NumPy
/// columns (`5·N + 7` float columns and one bool column) would not fit in the memory
/// available to the process.
fn check_columns_fit<const N: usize>(what: &str, ticks: u64) -> Result<(), easc_core::Error> {
    let per_tick = std::mem::size_of::<TickRecord<N>>() + (5 * N + 7) * 8 + 1;
    let estimate = easc_core::memory::bytes_for(ticks, per_tick);
    easc_core::memory::check_fits(
        || format!("{what}: the trace of {ticks} ticks and its NumPy columns"),
        estimate,
    )
}

fn simulate_n<const N: usize>(
    cfg: &ScenarioConfig<N>,
) -> Result<(Vec<TickRecord<N>>, Summary), easc_core::Error> {
    let mut sys = System::new(cfg)?;
    check_columns_fit::<N>("simulate", sys.remaining_ticks())?;
    let trace = sys.run()?;
    let summary = sys.summarize(&trace);
    Ok((trace, summary))
}

fn simulate_any(any: &AnyScenario) -> Result<(Trace, Summary), easc_core::Error> {
    with_scenario!(any, c => simulate_n(c).map(|(t, s)| (Trace::from(t), s)))
}

/// Run a scenario to its end in Rust (GIL released) and return its time series and summary.
///
/// Parameters
/// ----------
/// config : ScenarioConfig
///
/// Returns
/// -------
/// (columns, summary) : tuple of (dict of str to numpy.ndarray, dict)
///     ``columns`` holds t, sp, x, x_model, v, F, dH_budget, dH_ex, E_tank, E_kin, E_pot, rate,
///     in_window (SI units); ``summary`` the figures of merit (keys as in ``summary.json``).
///
/// Examples
/// --------
/// >>> import easc
/// >>> cols, summary = easc.simulate(easc.ScenarioConfig.paper("ideal"))
/// >>> cols["E_tank"].shape
/// (3001,)
/// >>> abs(summary["e_tank_max_window_J"]) < 1e-9
/// True
#[pyfunction]
pub fn simulate<'py>(
    py: Python<'py>,
    config: PyRef<'py, PyScenarioConfig>,
) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
    let any = config.inner.clone();
    let (trace, summary) =
        py.detach(|| guard("simulate", || simulate_any(&any).map_err(run_err)))?;
    let cols = with_variant!(Trace, &trace, t => columns(py, t)?);
    Ok((cols, summary_dict(py, &summary)?))
}

fn vec_out<'py, const N: usize>(py: Python<'py>, a: &[f64; N]) -> PyResult<Bound<'py, PyAny>> {
    if N == 1 {
        Ok(a[0].into_pyobject(py)?.into_any())
    } else {
        Ok(PyList::new(py, a.iter())?.into_any())
    }
}

/// One tick of a run (SI units). Per-DOF fields are floats for one DOF, lists otherwise.
#[pyclass(name = "TickRecord", module = "easc._easc", frozen)]
pub struct PyTickRecord {
    t: f64,
    dh_budget: f64,
    dh_ex: f64,
    e_tank: f64,
    e_kin: f64,
    e_pot: f64,
    rate: f64,
    in_window: bool,
    dof: Dof,
}

/// sp, x, x_model, v, F of one tick.
type Vectors<const N: usize> = [[f64; N]; 5];
easc_core::dimension_enum! {
    enum Dof = Vectors;
}

impl PyTickRecord {
    fn from<const N: usize>(r: &TickRecord<N>) -> Self
    where
        Dof: From<Vectors<N>>,
    {
        Self {
            t: r.t,
            dh_budget: r.dh_budget,
            dh_ex: r.dh_ex,
            e_tank: r.e_tank,
            e_kin: r.e_kin,
            e_pot: r.e_pot,
            rate: r.rate,
            in_window: r.in_window,
            dof: Dof::from([r.sp, r.x, r.x_model, r.v, r.f]),
        }
    }

    fn field<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyAny>> {
        with_variant!(Dof, &self.dof, v => vec_out(py, &v[i]))
    }
}

#[pymethods]
impl PyTickRecord {
    /// Time [s].
    #[getter]
    fn t(&self) -> f64 {
        self.t
    }
    /// Setpoint position [m].
    #[getter]
    fn sp<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, 0)
    }
    /// Robot (plant) position [m].
    #[getter]
    fn x<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, 1)
    }
    /// Robot-model position in the estimator [m].
    #[getter]
    fn x_model<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, 2)
    }
    /// Robot velocity [m/s].
    #[getter]
    fn v<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, 3)
    }
    /// Force from the loop controller [N].
    #[getter]
    #[allow(non_snake_case)]
    fn F<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, 4)
    }
    /// Energy budget of this tick [J].
    #[getter]
    #[allow(non_snake_case)]
    fn dH_budget(&self) -> f64 {
        self.dh_budget
    }
    /// Energy exchanged with the robot this tick [J].
    #[getter]
    #[allow(non_snake_case)]
    fn dH_ex(&self) -> f64 {
        self.dh_ex
    }
    /// Tank level [J].
    #[getter]
    #[allow(non_snake_case)]
    fn E_tank(&self) -> f64 {
        self.e_tank
    }
    /// Kinetic energy reported by the loop controller [J].
    #[getter]
    #[allow(non_snake_case)]
    fn E_kin(&self) -> f64 {
        self.e_kin
    }
    /// Potential energy in the control law [J].
    #[getter]
    #[allow(non_snake_case)]
    fn E_pot(&self) -> f64 {
        self.e_pot
    }
    /// Time-scaling rate (1 = as planned).
    #[getter]
    fn rate(&self) -> f64 {
        self.rate
    }
    /// Budget window open.
    #[getter]
    fn in_window(&self) -> bool {
        self.in_window
    }
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!(
            "TickRecord(t={}, sp={}, x={}, E_tank={}, dH_budget={}, dH_ex={})",
            self.t,
            self.field(py, 0)?.repr()?,
            self.field(py, 1)?.repr()?,
            self.e_tank,
            self.dh_budget,
            self.dh_ex
        ))
    }
}

type SystemBox<const N: usize> = Box<System<N>>;
easc_core::dimension_enum! {
    enum AnySystem = SystemBox;
}

macro_rules! with_system {
    ($s:expr, $v:ident => $body:expr) => {
        with_variant!(AnySystem, $s, $v => $body)
    };
}

/// The closed loop of paper Fig. 7 (EaSC → loop controller → simulated plant), stepped from
/// Python one tick at a time.
///
/// Examples
/// --------
/// >>> import easc
/// >>> sys = easc.System(easc.ScenarioConfig.paper("ideal"))
/// >>> rec = sys.step()
/// >>> rec.t, rec.sp
/// (0.0, 0.0)
/// >>> sys.ticks
/// 1
#[pyclass(name = "System", module = "easc._easc")]
pub struct PySystem {
    sys: AnySystem,
}

fn step_sys<const N: usize>(s: &mut System<N>) -> PyResult<PyTickRecord>
where
    Dof: From<Vectors<N>>,
{
    let mut rec = TickRecord::default();
    s.step(&mut rec).map_err(core_err)?;
    Ok(PyTickRecord::from(&rec))
}

fn run_sys<const N: usize>(py: Python<'_>, s: &mut System<N>) -> PyResult<Py<PyDict>> {
    let trace = py.detach(|| {
        guard("System.run", || {
            check_columns_fit::<N>("System.run", s.remaining_ticks())
                .and_then(|()| s.run())
                .map_err(run_err)
        })
    })?;
    Ok(columns(py, &trace)?.unbind())
}

#[pymethods]
impl PySystem {
    #[new]
    fn new(config: PyRef<'_, PyScenarioConfig>) -> PyResult<Self> {
        guard("System()", || {
            let sys = with_scenario!(&config.inner, c => {
                AnySystem::from(Box::new(System::new(c).map_err(run_err)?))
            });
            Ok(Self { sys })
        })
    }

    /// One tick of the whole structure; returns its record.
    fn step(&mut self) -> PyResult<PyTickRecord> {
        guard(
            "System.step",
            || with_system!(&mut self.sys, s => step_sys(s)),
        )
    }

    /// Run the remaining ticks in Rust and return their columns (as ``simulate``). Raises
    /// ``MemoryError`` (naming the estimate and the limit in bytes) before any tick runs if they
    /// would not fit in memory.
    fn run(&mut self, py: Python<'_>) -> PyResult<Py<PyDict>> {
        with_system!(&mut self.sys, s => run_sys(py, s))
    }

    /// Ticks done so far.
    #[getter]
    fn ticks(&self) -> u64 {
        with_system!(&self.sys, s => s.ticks())
    }

    /// Ticks a full run takes.
    #[getter]
    fn total_ticks(&self) -> u64 {
        with_system!(&self.sys, s => s.total_ticks())
    }

    /// Sample period [s].
    #[getter]
    fn period(&self) -> f64 {
        with_system!(&self.sys, s => s.period())
    }

    /// Robot position now [m] (float for one DOF, list otherwise).
    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        with_system!(&self.sys, s => vec_out(py, &s.position().0))
    }

    /// Tank level now [J].
    #[getter]
    #[allow(non_snake_case)]
    fn E_tank(&self) -> f64 {
        with_system!(&self.sys, s => s.loop_layer().tank().level())
    }
}

/// The control software of paper Fig. 7 without the plant: EaSC (setpoint computing + energy
/// estimator) and loop controller (PID + energy observer). Python supplies the robot's position
/// each tick and gets the force to apply — a custom plant or a real driver in Python.
struct Stack<const N: usize> {
    easc: SequenceController<N>,
    lc: LoopController<N>,
    feedback: SequenceFeedback<N>,
    seq: SequenceOutput<N>,
    out: LoopOutput<N>,
    ticks: u64,
    period: f64,
}

impl<const N: usize> Stack<N> {
    fn new(cfg: &ScenarioConfig<N>) -> Result<Self, easc_core::Error> {
        // Validate the whole scenario exactly as the simulated system does (the EaSC built
        // below computes the preview once, bounded, for the preview budget source).
        System::validate(cfg)?;
        let period = cfg.period();
        let plant = MassDamper::new("plant", cfg.plant, period)?;
        let easc = cfg.easc.sequence_controller(period)?;
        let lc = cfg
            .loop_controller
            .loop_controller(period, plant.position())?;
        Ok(Self {
            feedback: SequenceFeedback::initial(plant.position(), lc.tank().level()),
            easc,
            lc,
            seq: SequenceOutput::default(),
            out: LoopOutput::default(),
            ticks: 0,
            period,
        })
    }

    /// One tick with the measured position `x`; returns the force to hold. State is unchanged
    /// if `x` is rejected.
    #[inline]
    fn step(&mut self, x: &[f64; N]) -> Result<[f64; N], easc_core::Error> {
        // Reject a bad measurement (non-finite, or outside the loop controller's run-time range
        // easc_core::limits::FEEDBACK_POSITION) before any component ticks, so no state changes.
        easc_core::limits::check_feedback("controller", x)?;
        let x = Position(*x);
        self.easc.tick_into(&self.feedback, &mut self.seq);
        self.lc
            .tick_into(&self.seq.setpoint, self.seq.dh_budget, &x, &mut self.out)?;
        self.feedback = SequenceFeedback {
            position: x,
            force: self.out.force,
            e_kin: self.out.e_kin,
            e_pot: self.out.e_pot,
            e_tank: self.out.e_tank,
        };
        self.ticks += 1;
        Ok(self.out.force.0)
    }
}

type StackBox<const N: usize> = Box<Stack<N>>;
easc_core::dimension_enum! {
    enum AnyStack = StackBox;
}

macro_rules! with_stack {
    ($s:expr, $v:ident => $body:expr) => {
        with_variant!(AnyStack, $s, $v => $body)
    };
}

fn step_stack<'py, const N: usize>(
    py: Python<'py>,
    s: &mut Stack<N>,
    x: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let xs: [f64; N] = if N == 1 {
        let v: f64 = x
            .extract()
            .map_err(|_| PyTypeError::new_err("`x` must be a float (one degree of freedom)"))?;
        [v; N]
    } else {
        let v: Vec<f64> = x
            .extract()
            .map_err(|_| PyTypeError::new_err(format!("`x` must be a sequence of {N} floats")))?;
        v.try_into().map_err(|v: Vec<f64>| {
            PyValueError::new_err(format!(
                "invalid parameter `x`: expected {N} positions, got {}",
                v.len()
            ))
        })?
    };
    let f = s.step(&xs).map_err(core_err)?;
    vec_out(py, &f)
}

/// The control software of paper Fig. 7 without the plant: EaSC (setpoint computing + energy
/// estimator) and loop controller (PID + energy observer). Python supplies the measured robot
/// position each tick and gets the force to hold until the next tick (a custom plant or a real
/// driver written in Python). The ``plant_*`` parameters of the config are not used.
///
/// Examples
/// --------
/// >>> import easc
/// >>> ctl = easc.Controller(easc.ScenarioConfig.paper("ideal"))
/// >>> ctl.step(0.0)
/// 0.0
/// >>> round(ctl.step(0.0), 6)  # setpoint 1 mm ahead: Kp e + Ki T e + Kd e/T = 0.4 + 0.001 + 40
/// 40.401
#[pyclass(name = "Controller", module = "easc._easc")]
pub struct PyController {
    stack: AnyStack,
}

#[pymethods]
impl PyController {
    #[new]
    fn new(config: PyRef<'_, PyScenarioConfig>) -> PyResult<Self> {
        guard("Controller()", || {
            let stack = with_scenario!(&config.inner, c => {
                AnyStack::from(Box::new(Stack::new(c).map_err(run_err)?))
            });
            Ok(Self { stack })
        })
    }

    /// One tick: measured position ``x`` [m] in (float, or a sequence for N DOF), force [N] out.
    /// A non-finite ``x``, or one outside the loop controller's run-time range [-1e6, 1e6] m
    /// (``easc_core::limits::FEEDBACK_POSITION``), raises ``ValueError`` and leaves the
    /// controller unchanged.
    fn step<'py>(&mut self, py: Python<'py>, x: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        guard(
            "Controller.step",
            || with_stack!(&mut self.stack, s => step_stack(py, s, x)),
        )
    }

    /// Ticks done so far.
    #[getter]
    fn ticks(&self) -> u64 {
        with_stack!(&self.stack, s => s.ticks)
    }
    /// Time of the last tick [s].
    #[getter]
    fn t(&self) -> f64 {
        with_stack!(&self.stack, s => s.ticks.saturating_sub(1) as f64 * s.period)
    }
    /// Sample period [s].
    #[getter]
    fn period(&self) -> f64 {
        with_stack!(&self.stack, s => s.period)
    }
    /// Setpoint of the last tick [m].
    #[getter]
    fn sp<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        with_stack!(&self.stack, s => vec_out(py, &s.seq.setpoint.0))
    }
    /// Estimator's robot-model position of the last tick [m].
    #[getter]
    fn x_model<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        with_stack!(&self.stack, s => vec_out(py, &s.seq.x_model.0))
    }
    /// Budget of the last tick [J].
    #[getter]
    #[allow(non_snake_case)]
    fn dH_budget(&self) -> f64 {
        with_stack!(&self.stack, s => s.out.dh_budget)
    }
    /// Energy exchanged in the last tick [J].
    #[getter]
    #[allow(non_snake_case)]
    fn dH_ex(&self) -> f64 {
        with_stack!(&self.stack, s => s.out.dh_ex)
    }
    /// Tank level [J].
    #[getter]
    #[allow(non_snake_case)]
    fn E_tank(&self) -> f64 {
        with_stack!(&self.stack, s => s.lc.tank().level())
    }
    /// Kinetic energy estimated by the loop controller [J].
    #[getter]
    #[allow(non_snake_case)]
    fn E_kin(&self) -> f64 {
        with_stack!(&self.stack, s => s.out.e_kin)
    }
    /// Potential energy in the control law [J].
    #[getter]
    #[allow(non_snake_case)]
    fn E_pot(&self) -> f64 {
        with_stack!(&self.stack, s => s.out.e_pot)
    }
    /// Time-scaling rate of the last tick.
    #[getter]
    fn rate(&self) -> f64 {
        with_stack!(&self.stack, s => s.seq.rate)
    }
    /// The tank's latched ledger fault (``{"first_op", "count"}``), or ``None``.
    #[getter]
    fn tank_fault<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        crate::components::fault_dict(py, with_stack!(&self.stack, s => s.lc.tank_fault()))
    }
    /// Budget window open at the last tick.
    #[getter]
    fn in_window(&self) -> bool {
        with_stack!(&self.stack, s => s.seq.in_window)
    }
}

/// Register this module's classes and functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_class::<PyTickRecord>()?;
    m.add_class::<PySystem>()?;
    m.add_class::<PyController>()?;
    m.add("COLUMNS", COLUMNS.to_vec())?;
    Ok(())
}
