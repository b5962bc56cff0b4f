//! Whole runs (`simulate`), tick-by-tick stepping (`System`) and the control structure without a
//! plant, for a plant or driver written in Python (`Controller`).

use easc_core::layers::{Down, LoopCounters, TripCause, Up};
use easc_core::plant::{FreeSpace, PhysicalSystem};
use easc_core::policy::SafeBehaviour;
use easc_core::ports::{Causality, Position, Quantity, Velocity};
use easc_core::stack::StackEstimator;
use easc_core::system::Components;
use easc_core::{
    with_scenario, with_variant, AnyScenario, ScenarioConfig, Summary, SummaryBuilder, System,
    TickRecord,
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
    // the detector's events, as summary.json lists them
    let events = pyo3::types::PyList::empty(py);
    for e in s.events.as_slice() {
        let ev = PyDict::new(py);
        ev.set_item("t_s", e.t)?;
        ev.set_item("kind", e.kind.name())?;
        ev.set_item("signal", e.kind.signal())?;
        ev.set_item("magnitude", e.magnitude)?;
        ev.set_item("unit", e.kind.unit())?;
        events.append(ev)?;
    }
    d.set_item("events", events)?;
    d.set_item("events_overflow", s.events.overflow)?;
    // the loop layer's optional blocks, when on, with summary.json's names
    if let Some(p) = s.passivity {
        d.set_item("passivity_floor_J", p.floor)?;
        d.set_item("passivity_limited_ticks", p.limited_ticks)?;
        d.set_item("passivity_withheld_J", p.withheld)?;
        d.set_item("passivity_refused_budget_J", p.refused)?;
        d.set_item("passivity_unpaid_J", p.unpaid)?;
    }
    if let Some(b) = s.battery {
        d.set_item("battery_drawn_J", b.drawn)?;
        d.set_item("battery_returned_J", b.returned)?;
        d.set_item("battery_remaining_J", b.remaining)?;
        d.set_item("battery_shortfall_J", b.shortfall)?;
        d.set_item("battery_spilled_J", b.spilled)?;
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
    divider: u32,
) -> Result<(Vec<TickRecord<N>>, Summary), easc_core::Error> {
    easc_mujoco::host_stack!(cfg, S => {
        let mut sys = easc_core::stack::system::<N, S>(cfg, divider)?;
        check_columns_fit::<N>("simulate", sys.remaining_ticks())?;
        let trace = sys.run()?;
        let summary = sys.summarize(&trace);
        Ok((trace, summary))
    })
}

fn simulate_any(any: &AnyScenario, divider: u32) -> Result<(Trace, Summary), easc_core::Error> {
    with_scenario!(any, c => simulate_n(c, divider).map(|(t, s)| (Trace::from(t), s)))
}

/// Run a scenario to its end in Rust (GIL released) and return its time series and summary.
///
/// Parameters
/// ----------
/// config : ScenarioConfig
/// divider : int, optional
///     Loop ticks per sequence tick (default: the configuration's own, ``rates.sequence /
///     rates.loop``; as ``System(config, divider)``).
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
#[pyo3(signature = (config, divider = None))]
pub fn simulate<'py>(
    py: Python<'py>,
    config: PyRef<'py, PyScenarioConfig>,
    divider: Option<i64>,
) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
    let any = config.inner.clone();
    let d = divider_or_config(divider, &config.inner)?;
    let (trace, summary) =
        py.detach(|| guard("simulate", || simulate_any(&any, d).map_err(run_err)))?;
    let cols = with_variant!(Trace, &trace, t => columns(py, t)?);
    Ok((cols, summary_dict(py, &summary)?))
}

fn vec_out<'py, const N: usize>(py: Python<'py>, a: &[f64; N]) -> PyResult<Bound<'py, PyAny>> {
    dof_out(py, a)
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

/// What Python asks of a [`System`] of any stack (one virtual call per Python call; the
/// stack's tick inside is the core's, monomorphic).
pub trait HostedSystem<const N: usize>: Send + Sync {
    /// [`System::step`].
    fn step(&mut self, rec: &mut TickRecord<N>) -> Result<(), easc_core::Error>;
    /// [`System::run`].
    fn run(&mut self) -> Result<Vec<TickRecord<N>>, easc_core::Error>;
    /// [`System::ticks`].
    fn ticks(&self) -> u64;
    /// [`System::total_ticks`].
    fn total_ticks(&self) -> u64;
    /// [`System::remaining_ticks`].
    fn remaining_ticks(&self) -> u64;
    /// [`System::period`].
    fn period(&self) -> f64;
    /// [`System::position`].
    fn position(&self) -> Position<N>;
    /// The tank level [J].
    fn e_tank(&self) -> f64;
}

impl<const N: usize, L, P, E, M> HostedSystem<N> for System<N, L, P, E, M>
where
    L: easc_core::control::ControlLaw<N> + Sync,
    P: PhysicalSystem<N, Port = L::Port> + Sync,
    E: easc_core::plant::Environment<N> + Clone + std::fmt::Debug + Send + Sync,
    M: easc_core::sequence::Estimator<N>,
{
    fn step(&mut self, rec: &mut TickRecord<N>) -> Result<(), easc_core::Error> {
        System::step(self, rec)
    }
    fn run(&mut self) -> Result<Vec<TickRecord<N>>, easc_core::Error> {
        System::run(self)
    }
    fn ticks(&self) -> u64 {
        System::ticks(self)
    }
    fn total_ticks(&self) -> u64 {
        System::total_ticks(self)
    }
    fn remaining_ticks(&self) -> u64 {
        System::remaining_ticks(self)
    }
    fn period(&self) -> f64 {
        System::period(self)
    }
    fn position(&self) -> Position<N> {
        System::position(self)
    }
    fn e_tank(&self) -> f64 {
        self.loop_layer().tank().level()
    }
}

type SystemBox<const N: usize> = Box<dyn HostedSystem<N>>;
easc_core::dimension_enum! {
    enum AnySystem = SystemBox;
}

macro_rules! with_system {
    ($s:expr, $v:ident => $body:expr) => {
        with_variant!(AnySystem, $s, $v => $body)
    };
}

/// The closed loop of paper Fig. 7 (EaSC → loop controller → simulated plant), stepped from
/// Python one tick at a time; ``divider`` is the loop ticks per sequence tick (default 1, see
/// ``simulate``).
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

fn step_sys<const N: usize>(s: &mut dyn HostedSystem<N>) -> PyResult<PyTickRecord>
where
    Dof: From<Vectors<N>>,
{
    let mut rec = TickRecord::default();
    s.step(&mut rec).map_err(core_err)?;
    Ok(PyTickRecord::from(&rec))
}

fn run_sys<const N: usize>(py: Python<'_>, s: &mut dyn HostedSystem<N>) -> PyResult<Py<PyDict>> {
    let trace = py.detach(|| {
        guard("System.run", || {
            check_columns_fit::<N>("System.run", s.remaining_ticks())
                .and_then(|()| s.run())
                .map_err(run_err)
        })
    })?;
    Ok(columns(py, &trace)?.unbind())
}

/// The in-process host of `cfg`'s stack (picked by `easc_mujoco::host_stack!`: the core's and, with the feature `mujoco`, the arm's).
fn multi_rate<const N: usize>(cfg: &ScenarioConfig<N>, divider: u32) -> PyResult<SystemBox<N>> {
    easc_mujoco::host_stack!(cfg, S => {
        easc_core::stack::system::<N, S>(cfg, divider)
            .map(|s| Box::new(s) as SystemBox<N>)
            .map_err(run_err)
    }, e => Err(run_err(e)))
}

#[pymethods]
impl PySystem {
    #[new]
    #[pyo3(signature = (config, divider = None))]
    fn new(config: PyRef<'_, PyScenarioConfig>, divider: Option<i64>) -> PyResult<Self> {
        let d = divider_or_config(divider, &config.inner)?;
        guard("System()", || {
            let sys = with_scenario!(&config.inner, c => {
                AnySystem::from(multi_rate(c, d)?)
            });
            Ok(Self { sys })
        })
    }

    /// One tick of the whole structure; returns its record.
    fn step(&mut self) -> PyResult<PyTickRecord> {
        guard(
            "System.step",
            || with_system!(&mut self.sys, s => step_sys(s.as_mut())),
        )
    }

    /// Run the remaining ticks in Rust and return their columns (as ``simulate``). Raises
    /// ``MemoryError`` (naming the estimate and the limit in bytes) before any tick runs if they
    /// would not fit in memory.
    fn run(&mut self, py: Python<'_>) -> PyResult<Py<PyDict>> {
        with_system!(&mut self.sys, s => run_sys(py, s.as_mut()))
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
        with_system!(&self.sys, s => s.e_tank())
    }
}

/// The robot on the Python side of the loop layer's port `P`: the host writes the measured
/// feedback (a position on a force/position port, a momentum on a velocity/momentum port),
/// position and velocity before each tick and reads the steering back after it. Its kinetic
/// energy (for the summary) is `½ Σ m v²` with the configured plant mass.
#[derive(Debug, Clone)]
pub struct Measured<const N: usize, P: Causality<N>> {
    fb: P::Feedback,
    x: [f64; N],
    v: [f64; N],
    mass: [f64; N],
    steering: P::Steering,
}

impl<const N: usize, P: Causality<N>> PhysicalSystem<N> for Measured<N, P> {
    type Port = P;

    #[inline]
    fn feedback(&self) -> P::Feedback {
        self.fb
    }
    /// Takes the steering to hold; the robot itself advances on the Python side.
    #[inline]
    fn advance(&mut self, steering: &P::Steering, _free_space: &[f64; N]) {
        self.steering = *steering;
    }
    #[inline]
    fn position(&self) -> Position<N> {
        Position(self.x)
    }
    #[inline]
    fn velocity(&self) -> Velocity<N> {
        Velocity(self.v)
    }
    #[inline]
    fn kinetic_energy(&self) -> f64 {
        let mut e = 0.0;
        for i in 0..N {
            e += 0.5 * self.mass[i] * self.v[i] * self.v[i];
        }
        e
    }
}

/// A measured signal must be finite (it enters the record and the summary).
#[inline]
fn check_finite<const N: usize>(
    component: &'static str,
    signal: &'static str,
    v: &[f64; N],
) -> Result<(), easc_core::Error> {
    match v.iter().position(|v| !v.is_finite()) {
        Some(dof) => Err(easc_core::Error::NonFiniteSignal {
            component,
            signal,
            dof,
        }),
        None => Ok(()),
    }
}

/// A measured velocity must be finite.
#[inline]
fn check_velocity<const N: usize>(
    component: &'static str,
    v: &[f64; N],
) -> Result<(), easc_core::Error> {
    check_finite(component, "velocity `v`", v)
}

/// The in-process host of stack `S` around the measured robot.
type MeasuredSystem<const N: usize, S> = System<
    N,
    <S as easc_core::stack::Stack<N>>::Law,
    Measured<N, PortOf<N, S>>,
    FreeSpace,
    StackEstimator<N, S>,
>;
/// The port (causality) of stack `S`.
type PortOf<const N: usize, S> =
    <<S as easc_core::stack::Stack<N>>::Law as easc_core::control::ControlLaw<N>>::Port;

/// The control stack of paper Fig. 3/4 for a robot outside Rust, for any stack of the core
/// (`S`, picked by `with_stack!` from the configuration's plant and robot-model kinds): the
/// core's sequence layer and loop layer, hosted by [`System`] around a [`Measured`] robot,
/// with the run's summary built as it goes (the core's [`SummaryBuilder`]). Each
/// [`step`](Self::step) is one tick of `System::step` — sequence layer (a burst every
/// `divider` ticks), loop layer (energy observer, tank, watchdog, safe behaviour) — on the
/// feedback (and velocity) measured by the host. Allocates nothing per tick.
pub struct Stack<const N: usize, S: easc_core::stack::Stack<N>> {
    sys: MeasuredSystem<N, S>,
    summary: SummaryBuilder<N>,
    rec: TickRecord<N>,
    /// The last tick's two messages.
    down: Down<N>,
    up: Up<N>,
}

impl<const N: usize, S: easc_core::stack::Stack<N>> Stack<N, S> {
    /// The layers of `cfg` (validated once, by the core's `Components`), the sequence layer
    /// every `divider` loop ticks, the loop layer's safe behaviour `safe_behaviour`. The robot
    /// starts at the configured plant's state.
    pub fn new(
        cfg: &ScenarioConfig<N>,
        divider: u32,
        safe_behaviour: SafeBehaviour,
    ) -> Result<Self, easc_core::Error> {
        let mut c = Components::<N, S>::build(cfg)?;
        c.lc.set_safe_behaviour(safe_behaviour);
        let robot = Measured {
            fb: c.plant.feedback(),
            x: c.plant.position().0,
            v: c.plant.velocity().0,
            mass: *cfg.plant.mass(),
            steering: Default::default(),
        };
        let sys = c.into_system(cfg, divider, robot, FreeSpace)?;
        Ok(Self {
            summary: sys.summary_builder(),
            sys,
            rec: TickRecord::default(),
            down: Down::default(),
            up: Up::default(),
        })
    }
}

/// What Python asks of a [`Stack`] of any stack type (one virtual call per Python call; the
/// tick inside is the core's, monomorphic).
pub trait HostedController<const N: usize>: Send + Sync {
    /// One tick with the measured feedback `fb` (position [m] on a force/position port,
    /// momentum [N·s] on a velocity/momentum port), velocity `v` [m/s] and position `x` [m]
    /// (`None`: see `Controller.step`); returns the steering to hold until the next tick. A
    /// refused value (non-finite, or outside the loop layer's run-time range) changes no
    /// state.
    fn step(
        &mut self,
        fb: &[f64; N],
        v: Option<&[f64; N]>,
        x: Option<&[f64; N]>,
    ) -> Result<[f64; N], easc_core::Error>;
    /// The summary of the ticks run so far (the core's, as for a simulated run). Its final
    /// kinetic energy is the robot's at `v_end` [m/s] if given, else at the velocity of the
    /// last tick. A non-finite `v_end` is refused.
    fn summary(&self, v_end: Option<&[f64; N]>) -> Result<Summary, easc_core::Error>;
    /// The record of the last tick (what `simulate` records for it).
    fn record(&self) -> &TickRecord<N>;
    /// Latch the safe behaviour from the next tick on (see `LoopLayer::trip`).
    fn trip(&mut self, cause: TripCause);
    /// The last down message.
    fn last_down(&self) -> &Down<N>;
    /// The last up message.
    fn last_up(&self) -> &Up<N>;
    /// The loop layer's counters and tank.
    fn counters(&self) -> (&LoopCounters, &easc_core::energy::EnergyTank);
    /// The safe behaviour is latched.
    fn is_safe(&self) -> bool;
    /// Loop ticks per sequence tick.
    fn divider(&self) -> u32;
    /// Ticks done so far.
    fn ticks(&self) -> u64;
    /// Ticks of a full run.
    fn total_ticks(&self) -> u64;
    /// Sample period [s].
    fn period(&self) -> f64;
    /// The tank's latched ledger fault.
    fn tank_fault(&self) -> Option<easc_core::energy::TankFault>;
    /// The quantity the port's feedback is (position or momentum).
    fn feedback_quantity(&self) -> Quantity;
}

impl<const N: usize, S: easc_core::stack::Stack<N>> HostedController<N> for Stack<N, S>
where
    S::Law: Send,
{
    #[inline]
    fn step(
        &mut self,
        fb: &[f64; N],
        v: Option<&[f64; N]>,
        x: Option<&[f64; N]>,
    ) -> Result<[f64; N], easc_core::Error> {
        let feedback = <PortOf<N, S> as Causality<N>>::feedback_from(*fb);
        self.sys.loop_layer().check_feedback(&feedback)?;
        let on_position = <PortOf<N, S> as Causality<N>>::FEEDBACK == Quantity::Position;
        if let Some(v) = v {
            check_velocity("Controller.step", v)?;
        }
        if let Some(x) = x {
            if on_position {
                return Err(easc_core::Error::InvalidParameter {
                    name: "x".into(),
                    value: "a position".into(),
                    expected: "no `x` on a force/position port: the feedback is the position",
                    param: None,
                });
            }
            check_finite("Controller.step", "position `x`", x)?;
        }
        let period = self.sys.period();
        let ticks = self.sys.ticks();
        let robot = self.sys.physical_system_mut();
        // what the robot did over the interval just ended, where not measured: on a
        // force/position port the position is the feedback and the velocity its backward
        // difference; on a velocity port the robot moved at the velocity it was steered with
        let held = *<PortOf<N, S> as Causality<N>>::steering(&robot.steering);
        let x = match x {
            Some(x) => *x,
            None if on_position => *fb,
            None if ticks == 0 => robot.x,
            None => {
                let mut d = robot.x;
                for i in 0..N {
                    d[i] += held[i] * period;
                }
                d
            }
        };
        let v = match v {
            Some(v) => *v,
            None if ticks == 0 => robot.v,
            None if on_position => {
                let mut d = [0.0; N];
                for i in 0..N {
                    d[i] = (x[i] - robot.x[i]) / period;
                }
                d
            }
            None => held,
        };
        robot.fb = feedback;
        robot.x = x;
        robot.v = v;
        self.sys
            .step_messages(&mut self.rec, &mut self.down, &mut self.up)?;
        self.summary.push(&self.rec);
        Ok(*<PortOf<N, S> as Causality<N>>::steering(
            &self.sys.physical_system().steering,
        ))
    }

    fn summary(&self, v_end: Option<&[f64; N]>) -> Result<Summary, easc_core::Error> {
        let mut s = self.sys.finish_summary(self.summary.clone());
        if let Some(v) = v_end {
            check_velocity("Controller.summary", v)?;
            let mut robot = self.sys.physical_system().clone();
            robot.v = *v;
            s.final_kinetic_energy = robot.kinetic_energy();
        }
        Ok(s)
    }
    fn record(&self) -> &TickRecord<N> {
        &self.rec
    }
    fn trip(&mut self, cause: TripCause) {
        self.sys.trip(cause);
    }
    fn last_down(&self) -> &Down<N> {
        &self.down
    }
    fn last_up(&self) -> &Up<N> {
        &self.up
    }
    fn counters(&self) -> (&LoopCounters, &easc_core::energy::EnergyTank) {
        let l = self.sys.loop_layer();
        (l.counters(), l.tank())
    }
    fn is_safe(&self) -> bool {
        self.sys.loop_layer().is_safe()
    }
    fn divider(&self) -> u32 {
        self.sys.sequence_layer().divider()
    }
    fn ticks(&self) -> u64 {
        self.sys.ticks()
    }
    fn total_ticks(&self) -> u64 {
        self.sys.total_ticks()
    }
    fn period(&self) -> f64 {
        self.sys.period()
    }
    fn tank_fault(&self) -> Option<easc_core::energy::TankFault> {
        self.sys.tank_fault()
    }
    fn feedback_quantity(&self) -> Quantity {
        <PortOf<N, S> as Causality<N>>::FEEDBACK
    }
}

type StackBox<const N: usize> = Box<dyn HostedController<N>>;
easc_core::dimension_enum! {
    enum AnyStack = StackBox;
}

macro_rules! with_stack {
    ($s:expr, $v:ident => $body:expr) => {
        with_variant!(AnyStack, $s, $v => $body)
    };
}

/// A per-DOF argument: a float for one DOF, a sequence of `N` floats otherwise.
fn dof_arg<const N: usize>(name: &str, x: &Bound<'_, PyAny>) -> PyResult<[f64; N]> {
    if N == 1 {
        let v: f64 = x.extract().map_err(|_| {
            PyTypeError::new_err(format!("`{name}` must be a float (one degree of freedom)"))
        })?;
        Ok([v; N])
    } else {
        let v: Vec<f64> = x.extract().map_err(|_| {
            PyTypeError::new_err(format!("`{name}` must be a sequence of {N} floats"))
        })?;
        v.try_into().map_err(|v: Vec<f64>| {
            PyValueError::new_err(format!(
                "invalid parameter `{name}`: expected {N} values, got {}",
                v.len()
            ))
        })
    }
}

fn step_stack<'py, const N: usize>(
    py: Python<'py>,
    s: &mut dyn HostedController<N>,
    fb: &Bound<'py, PyAny>,
    v: Option<&Bound<'py, PyAny>>,
    x: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let fbs = dof_arg::<N>("feedback", fb)?;
    let vs = v.map(|v| dof_arg::<N>("v", v)).transpose()?;
    let xs = x.map(|x| dof_arg::<N>("x", x)).transpose()?;
    let f = s.step(&fbs, vs.as_ref(), xs.as_ref()).map_err(core_err)?;
    vec_out(py, &f)
}

/// The measured-robot host of `cfg`'s stack (picked by `easc_mujoco::host_stack!`: the core's and, with the feature `mujoco`, the arm's).
fn stack<const N: usize>(
    cfg: &ScenarioConfig<N>,
    divider: u32,
    safe_behaviour: SafeBehaviour,
) -> PyResult<StackBox<N>> {
    easc_mujoco::host_stack!(cfg, S => {
        Stack::<N, S>::new(cfg, divider, safe_behaviour)
            .map(|s| Box::new(s) as StackBox<N>)
            .map_err(run_err)
    }, e => Err(run_err(e)))
}

/// Loop ticks per sequence tick from Python: a whole number in the core's range
/// (`easc_core::limits::SEQUENCE_RATIO`), named `divider` in the error.
/// The divider given, else the configuration's own (`rates.sequence / rates.loop`).
fn divider_or_config(divider: Option<i64>, cfg: &AnyScenario) -> PyResult<u32> {
    match divider {
        Some(d) => divider_arg(d),
        None => Ok(with_scenario!(cfg, c => c.rates.ratio())),
    }
}

fn divider_arg(divider: i64) -> PyResult<u32> {
    match u32::try_from(divider) {
        Ok(d) if easc_core::limits::SEQUENCE_RATIO.contains(d as f64) => Ok(d),
        _ => Err(PyValueError::new_err(format!(
            "invalid parameter `divider` = {divider}: expected loop ticks per sequence tick, a \
             whole number from {} to {} (invalid_parameter)",
            easc_core::limits::SEQUENCE_RATIO.min,
            easc_core::limits::SEQUENCE_RATIO.max
        ))),
    }
}

/// Per-DOF values out: a float for one DOF, a list otherwise.
fn dof_out<'py>(py: Python<'py>, a: &[f64]) -> PyResult<Bound<'py, PyAny>> {
    if a.len() == 1 {
        Ok(a[0].into_pyobject(py)?.into_any())
    } else {
        Ok(PyList::new(py, a.iter())?.into_any())
    }
}

/// The down message of one loop tick (paper Fig. 4, sequence layer → loop layer): the setpoint
/// and the energy budget that pays for it, exactly in attojoules. Field names are the core's
/// (`easc_core::layers::Down`); per-DOF fields are floats for one DOF, lists otherwise.
#[pyclass(name = "Down", module = "easc._easc", frozen)]
pub struct PyDown {
    tick: u64,
    setpoint: Vec<f64>,
    setpoint_velocity: Vec<f64>,
    budget_aj: i128,
    dh_budget: f64,
    x_model: Vec<f64>,
    rate: f64,
    tau: f64,
    in_window: bool,
}

impl<const N: usize> From<&Down<N>> for PyDown {
    fn from(d: &Down<N>) -> Self {
        Self {
            tick: d.tick,
            setpoint: d.setpoint.to_vec(),
            setpoint_velocity: d.setpoint_velocity.to_vec(),
            budget_aj: d.budget_aj,
            dh_budget: d.dh_budget,
            x_model: d.x_model.to_vec(),
            rate: d.rate,
            tau: d.tau,
            in_window: d.in_window,
        }
    }
}

#[pymethods]
impl PyDown {
    /// Loop tick the setpoint is for.
    #[getter]
    fn tick(&self) -> u64 {
        self.tick
    }
    /// ``sp(k)``: position setpoint [m].
    #[getter]
    fn setpoint<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        dof_out(py, &self.setpoint)
    }
    /// Setpoint velocity [m/s] (time scaling included).
    #[getter]
    fn setpoint_velocity<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        dof_out(py, &self.setpoint_velocity)
    }
    /// ``ΔH_budget(k)`` exactly, in attojoules (an int).
    #[getter]
    fn budget_aj(&self) -> i128 {
        self.budget_aj
    }
    /// ``ΔH_budget(k)`` [J] as the estimator computed it (the tank books ``budget_aj``, this
    /// value rounded once to the attojoule).
    #[getter]
    fn dh_budget(&self) -> f64 {
        self.dh_budget
    }
    /// Position of the estimator's robot model [m].
    #[getter]
    fn x_model<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        dof_out(py, &self.x_model)
    }
    /// Time-scaling rate (1 = nominal).
    #[getter]
    fn rate(&self) -> f64 {
        self.rate
    }
    /// Nominal time reached on the plan [s].
    #[getter]
    fn tau(&self) -> f64 {
        self.tau
    }
    /// The budget window is open.
    #[getter]
    fn in_window(&self) -> bool {
        self.in_window
    }
    /// The message as a dict with the same keys as the attributes.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("tick", self.tick)?;
        d.set_item("setpoint", dof_out(py, &self.setpoint)?)?;
        d.set_item("setpoint_velocity", dof_out(py, &self.setpoint_velocity)?)?;
        d.set_item("budget_aj", self.budget_aj)?;
        d.set_item("dh_budget", self.dh_budget())?;
        d.set_item("x_model", dof_out(py, &self.x_model)?)?;
        d.set_item("rate", self.rate)?;
        d.set_item("tau", self.tau)?;
        d.set_item("in_window", self.in_window)?;
        Ok(d)
    }
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!(
            "Down(tick={}, setpoint={}, budget_aj={}, rate={}, in_window={})",
            self.tick,
            dof_out(py, &self.setpoint)?.repr()?,
            self.budget_aj,
            self.rate,
            if self.in_window { "True" } else { "False" }
        ))
    }
}

/// The up message of one loop tick (paper Fig. 4, loop layer → sequence layer): the feedback
/// and the energy state after the tick. Field names are the core's (`easc_core::layers::Up`);
/// per-DOF fields are floats for one DOF, lists otherwise.
#[pyclass(name = "Up", module = "easc._easc", frozen)]
pub struct PyUp {
    tick: u64,
    feedback: Vec<f64>,
    position: Vec<f64>,
    steering: Vec<f64>,
    setpoint: Vec<f64>,
    dh_ex: f64,
    dh_budget: f64,
    e_kin: f64,
    e_pot: f64,
    e_tank: f64,
    e_balance: f64,
    fresh: bool,
    safe: bool,
}

impl<const N: usize> From<&Up<N>> for PyUp {
    fn from(u: &Up<N>) -> Self {
        Self {
            tick: u.tick,
            feedback: u.feedback.to_vec(),
            position: u.position.to_vec(),
            steering: u.steering.to_vec(),
            setpoint: u.setpoint.to_vec(),
            dh_ex: u.dh_ex,
            dh_budget: u.dh_budget,
            e_kin: u.e_kin,
            e_pot: u.e_pot,
            e_tank: u.e_tank,
            e_balance: u.e_balance,
            fresh: u.fresh,
            safe: u.safe,
        }
    }
}

#[pymethods]
impl PyUp {
    /// Loop tick.
    #[getter]
    fn tick(&self) -> u64 {
        self.tick
    }
    /// ``Fb(k)``: the port's feedback (position [m] on a force/position port).
    #[getter]
    fn feedback<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        dof_out(py, &self.feedback)
    }
    /// The robot position the control law believes in [m].
    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        dof_out(py, &self.position)
    }
    /// ``St(k)``: the steering computed this tick, held over the next interval (force [N]).
    #[getter]
    fn steering<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        dof_out(py, &self.steering)
    }
    /// The setpoint the control law used this tick [m] (the held one in safe behaviour).
    #[getter]
    fn setpoint<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        dof_out(py, &self.setpoint)
    }
    /// ``ΔH_ex(k)`` [J] (eq. 4).
    #[getter]
    fn dh_ex(&self) -> f64 {
        self.dh_ex
    }
    /// ``ΔH_budget`` booked this tick [J].
    #[getter]
    fn dh_budget(&self) -> f64 {
        self.dh_budget
    }
    /// ``E_kin`` [J].
    #[getter]
    fn e_kin(&self) -> f64 {
        self.e_kin
    }
    /// ``E_pot`` [J].
    #[getter]
    fn e_pot(&self) -> f64 {
        self.e_pot
    }
    /// ``E_tank(k)`` [J] (eq. 5).
    #[getter]
    fn e_tank(&self) -> f64 {
        self.e_tank
    }
    /// The balance the sequence layer's detector watches [J]: ``e_tank`` less the energy the
    /// passivity limiter withheld that the tank could not have paid (``e_tank`` itself without
    /// the limiter).
    #[getter]
    fn e_balance(&self) -> f64 {
        self.e_balance
    }
    /// A setpoint for this very tick had arrived.
    #[getter]
    fn fresh(&self) -> bool {
        self.fresh
    }
    /// The safe behaviour is active.
    #[getter]
    fn safe(&self) -> bool {
        self.safe
    }
    /// The message as a dict with the same keys as the attributes.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("tick", self.tick)?;
        d.set_item("feedback", dof_out(py, &self.feedback)?)?;
        d.set_item("position", dof_out(py, &self.position)?)?;
        d.set_item("steering", dof_out(py, &self.steering)?)?;
        d.set_item("dh_ex", self.dh_ex)?;
        d.set_item("dh_budget", self.dh_budget)?;
        d.set_item("e_kin", self.e_kin)?;
        d.set_item("e_pot", self.e_pot)?;
        d.set_item("e_tank", self.e_tank)?;
        d.set_item("e_balance", self.e_balance)?;
        d.set_item("setpoint", dof_out(py, &self.setpoint)?)?;
        d.set_item("fresh", self.fresh)?;
        d.set_item("safe", self.safe)?;
        Ok(d)
    }
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!(
            "Up(tick={}, feedback={}, steering={}, dh_ex={}, e_tank={}, safe={})",
            self.tick,
            dof_out(py, &self.feedback)?.repr()?,
            dof_out(py, &self.steering)?.repr()?,
            self.dh_ex,
            self.e_tank,
            if self.safe { "True" } else { "False" }
        ))
    }
}

/// Causes a host may trip the safe behaviour for, by name.
const TRIP_CAUSES: [TripCause; 3] = [
    TripCause::Watchdog,
    TripCause::Stall,
    TripCause::DeadlineMiss,
];

fn counters_dict<'py>(
    py: Python<'py>,
    c: &LoopCounters,
    tank: &easc_core::energy::EnergyTank,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    // Σ credited and Σ exchanged are the tank's exact ledger
    d.set_item("credited_aj", tank.credited_attojoules())?;
    d.set_item("discarded_aj", c.discarded_aj)?;
    d.set_item("exchanged", tank.debited())?;
    d.set_item("ticks", c.ticks)?;
    d.set_item("starved", c.starved)?;
    d.set_item("safe_ticks", c.safe_ticks)?;
    match c.tripped {
        Some((tick, cause)) => {
            let t = PyDict::new(py);
            t.set_item("tick", tick)?;
            t.set_item("cause", cause.name())?;
            d.set_item("tripped", t)?;
        }
        None => d.set_item("tripped", py.None())?,
    }
    Ok(d)
}

/// The control software of paper Fig. 3/4 without the plant: the core's sequence layer (EaSC:
/// setpoint computing + energy estimator + adaptation) and loop layer (PID + energy observer
/// and tank + watchdog and safe behaviour), hosted exactly as ``System`` hosts them. Python
/// supplies the measured robot position each tick and gets the force to hold until the next
/// tick (a custom plant or a real driver written in Python). The two messages between the
/// layers are ``down`` and ``up``; ``summary()`` is the core's summary of the ticks run. The
/// ``plant_*`` parameters of the config give only the robot's initial state and the mass of
/// the summary's final kinetic energy.
///
/// Parameters
/// ----------
/// config : ScenarioConfig
/// divider : int, optional
///     Loop ticks per sequence tick (the model's ``rates.sequence / rates.loop``,
///     ``Model.divider``): the sequence layer computes ``divider`` setpoints at once, as
///     ``System(config, divider)``.
/// safe_behaviour : {"brake", "hold_position"}, default "brake"
///     What the loop layer does once tripped (see ``trip``): damp the robot to rest, or hold
///     the position measured at the first safe tick with the control law.
///
/// Examples
/// --------
/// >>> import easc
/// >>> ctl = easc.Controller(easc.ScenarioConfig.paper("ideal"))
/// >>> ctl.step(0.0)
/// 0.0
/// >>> round(ctl.step(0.0), 6)  # setpoint 1 mm ahead: Kp e + Ki T e + Kd e/T = 0.4 + 0.001 + 40
/// 40.401
/// >>> ctl.down.tick, ctl.down.budget_aj == round(ctl.down.dh_budget * 1e18)
/// (1, True)
/// >>> ctl.up.steering == ctl.up.to_dict()["steering"]
/// True
#[pyclass(name = "Controller", module = "easc._easc")]
pub struct PyController {
    stack: AnyStack,
}

#[pymethods]
impl PyController {
    #[new]
    #[pyo3(signature = (config, divider = None, safe_behaviour = "brake"))]
    fn new(
        config: PyRef<'_, PyScenarioConfig>,
        divider: Option<i64>,
        safe_behaviour: &str,
    ) -> PyResult<Self> {
        let d = divider_or_config(divider, &config.inner)?;
        let sb = SafeBehaviour::parse(safe_behaviour).ok_or_else(|| {
            PyValueError::new_err(format!(
                "invalid parameter `safe_behaviour` = {safe_behaviour:?}: expected one of {}",
                SafeBehaviour::NAMES
                    .iter()
                    .map(|n| format!("{n:?}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })?;
        guard("Controller()", || {
            let stack = with_scenario!(&config.inner, c => AnyStack::from(stack(c, d, sb)?));
            Ok(Self { stack })
        })
    }

    /// One tick: the measured feedback of the configuration's port in (float, or a sequence
    /// for N DOF), the steering to hold until the next tick out. On a force/position stack
    /// (``plant`` steered by force) ``feedback`` is the position [m] and the steering a force
    /// [N]; on a velocity/momentum stack (``velocity_source``) ``feedback`` is the momentum
    /// [N·s] (the impulse the drive delivered plus ``m v(0)``) and the steering a velocity
    /// [m/s] (see ``causality``).
    ///
    /// ``v`` [m/s], optional, is the measured velocity (recorded, and used for the summary's
    /// final kinetic energy); without it: the backward difference of the positions
    /// (force/position), the velocity steered over the interval just ended
    /// (velocity/momentum); the configured initial velocity at tick 0. ``x`` [m], optional
    /// and only on a velocity/momentum stack, is the measured position (recorded); without it
    /// the position advances by the steered velocity times the period from the configured
    /// initial one. A non-finite value, a feedback outside the loop layer's run-time range
    /// (``easc_core::limits::FEEDBACK_POSITION`` / ``FEEDBACK_MOMENTUM``) or an ``x`` on a
    /// force/position stack raises ``ValueError`` and leaves the controller unchanged.
    #[pyo3(signature = (feedback, v = None, x = None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        feedback: &Bound<'py, PyAny>,
        v: Option<&Bound<'py, PyAny>>,
        x: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        guard(
            "Controller.step",
            || with_stack!(&mut self.stack, s => step_stack(py, s.as_mut(), feedback, v, x)),
        )
    }

    /// The causality of the configuration's port: ``"force_position"`` (feedback a position,
    /// steering a force) or ``"velocity_momentum"`` (feedback a momentum, steering a
    /// velocity).
    #[getter]
    fn causality(&self) -> &'static str {
        match with_stack!(&self.stack, s => s.feedback_quantity()) {
            Quantity::Position => "force_position",
            _ => "velocity_momentum",
        }
    }

    /// The figures of merit of the ticks run so far, computed by the core as for ``simulate``
    /// (same keys as ``summary.json``). ``v_end`` [m/s], optional, is the robot's velocity
    /// after the last held interval, for ``final_kinetic_energy_J`` (``½ Σ m v²`` with the
    /// config's plant mass; default: the velocity of the last tick).
    #[pyo3(signature = (v_end = None))]
    fn summary<'py>(
        &self,
        py: Python<'py>,
        v_end: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let s = guard("Controller.summary", || {
            with_stack!(&self.stack, s => {
                let v = v_end.map(|v| dof_arg("v_end", v)).transpose()?;
                s.summary(v.as_ref()).map_err(core_err)
            })
        })?;
        summary_dict(py, &s)
    }

    /// Latch the loop layer's safe behaviour from the next tick on (``safe_behaviour``: brake
    /// the robot to rest or hold its position; budget that arrives afterwards is discarded,
    /// see ``counters``), for a cause the Python host detected: ``"stall"`` (it woke too
    /// late), ``"deadline_miss"`` or ``"watchdog"``.
    #[pyo3(signature = (cause = "stall"))]
    fn trip(&mut self, cause: &str) -> PyResult<()> {
        let Some(c) = TRIP_CAUSES.iter().find(|c| c.name() == cause) else {
            return Err(PyValueError::new_err(format!(
                "invalid parameter `cause` = {cause:?}: expected one of {}",
                TRIP_CAUSES.map(|c| format!("{:?}", c.name())).join(", ")
            )));
        };
        with_stack!(&mut self.stack, s => s.trip(*c));
        Ok(())
    }

    /// The last down message (sequence layer → loop layer), the one the last tick used.
    #[getter]
    fn down(&self) -> PyDown {
        with_stack!(&self.stack, s => PyDown::from(s.last_down()))
    }
    /// The last up message (loop layer → sequence layer), from the last tick.
    #[getter]
    fn up(&self) -> PyUp {
        with_stack!(&self.stack, s => PyUp::from(s.last_up()))
    }
    /// What the loop layer counted: ``credited_aj``, ``discarded_aj`` (budget that arrived in
    /// the safe behaviour), ``exchanged`` [J], ``ticks``, ``starved``, ``safe_ticks``,
    /// ``tripped`` (``None`` or ``{"tick", "cause"}``).
    #[getter]
    fn counters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        with_stack!(&self.stack, s => {
            let (c, tank) = s.counters();
            counters_dict(py, c, tank)
        })
    }
    /// The safe behaviour is active.
    #[getter]
    fn safe(&self) -> bool {
        with_stack!(&self.stack, s => s.is_safe())
    }
    /// Loop ticks per sequence tick.
    #[getter]
    fn divider(&self) -> u32 {
        with_stack!(&self.stack, s => s.divider())
    }
    /// Ticks done so far.
    #[getter]
    fn ticks(&self) -> u64 {
        with_stack!(&self.stack, s => s.ticks())
    }
    /// Ticks of a full run of the config (``duration / period + 1``).
    #[getter]
    fn total_ticks(&self) -> u64 {
        with_stack!(&self.stack, s => s.total_ticks())
    }
    /// Time of the last tick [s].
    #[getter]
    fn t(&self) -> f64 {
        with_stack!(&self.stack, s => s.record().t)
    }
    /// Sample period [s].
    #[getter]
    fn period(&self) -> f64 {
        with_stack!(&self.stack, s => s.period())
    }
    /// Setpoint of the last tick [m].
    #[getter]
    fn sp<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        with_stack!(&self.stack, s => vec_out(py, &s.record().sp))
    }
    /// Robot position measured at the last tick [m] (its ``x``).
    #[getter]
    fn x<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        with_stack!(&self.stack, s => vec_out(py, &s.record().x))
    }
    /// Robot velocity of the last tick [m/s] (its ``v``, or the backward difference).
    #[getter]
    fn v<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        with_stack!(&self.stack, s => vec_out(py, &s.record().v))
    }
    /// Estimator's robot-model position of the last tick [m].
    #[getter]
    fn x_model<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        with_stack!(&self.stack, s => vec_out(py, &s.record().x_model))
    }
    /// Budget of the last tick [J].
    #[getter]
    #[allow(non_snake_case)]
    fn dH_budget(&self) -> f64 {
        with_stack!(&self.stack, s => s.record().dh_budget)
    }
    /// Energy exchanged in the last tick [J].
    #[getter]
    #[allow(non_snake_case)]
    fn dH_ex(&self) -> f64 {
        with_stack!(&self.stack, s => s.record().dh_ex)
    }
    /// Tank level [J].
    #[getter]
    #[allow(non_snake_case)]
    fn E_tank(&self) -> f64 {
        with_stack!(&self.stack, s => s.counters().1.level())
    }
    /// Kinetic energy estimated by the loop layer [J].
    #[getter]
    #[allow(non_snake_case)]
    fn E_kin(&self) -> f64 {
        with_stack!(&self.stack, s => s.record().e_kin)
    }
    /// Potential energy in the control law [J].
    #[getter]
    #[allow(non_snake_case)]
    fn E_pot(&self) -> f64 {
        with_stack!(&self.stack, s => s.record().e_pot)
    }
    /// Time-scaling rate of the last tick.
    #[getter]
    fn rate(&self) -> f64 {
        with_stack!(&self.stack, s => s.record().rate)
    }
    /// The tank's latched ledger fault (``{"first_op", "count"}``), or ``None``.
    #[getter]
    fn tank_fault<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        crate::components::fault_dict(py, with_stack!(&self.stack, s => s.tank_fault()))
    }
    /// Budget window open at the last tick.
    #[getter]
    fn in_window(&self) -> bool {
        with_stack!(&self.stack, s => s.record().in_window)
    }
}

/// Register this module's classes and functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_class::<PyTickRecord>()?;
    m.add_class::<PySystem>()?;
    m.add_class::<PyController>()?;
    m.add_class::<PyDown>()?;
    m.add_class::<PyUp>()?;
    m.add("COLUMNS", COLUMNS.to_vec())?;
    Ok(())
}
