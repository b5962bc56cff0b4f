//! Single components for use and testing from Python: `EnergyTank`, `EnergySampler`, `Pid`,
//! `LoopController`, `MassDamper` (same names and semantics as in `easc-core`).
//!
//! Vector signals are floats for one degree of freedom and sequences of N floats otherwise
//! (N in `easc_core::SUPPORTED_DIMENSIONS`). Every method validates its input before touching any state, so a rejected
//! call leaves the component exactly as it was.

use easc_core::control::{LoopController, LoopOutput, Pid, PidGains};
use easc_core::dimensions::Variant;
use easc_core::energy::{EnergySampler, EnergyTank};
use easc_core::plant::{Integrator, MassDamper, MassDamperParams};
use easc_core::ports::{
    Causality, Force, ForcePosition, Momentum, Position, Velocity, VelocityMomentum,
};
use easc_core::sequence::{
    EnergyEstimator, Estimator, EstimatorOutput, Profile, Segment, Trajectory,
};
use numpy::IntoPyArray;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};

use crate::errors::{core_err, guard};

/// A scalar for N = 1, a sequence of N numbers otherwise; `broadcast` lets a scalar fill all N.
pub fn vin<const N: usize>(
    name: &str,
    v: &Bound<'_, PyAny>,
    broadcast: bool,
) -> PyResult<[f64; N]> {
    if v.is_instance_of::<PyString>() {
        return Err(PyTypeError::new_err(format!(
            "`{name}` must be a number or a sequence of numbers, got str"
        )));
    }
    if let Ok(x) = v.extract::<f64>() {
        if N == 1 || broadcast {
            return Ok([x; N]);
        }
        return Err(PyTypeError::new_err(format!(
            "`{name}` must be a sequence of {N} numbers, got a scalar"
        )));
    }
    let vals: Vec<f64> = v.extract().map_err(|_| {
        PyTypeError::new_err(format!(
            "`{name}` must be a number or a sequence of numbers, got {}",
            v.get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_default()
        ))
    })?;
    let n = vals.len();
    vals.try_into().map_err(|_| {
        PyValueError::new_err(format!(
            "invalid parameter `{name}`: expected {N} values (one per degree of freedom), got {n}"
        ))
    })
}

/// Reject non-finite signal components, naming the signal and index.
pub fn finite_signal<const N: usize>(name: &str, a: &[f64; N]) -> PyResult<()> {
    for (i, x) in a.iter().enumerate() {
        if !x.is_finite() {
            let k = if N == 1 {
                name.to_string()
            } else {
                format!("{name}[{i}]")
            };
            return Err(PyValueError::new_err(format!(
                "invalid value `{k}` = {x}: expected a finite number"
            )));
        }
    }
    Ok(())
}

/// A float for N = 1, a list otherwise.
pub fn vout<'py, const N: usize>(py: Python<'py>, a: &[f64; N]) -> PyResult<Bound<'py, PyAny>> {
    if N == 1 {
        Ok(a[0].into_pyobject(py)?.into_any())
    } else {
        Ok(PyList::new(py, a.iter())?.into_any())
    }
}

/// Dimension from the longest sequence among `args` (scalars count as 1), or `dof`.
fn infer_dof(dof: Option<usize>, args: &[&Bound<'_, PyAny>]) -> PyResult<usize> {
    let n = match dof {
        Some(d) => d,
        None => args
            .iter()
            .filter(|a| !a.is_instance_of::<PyString>() && a.extract::<f64>().is_err())
            .filter_map(|a| a.len().ok())
            .max()
            .unwrap_or(1),
    };
    check_dof(n)
}

/// `n` if it is a supported dimension, else `ValueError` naming `dof`, the value and the range.
pub fn check_dof(n: usize) -> PyResult<usize> {
    easc_core::dimensions::check_dimension("dof", n).map_err(core_err)
}

/// The `ValueError` of an unsupported `dof` = `n`.
pub fn dof_err(n: usize) -> PyErr {
    core_err(easc_core::dimensions::unsupported_dimension("dof", n))
}

/// An enum `$name` with a `Box<$t<N>>` per supported dimension (`$alias<N>`).
macro_rules! dyn_enum {
    ($name:ident, $alias:ident = $t:ident) => {
        type $alias<const N: usize> = Box<$t<N>>;
        easc_core::dimension_enum! {
            enum $name = $alias;
        }
    };
}

use easc_core::with_variant as with_n;

// ---------------------------------------------------------------------------------------------
// EnergyTank

/// Energy tank (paper eq. 5): ``E_tank(k) = E_tank(k-1) + dH_budget(k) - dH_ex(k)``.
///
/// The level is kept as an exact integer ledger in attojoules (initial + Σ credited − Σ
/// debited), so 10^9 ticks lose no accuracy.
///
/// Every operation is checked: a non-finite quantum raises ``ValueError`` and changes nothing;
/// a result beyond the ledger's range (±5e19 J) saturates, latches ``fault`` and stops
/// crediting budget (never wraps).
///
/// Parameters
/// ----------
/// initial : float, default 0.0
///     Initial level [J], in [-1e12, 1e12] (``easc_core::limits::TANK_INITIAL``).
///
/// Examples
/// --------
/// >>> from easc import EnergyTank
/// >>> tank = EnergyTank(0.5)
/// >>> tank.update(0.25, 0.5)
/// 0.25
/// >>> tank.credited, tank.debited
/// (0.25, 0.5)
#[pyclass(name = "EnergyTank", module = "easc._easc")]
pub struct PyEnergyTank {
    tank: EnergyTank,
}

#[pymethods]
impl PyEnergyTank {
    #[new]
    #[pyo3(signature = (initial = 0.0))]
    fn new(initial: f64) -> PyResult<Self> {
        Ok(Self {
            tank: EnergyTank::new(initial).map_err(core_err)?,
        })
    }
    /// One tick: credit ``budget`` and debit ``exchanged`` [J]; returns the new level [J].
    fn update(&mut self, budget: f64, exchanged: f64) -> PyResult<f64> {
        self.tank.update(budget, exchanged).map_err(core_err)
    }
    /// Credit a budget quantum only [J]; returns the new level.
    fn credit(&mut self, budget: f64) -> PyResult<f64> {
        self.tank.credit(budget).map_err(core_err)
    }
    /// Debit an exchanged quantum only [J]; returns the new level.
    fn debit(&mut self, exchanged: f64) -> PyResult<f64> {
        self.tank.debit(exchanged).map_err(core_err)
    }
    /// Back to the initial level, ledger cleared.
    fn reset(&mut self) {
        self.tank.reset()
    }
    /// Level ``E_tank`` [J].
    #[getter]
    fn level(&self) -> f64 {
        self.tank.level()
    }
    /// Level as an exact integer number of attojoules.
    #[getter]
    fn level_attojoules(&self) -> i128 {
        self.tank.level_attojoules()
    }
    /// Initial level [J].
    #[getter]
    fn initial(&self) -> f64 {
        self.tank.initial()
    }
    /// Σ budget credited [J].
    #[getter]
    fn credited(&self) -> f64 {
        self.tank.credited()
    }
    /// Σ energy debited [J].
    #[getter]
    fn debited(&self) -> f64 {
        self.tank.debited()
    }
    /// The latched ledger fault, or ``None``: ``{"first_op": int, "count": int}`` once a result
    /// left the ledger's range (±5e19 J) and saturated; the tank then credits no more budget.
    #[getter]
    fn fault<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        fault_dict(py, self.tank.fault())
    }
    fn __repr__(&self) -> String {
        format!("EnergyTank(level={})", self.tank.level())
    }
}

/// A tank fault as ``{"first_op": int, "count": int}`` (``first_op`` is the tick index in a
/// loop controller), or ``None``.
pub fn fault_dict<'py>(
    py: Python<'py>,
    f: Option<easc_core::energy::TankFault>,
) -> PyResult<Option<Bound<'py, PyDict>>> {
    let Some(f) = f else { return Ok(None) };
    let d = PyDict::new(py);
    d.set_item("first_op", f.first_op)?;
    d.set_item("count", f.count)?;
    Ok(Some(d))
}

// ---------------------------------------------------------------------------------------------
// EnergySampler

/// Build the port signals of a causality from plain arrays.
trait Signals<const N: usize>: Causality<N> {
    fn steering_of(a: [f64; N]) -> Self::Steering;
    fn feedback_of(a: [f64; N]) -> Self::Feedback;
}
impl<const N: usize> Signals<N> for ForcePosition {
    fn steering_of(a: [f64; N]) -> Force<N> {
        Force(a)
    }
    fn feedback_of(a: [f64; N]) -> Position<N> {
        Position(a)
    }
}
impl<const N: usize> Signals<N> for VelocityMomentum {
    fn steering_of(a: [f64; N]) -> Velocity<N> {
        Velocity(a)
    }
    fn feedback_of(a: [f64; N]) -> Momentum<N> {
        Momentum(a)
    }
}

type FpSampler<const N: usize> = EnergySampler<ForcePosition, N>;
type VmSampler<const N: usize> = EnergySampler<VelocityMomentum, N>;
easc_core::dimension_enum! {
    enum AnyFpSampler = FpSampler;
}
easc_core::dimension_enum! {
    enum AnyVmSampler = VmSampler;
}
enum AnySampler {
    Fp(AnyFpSampler),
    Vm(AnyVmSampler),
}

macro_rules! with_sampler {
    ($e:expr, $v:ident => $body:expr) => {
        match $e {
            AnySampler::Fp(s) => with_n!(AnyFpSampler, s, $v => $body),
            AnySampler::Vm(s) => with_n!(AnyVmSampler, s, $v => $body),
        }
    };
}

fn sample_impl<C: Signals<N>, const N: usize>(
    s: &mut EnergySampler<C, N>,
    st: &Bound<'_, PyAny>,
    fb: &Bound<'_, PyAny>,
) -> PyResult<f64> {
    let st = C::steering_of(vin::<N>("held_steering", st, false)?);
    let fb = C::feedback_of(vin::<N>("feedback", fb, false)?);
    s.sample(&st, &fb).map_err(core_err)
}

fn reset_impl<C: Signals<N>, const N: usize>(
    s: &mut EnergySampler<C, N>,
    fb: &Bound<'_, PyAny>,
) -> PyResult<()> {
    let a = vin::<N>("feedback", fb, false)?;
    finite_signal("feedback", &a)?;
    s.reset(C::feedback_of(a));
    Ok(())
}

fn prev_impl<'py, C: Signals<N>, const N: usize>(
    py: Python<'py>,
    s: &EnergySampler<C, N>,
) -> PyResult<Bound<'py, PyAny>> {
    vout(py, C::feedback(s.previous_feedback()))
}

/// Energy sampling on one power port (paper eq. 3/4): ``dH(k) = St(k) . (Fb(k) - Fb(k-1))``.
///
/// ``St(k)`` is the steering held over the interval ending at the feedback sample ``Fb(k)``.
/// The sampler only reads the signals; it never alters them.
///
/// Parameters
/// ----------
/// initial_feedback : float or sequence of float
///     ``Fb(-1)``, the feedback before the first tick (its length sets the dimension).
/// causality : {"force_position", "velocity_momentum"}, default "force_position"
///     Force steering with position feedback (eq. 1), or velocity steering with momentum
///     feedback (eq. 2).
///
/// Examples
/// --------
/// >>> from easc import EnergySampler
/// >>> s = EnergySampler(0.0)
/// >>> s.sample(2.0, 0.5)        # 2 N held while the robot moved 0.5 m
/// 1.0
/// >>> s.previous_feedback
/// 0.5
#[pyclass(name = "EnergySampler", module = "easc._easc")]
pub struct PyEnergySampler {
    s: AnySampler,
    causality: &'static str,
}

#[pymethods]
impl PyEnergySampler {
    #[new]
    #[pyo3(signature = (initial_feedback, causality = "force_position"))]
    fn new(initial_feedback: &Bound<'_, PyAny>, causality: &str) -> PyResult<Self> {
        let n = infer_dof(None, &[initial_feedback])?;
        let fp = match causality {
            "force_position" => true,
            "velocity_momentum" => false,
            o => {
                return Err(PyValueError::new_err(format!(
                    "invalid parameter `causality` = {o:?}: expected \"force_position\" or \"velocity_momentum\""
                )))
            }
        };
        fn mk<C: Signals<N>, const N: usize>(
            fb: &Bound<'_, PyAny>,
        ) -> PyResult<EnergySampler<C, N>> {
            let a = vin::<N>("initial_feedback", fb, false)?;
            finite_signal("initial_feedback", &a)?;
            Ok(EnergySampler::new(C::feedback_of(a)))
        }
        let s = easc_core::with_dimension!(n, N => match fp {
            true => AnySampler::Fp(AnyFpSampler::from(mk::<ForcePosition, N>(initial_feedback)?)),
            false => AnySampler::Vm(AnyVmSampler::from(mk::<VelocityMomentum, N>(initial_feedback)?)),
        }, _ => return Err(dof_err(n)));
        Ok(Self {
            s,
            causality: if fp {
                "force_position"
            } else {
                "velocity_momentum"
            },
        })
    }

    /// One tick: ``dH(k)`` [J] from the held steering and the new feedback; stores ``Fb(k)``.
    /// A non-finite signal raises ``ValueError`` and leaves the stored feedback unchanged.
    fn sample(
        &mut self,
        held_steering: &Bound<'_, PyAny>,
        feedback: &Bound<'_, PyAny>,
    ) -> PyResult<f64> {
        with_sampler!(&mut self.s, s => sample_impl(s, held_steering, feedback))
    }
    /// Reset ``Fb(k-1)``.
    fn reset(&mut self, feedback: &Bound<'_, PyAny>) -> PyResult<()> {
        with_sampler!(&mut self.s, s => reset_impl(s, feedback))
    }
    /// ``Fb(k-1)``, the feedback sample of the previous tick.
    #[getter]
    fn previous_feedback<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        with_sampler!(&self.s, s => prev_impl(py, s))
    }
    /// ``"force_position"`` or ``"velocity_momentum"``.
    #[getter]
    fn causality(&self) -> &'static str {
        self.causality
    }
}

// ---------------------------------------------------------------------------------------------
// Pid

dyn_enum!(AnyPid, PidBox = Pid);

fn gains<const N: usize>(
    kp: &Bound<'_, PyAny>,
    ki: &Bound<'_, PyAny>,
    kd: &Bound<'_, PyAny>,
    force_limit: &Bound<'_, PyAny>,
) -> PyResult<PidGains<N>> {
    Ok(PidGains {
        kp: vin("kp", kp, true)?,
        ki: vin("ki", ki, true)?,
        kd: vin("kd", kd, true)?,
        force_limit: vin("force_limit", force_limit, true)?,
    })
}

fn pid_step<'py, const N: usize>(
    py: Python<'py>,
    p: &mut Pid<N>,
    sp: &Bound<'py, PyAny>,
    fb: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let sp = vin::<N>("setpoint", sp, false)?;
    let fb = vin::<N>("feedback", fb, false)?;
    finite_signal("setpoint", &sp)?;
    finite_signal("feedback", &fb)?;
    vout(py, &p.step(&Position(sp), &Position(fb)).0)
}

/// Discrete PID on force with position feedback.
///
/// ``F(k) = sat(Kp e(k) + Ki I(k) + Kd (e(k) - e(k-1))/T)``, ``I(k) = I(k-1) + T e(k)``,
/// ``e = sp - x``; derivative zero at the first tick; conditional-integration anti-windup.
/// ``E_pot = 1/2 Σ Kp e²`` (the virtual spring of the proportional action).
///
/// Parameters
/// ----------
/// kp, ki, kd : float or sequence of float
///     Gains [N/m], [N/(m s)], [N s/m], each >= 0 (a scalar applies to every DOF).
/// period : float
///     Sample period T [s], > 0.
/// force_limit : float or sequence of float, default inf
///     Symmetric force limit [N], > 0.
/// dof : int, optional
///     Degrees of freedom (default: from the longest sequence argument, else 1).
///
/// Examples
/// --------
/// >>> from easc import Pid
/// >>> pid = Pid(400.0, 1000.0, 40.0, 1e-3)
/// >>> round(pid.step(0.01, 0.0), 9)          # Kp e + Ki T e (no D at the first tick)
/// 4.01
/// >>> round(pid.potential_energy(), 9)        # 1/2 Kp e^2
/// 0.02
#[pyclass(name = "Pid", module = "easc._easc")]
pub struct PyPid {
    p: AnyPid,
}

#[pymethods]
impl PyPid {
    #[new]
    #[pyo3(signature = (kp, ki, kd, period, force_limit = None, dof = None))]
    fn new(
        py: Python<'_>,
        kp: &Bound<'_, PyAny>,
        ki: &Bound<'_, PyAny>,
        kd: &Bound<'_, PyAny>,
        period: f64,
        force_limit: Option<&Bound<'_, PyAny>>,
        dof: Option<usize>,
    ) -> PyResult<Self> {
        let inf = f64::INFINITY.into_pyobject(py)?.into_any();
        let fl = force_limit.unwrap_or(&inf);
        let n = infer_dof(dof, &[kp, ki, kd, fl])?;
        fn mk<const N: usize>(
            kp: &Bound<'_, PyAny>,
            ki: &Bound<'_, PyAny>,
            kd: &Bound<'_, PyAny>,
            fl: &Bound<'_, PyAny>,
            period: f64,
        ) -> PyResult<Pid<N>> {
            Pid::new("pid", gains::<N>(kp, ki, kd, fl)?, period).map_err(core_err)
        }
        let p = easc_core::with_dimension!(n, N => AnyPid::from(Box::new(mk::<N>(kp, ki, kd, fl, period)?)),
            _ => return Err(dof_err(n)));
        Ok(Self { p })
    }
    /// One tick: force [N] from ``setpoint`` and ``feedback`` positions [m].
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        setpoint: &Bound<'py, PyAny>,
        feedback: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        with_n!(AnyPid, &mut self.p, p => pid_step(py, p, setpoint, feedback))
    }
    /// ``E_pot = 1/2 Σ Kp e²`` [J] at the last tick.
    fn potential_energy(&self) -> f64 {
        with_n!(AnyPid, &self.p, p => p.potential_energy())
    }
    /// Error ``sp - x`` of the last tick [m].
    #[getter]
    fn error<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        with_n!(AnyPid, &self.p, p => vout(py, p.error()))
    }
    /// Integral state ``I`` [m s].
    #[getter]
    fn integral<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        with_n!(AnyPid, &self.p, p => vout(py, p.integral()))
    }
    /// Clear the integral and the derivative memory.
    fn reset(&mut self) {
        with_n!(AnyPid, &mut self.p, p => p.reset())
    }
}

// ---------------------------------------------------------------------------------------------
// LoopController

struct Lc<const N: usize> {
    lc: LoopController<N>,
    out: LoopOutput<N>,
}
dyn_enum!(AnyLc, LcBox = Lc);

fn lc_tick<'py, const N: usize>(
    py: Python<'py>,
    l: &mut Lc<N>,
    sp: &Bound<'py, PyAny>,
    dh_budget: f64,
    fb: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let sp = vin::<N>("setpoint", sp, false)?;
    let fb = vin::<N>("feedback", fb, false)?;
    l.lc.tick_into(&Position(sp), dh_budget, &Position(fb), &mut l.out)
        .map_err(core_err)?;
    vout(py, &l.out.force.0)
}

/// Loop controller (paper Fig. 3/7): PID control law + energy observer (sampling + tank).
///
/// Per tick with setpoint ``sp(k)``, budget ``dH_budget(k)`` and position feedback ``x(k)``:
/// ``dH_ex(k) = F(k-1) (x(k) - x(k-1))``; ``E_tank += dH_budget - dH_ex``; ``F(k) = PID``;
/// ``E_kin = 1/2 m ((x(k) - x(k-1))/T)²``.
///
/// Parameters
/// ----------
/// kp, ki, kd : float or sequence of float
///     PID gains (see :class:`Pid`).
/// period : float
///     Sample period [s].
/// mass : float or sequence of float
///     Robot mass used to estimate ``E_kin`` [kg].
/// initial_position : float or sequence of float, default 0.0
///     Robot position before the first tick [m].
/// tank_initial : float, default 0.0
///     Initial tank level [J].
/// force_limit : float or sequence of float, default inf
/// dof : int, optional
///
/// Examples
/// --------
/// >>> from easc import LoopController
/// >>> lc = LoopController(400.0, 0.0, 0.0, 1e-3, 1.0)
/// >>> lc.tick(0.01, 0.5, 0.0)      # F = Kp e; nothing exchanged yet
/// 4.0
/// >>> lc.tick(0.01, 0.0, 0.002)    # 4 N held over 2 mm: 8 mJ left the tank
/// 3.2
/// >>> round(lc.dH_ex, 12), round(lc.E_tank, 12)
/// (0.008, 0.492)
#[pyclass(name = "LoopController", module = "easc._easc")]
pub struct PyLoopController {
    l: AnyLc,
}

#[pymethods]
impl PyLoopController {
    #[new]
    #[pyo3(signature = (kp, ki, kd, period, mass, initial_position = None, tank_initial = 0.0, force_limit = None, dof = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        kp: &Bound<'_, PyAny>,
        ki: &Bound<'_, PyAny>,
        kd: &Bound<'_, PyAny>,
        period: f64,
        mass: &Bound<'_, PyAny>,
        initial_position: Option<&Bound<'_, PyAny>>,
        tank_initial: f64,
        force_limit: Option<&Bound<'_, PyAny>>,
        dof: Option<usize>,
    ) -> PyResult<Self> {
        let inf = f64::INFINITY.into_pyobject(py)?.into_any();
        let zero = 0.0f64.into_pyobject(py)?.into_any();
        let fl = force_limit.unwrap_or(&inf);
        let x0 = initial_position.unwrap_or(&zero);
        let n = infer_dof(dof, &[kp, ki, kd, fl, mass, x0])?;
        let mk = |n: usize| -> PyResult<AnyLc> {
            fn one<const N: usize>(
                kp: &Bound<'_, PyAny>,
                ki: &Bound<'_, PyAny>,
                kd: &Bound<'_, PyAny>,
                fl: &Bound<'_, PyAny>,
                period: f64,
                mass: &Bound<'_, PyAny>,
                x0: &Bound<'_, PyAny>,
                tank_initial: f64,
            ) -> PyResult<Box<Lc<N>>> {
                let g = gains::<N>(kp, ki, kd, fl)?;
                let m = vin::<N>("mass", mass, true)?;
                let x = vin::<N>("initial_position", x0, true)?;
                let tank = EnergyTank::new(tank_initial).map_err(core_err)?;
                let lc = LoopController::new(g, period, m, Position(x), tank).map_err(core_err)?;
                Ok(Box::new(Lc {
                    lc,
                    out: LoopOutput::default(),
                }))
            }
            Ok(
                easc_core::with_dimension!(n, N => AnyLc::from(one::<N>(kp, ki, kd, fl, period, mass, x0, tank_initial)?),
                _ => return Err(dof_err(n))),
            )
        };
        Ok(Self { l: mk(n)? })
    }

    /// One tick; returns the force ``F(k)`` [N] to hold until the next tick. A non-finite input
    /// raises ``ValueError`` and leaves the controller unchanged.
    fn tick<'py>(
        &mut self,
        py: Python<'py>,
        setpoint: &Bound<'py, PyAny>,
        dh_budget: f64,
        feedback: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        guard(
            "LoopController.tick",
            || with_n!(AnyLc, &mut self.l, l => lc_tick(py, l, setpoint, dh_budget, feedback)),
        )
    }
    /// Credit budget without a control step [J]; returns the tank level.
    fn credit(&mut self, dh_budget: f64) -> PyResult<f64> {
        with_n!(AnyLc, &mut self.l, l => l.lc.credit(dh_budget).map_err(core_err))
    }
    /// Energy exchanged in the last tick [J].
    #[getter]
    #[allow(non_snake_case)]
    fn dH_ex(&self) -> f64 {
        with_n!(AnyLc, &self.l, l => l.out.dh_ex)
    }
    /// Tank level [J].
    #[getter]
    #[allow(non_snake_case)]
    fn E_tank(&self) -> f64 {
        with_n!(AnyLc, &self.l, l => l.lc.tank().level())
    }
    /// Potential energy of the control law at the last tick [J].
    #[getter]
    #[allow(non_snake_case)]
    fn E_pot(&self) -> f64 {
        with_n!(AnyLc, &self.l, l => l.out.e_pot)
    }
    /// Kinetic energy estimate of the last tick [J].
    #[getter]
    #[allow(non_snake_case)]
    fn E_kin(&self) -> f64 {
        with_n!(AnyLc, &self.l, l => l.out.e_kin)
    }
    /// The force held since the last tick [N].
    #[getter]
    fn held_force<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        with_n!(AnyLc, &self.l, l => vout(py, &l.lc.held_force().0))
    }
    /// A copy of the observer's tank.
    #[getter]
    fn tank(&self) -> PyEnergyTank {
        with_n!(AnyLc, &self.l, l => PyEnergyTank { tank: *l.lc.tank() })
    }
}

// ---------------------------------------------------------------------------------------------
// MassDamper

dyn_enum!(AnyMd, MdBox = MassDamper);

fn md_step<'py, const N: usize>(
    py: Python<'py>,
    m: &mut MassDamper<N>,
    f: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let f = vin::<N>("force", f, false)?;
    vout(py, &m.step(&Force(f)).map_err(core_err)?.0)
}

/// N-DOF decoupled mass–damper ``m v' = F - b v``, ``x' = v`` (robot model or physical system).
///
/// Parameters
/// ----------
/// mass : float or sequence of float
///     [kg], > 0.
/// damping : float or sequence of float
///     Viscous friction [N s/m], >= 0.
/// period : float
///     Sample period [s], > 0.
/// position, velocity : float or sequence of float, default 0.0
///     Initial state [m], [m/s].
/// integrator : {"exact_zoh", "semi_implicit_euler"}, default "exact_zoh"
/// dof : int, optional
///
/// Examples
/// --------
/// >>> from easc import MassDamper
/// >>> md = MassDamper(1.0, 0.0, 0.1)
/// >>> round(md.step(1.0), 12)      # x = F T² / (2 m) without friction
/// 0.005
/// >>> round(md.velocity, 12)
/// 0.1
#[pyclass(name = "MassDamper", module = "easc._easc")]
pub struct PyMassDamper {
    m: AnyMd,
}

#[pymethods]
impl PyMassDamper {
    #[new]
    #[pyo3(signature = (mass, damping, period, position = None, velocity = None, integrator = "exact_zoh", dof = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        mass: &Bound<'_, PyAny>,
        damping: &Bound<'_, PyAny>,
        period: f64,
        position: Option<&Bound<'_, PyAny>>,
        velocity: Option<&Bound<'_, PyAny>>,
        integrator: &str,
        dof: Option<usize>,
    ) -> PyResult<Self> {
        let zero = 0.0f64.into_pyobject(py)?.into_any();
        let x0 = position.unwrap_or(&zero);
        let v0 = velocity.unwrap_or(&zero);
        let integ: Integrator = crate::scenario::parse_name("integrator", integrator)?;
        let n = infer_dof(dof, &[mass, damping, x0, v0])?;
        let mk = || -> PyResult<AnyMd> {
            fn one<const N: usize>(
                mass: &Bound<'_, PyAny>,
                damping: &Bound<'_, PyAny>,
                x0: &Bound<'_, PyAny>,
                v0: &Bound<'_, PyAny>,
                integrator: Integrator,
                period: f64,
            ) -> PyResult<Box<MassDamper<N>>> {
                let p = MassDamperParams {
                    mass: vin("mass", mass, true)?,
                    damping: vin("damping", damping, true)?,
                    position: vin("position", x0, true)?,
                    velocity: vin("velocity", v0, true)?,
                    integrator,
                };
                easc_core::limits::check_mass_damper("mass_damper", &p).map_err(core_err)?;
                easc_core::limits::PERIOD
                    .check(|| "mass_damper.period".into(), period)
                    .map_err(core_err)?;
                Ok(Box::new(
                    MassDamper::new("mass_damper", p, period).map_err(core_err)?,
                ))
            }
            Ok(
                easc_core::with_dimension!(n, N => AnyMd::from(one::<N>(mass, damping, x0, v0, integ, period)?),
                _ => return Err(dof_err(n))),
            )
        };
        Ok(Self { m: mk()? })
    }
    /// Advance one period with ``force`` [N] held; returns the new position [m].
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        force: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        with_n!(AnyMd, &mut self.m, m => md_step(py, m, force))
    }
    /// Position [m].
    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        with_n!(AnyMd, &self.m, m => vout(py, &m.position().0))
    }
    /// Velocity [m/s].
    #[getter]
    fn velocity<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        with_n!(AnyMd, &self.m, m => vout(py, &m.velocity().0))
    }
    /// Momentum ``m v`` [kg m/s].
    #[getter]
    fn momentum<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        with_n!(AnyMd, &self.m, m => vout(py, &m.momentum().0))
    }
    /// Kinetic energy ``1/2 Σ m v²`` [J].
    #[getter]
    fn kinetic_energy(&self) -> f64 {
        with_n!(AnyMd, &self.m, m => m.kinetic_energy())
    }
}

// ---------------------------------------------------------------------------------------------
// Trajectory

dyn_enum!(AnyTraj, TrajBox = Trajectory);

fn traj_new<const N: usize>(
    start: &Bound<'_, PyAny>,
    waypoints: &Bound<'_, PyAny>,
    profile: Profile,
) -> PyResult<Trajectory<N>> {
    let err = || {
        PyTypeError::new_err(format!(
            "`waypoints` must be a sequence of (goal, duration) pairs, goal a number or {N} numbers"
        ))
    };
    if waypoints.is_instance_of::<PyString>() {
        return Err(err());
    }
    let items: Vec<(Bound<'_, PyAny>, f64)> = waypoints.extract().map_err(|_| err())?;
    let mut segs = Vec::with_capacity(items.len());
    for (i, (g, d)) in items.iter().enumerate() {
        segs.push(Segment {
            goal: vin::<N>(&format!("waypoints[{i}].goal"), g, true)?,
            duration: *d,
        });
    }
    Trajectory::new(vin::<N>("start", start, true)?, &segs, profile).map_err(core_err)
}

fn traj_eval<'py, const N: usize>(
    py: Python<'py>,
    t: &Trajectory<N>,
    tau: f64,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    if !tau.is_finite() {
        return Err(PyValueError::new_err(format!(
            "invalid value `tau` = {tau}: expected a finite time [s]"
        )));
    }
    let (p, v) = t.evaluate(tau);
    Ok((vout(py, &p.0)?, vout(py, &v.0)?))
}

/// A trajectory through one or several waypoints (setpoint computing), at nominal time ``tau``.
///
/// Parameters
/// ----------
/// start : float or sequence of float
///     Start position [m] (its length, or the goals', sets the dimension).
/// waypoints : sequence of (goal, duration)
///     Go to ``goal`` [m] in ``duration`` [s] (> 0), one pair per segment.
/// profile : {"linear", "minimum_jerk"}, default "linear"
/// dof : int, optional
///
/// Examples
/// --------
/// >>> from easc import Trajectory
/// >>> tr = Trajectory(0.0, [(1.0, 1.0), (0.5, 2.0)])
/// >>> tr.evaluate(0.25)           # (position [m], velocity [m/s])
/// (0.25, 1.0)
/// >>> tr.evaluate(2.0)[0], tr.duration
/// (0.75, 3.0)
#[pyclass(name = "Trajectory", module = "easc._easc", frozen)]
pub struct PyTrajectory {
    t: AnyTraj,
}

impl PyTrajectory {
    fn dof(&self) -> usize {
        self.t.dimension()
    }
}

#[pymethods]
impl PyTrajectory {
    #[new]
    #[pyo3(signature = (start, waypoints, profile = "linear", dof = None))]
    fn new(
        start: &Bound<'_, PyAny>,
        waypoints: &Bound<'_, PyAny>,
        profile: &str,
        dof: Option<usize>,
    ) -> PyResult<Self> {
        let profile: Profile = crate::scenario::parse_name("profile", profile)?;
        let mut probes: Vec<Bound<'_, PyAny>> = vec![start.clone()];
        if let Ok(items) = waypoints.extract::<Vec<(Bound<'_, PyAny>, Bound<'_, PyAny>)>>() {
            probes.extend(items.into_iter().map(|(g, _)| g));
        }
        let refs: Vec<&Bound<'_, PyAny>> = probes.iter().collect();
        let n = infer_dof(dof, &refs)?;
        let t = easc_core::with_dimension!(n, N => AnyTraj::from(Box::new(traj_new::<N>(start, waypoints, profile)?)),
            _ => return Err(dof_err(n)));
        Ok(Self { t })
    }
    /// Setpoint position [m] and velocity d sp/d tau [m/s] at nominal time ``tau`` [s].
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        tau: f64,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        with_n!(AnyTraj, &self.t, t => traj_eval(py, t, tau))
    }
    /// Nominal duration of the whole plan [s].
    #[getter]
    fn duration(&self) -> f64 {
        with_n!(AnyTraj, &self.t, t => t.duration())
    }
    /// Final waypoint [m].
    #[getter]
    fn goal<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        with_n!(AnyTraj, &self.t, t => vout(py, t.goal()))
    }
    /// Degrees of freedom.
    #[getter]
    #[pyo3(name = "dof")]
    fn dof_py(&self) -> usize {
        self.dof()
    }
}

// ---------------------------------------------------------------------------------------------
// EnergyEstimator

struct Est<const N: usize> {
    e: EnergyEstimator<N>,
    out: Option<EstimatorOutput<N>>,
    period: f64,
}
dyn_enum!(AnyEst, EstBox = Est);

fn est_step<const N: usize>(e: &mut Est<N>, sp: &Bound<'_, PyAny>) -> PyResult<f64> {
    let sp = vin::<N>("setpoint", sp, false)?;
    finite_signal("setpoint", &sp)?;
    let o = e.e.step(&Position(sp));
    e.out = Some(o);
    Ok(o.dh_budget)
}

fn est_out<'py, const N: usize>(
    py: Python<'py>,
    e: &Est<N>,
    which: u8,
) -> PyResult<Bound<'py, PyAny>> {
    match (&e.out, which) {
        (None, _) => Ok(py.None().into_bound(py)),
        (Some(o), 0) => vout(py, &o.x_model.0),
        (Some(o), 1) => vout(py, &o.steering_model),
        (Some(o), _) => Ok(o.e_kin_model.into_pyobject(py)?.into_any()),
    }
}

fn est_preview<'py, const N: usize>(
    py: Python<'py>,
    e: &Est<N>,
    t: &PyTrajectory,
    ticks: Option<usize>,
) -> PyResult<Bound<'py, PyDict>>
where
    AnyTraj: Variant<N, Inner = TrajBox<N>>,
{
    let tr = Variant::<N>::get(&t.t).ok_or_else(|| {
        PyValueError::new_err(format!(
            "invalid parameter `trajectory`: it has {} degrees of freedom, the estimator {N}",
            t.dof()
        ))
    })?;
    let ticks = ticks.unwrap_or_else(|| (tr.duration() / e.period - 1e-9).ceil().max(0.0) as usize);
    if ticks > 100_000_000 {
        return Err(PyValueError::new_err(format!(
            "invalid parameter `ticks` = {ticks}: expected at most 1e8"
        )));
    }
    let prof = py.detach(|| e.e.preview(tr, e.period, ticks));
    let d = PyDict::new(py);
    d.set_item("quanta", prof.quanta.clone().into_pyarray(py))?;
    d.set_item("cumulative", prof.cumulative.clone().into_pyarray(py))?;
    if N == 1 {
        let xm: Vec<f64> = prof.x_model.iter().map(|x| x[0]).collect();
        d.set_item("x_model", xm.into_pyarray(py))?;
    } else {
        let mut a = numpy::ndarray::Array2::<f64>::zeros((prof.x_model.len(), N));
        for (i, x) in prof.x_model.iter().enumerate() {
            for j in 0..N {
                a[[i, j]] = x[j];
            }
        }
        d.set_item("x_model", a.into_pyarray(py))?;
    }
    d.set_item("total", prof.total())?;
    Ok(d)
}

/// Energy estimator (paper Fig. 5/6): a loop-controller model (PID) and a robot model
/// (mass-damper) simulated in lockstep with the setpoints; each tick yields the budget
/// ``dH_budget(k) = F_m(k-1) (x_m(k) - x_m(k-1))``, the energy the modelled robot took.
///
/// Parameters
/// ----------
/// kp, ki, kd : float or sequence of float
///     Gains of the loop-controller model.
/// period : float
///     Sample period [s].
/// mass, damping : float or sequence of float
///     Robot model [kg], [N s/m].
/// force_limit : float or sequence of float, default inf
/// position : float or sequence of float, default 0.0
///     Initial model position [m].
/// dof : int, optional
///
/// Examples
/// --------
/// >>> from easc import EnergyEstimator, Trajectory
/// >>> est = EnergyEstimator(400.0, 1000.0, 40.0, 1e-3, 1.0, 1.0)
/// >>> p = est.preview(Trajectory(0.0, [(1.0, 1.0)]))   # the paper's plan, ahead of time
/// >>> round(p["total"], 4), p["quanta"].shape
/// (1.5128, (1001,))
/// >>> est.step(0.0), est.x_model                       # lockstep, tick by tick
/// (0.0, 0.0)
#[pyclass(name = "EnergyEstimator", module = "easc._easc")]
pub struct PyEnergyEstimator {
    e: AnyEst,
}

#[pymethods]
impl PyEnergyEstimator {
    #[new]
    #[pyo3(signature = (kp, ki, kd, period, mass, damping, force_limit = None, position = None, dof = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        kp: &Bound<'_, PyAny>,
        ki: &Bound<'_, PyAny>,
        kd: &Bound<'_, PyAny>,
        period: f64,
        mass: &Bound<'_, PyAny>,
        damping: &Bound<'_, PyAny>,
        force_limit: Option<&Bound<'_, PyAny>>,
        position: Option<&Bound<'_, PyAny>>,
        dof: Option<usize>,
    ) -> PyResult<Self> {
        let inf = f64::INFINITY.into_pyobject(py)?.into_any();
        let zero = 0.0f64.into_pyobject(py)?.into_any();
        let fl = force_limit.unwrap_or(&inf);
        let x0 = position.unwrap_or(&zero);
        let n = infer_dof(dof, &[kp, ki, kd, fl, mass, damping, x0])?;
        #[allow(clippy::too_many_arguments)]
        fn one<const N: usize>(
            kp: &Bound<'_, PyAny>,
            ki: &Bound<'_, PyAny>,
            kd: &Bound<'_, PyAny>,
            fl: &Bound<'_, PyAny>,
            period: f64,
            mass: &Bound<'_, PyAny>,
            damping: &Bound<'_, PyAny>,
            x0: &Bound<'_, PyAny>,
        ) -> PyResult<Box<Est<N>>> {
            let g = gains::<N>(kp, ki, kd, fl)?;
            let robot = MassDamperParams {
                mass: vin("mass", mass, true)?,
                damping: vin("damping", damping, true)?,
                position: vin("position", x0, true)?,
                velocity: [0.0; N],
                integrator: Integrator::ExactZoh,
            };
            easc_core::limits::check_mass_damper("model", &robot).map_err(core_err)?;
            let e = EnergyEstimator::new(g, robot, None, period).map_err(core_err)?;
            Ok(Box::new(Est {
                e,
                out: None,
                period,
            }))
        }
        let e = easc_core::with_dimension!(n, N => AnyEst::from(one::<N>(kp, ki, kd, fl, period, mass, damping, x0)?),
            _ => return Err(dof_err(n)));
        Ok(Self { e })
    }
    /// One lockstep tick with the setpoint sent this tick; returns ``dH_budget`` [J].
    fn step(&mut self, setpoint: &Bound<'_, PyAny>) -> PyResult<f64> {
        with_n!(AnyEst, &mut self.e, e => est_step(e, setpoint))
    }
    /// Budget profile of a planned trajectory, computed ahead of time on a copy of this
    /// estimator (paper 6.3): dict with ``quanta``, ``cumulative``, ``x_model`` (arrays over
    /// nominal ticks ``0..ticks``) and ``total`` [J]. ``ticks`` defaults to the plan's length.
    #[pyo3(signature = (trajectory, ticks = None))]
    fn preview<'py>(
        &self,
        py: Python<'py>,
        trajectory: PyRef<'py, PyTrajectory>,
        ticks: Option<usize>,
    ) -> PyResult<Bound<'py, PyDict>> {
        with_n!(AnyEst, &self.e, e => est_preview(py, e, &trajectory, ticks))
    }
    /// Model position of the last tick [m] (None before the first).
    #[getter]
    fn x_model<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        with_n!(AnyEst, &self.e, e => est_out(py, e, 0))
    }
    /// Force of the loop-controller model of the last tick [N] (None before the first).
    #[getter]
    fn force_model<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        with_n!(AnyEst, &self.e, e => est_out(py, e, 1))
    }
    /// Kinetic energy of the robot model at the last tick [J] (None before the first).
    #[getter]
    fn e_kin_model<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        with_n!(AnyEst, &self.e, e => est_out(py, e, 2))
    }
}

/// Register this module's classes.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyEnergyTank>()?;
    m.add_class::<PyEnergySampler>()?;
    m.add_class::<PyPid>()?;
    m.add_class::<PyLoopController>()?;
    m.add_class::<PyMassDamper>()?;
    m.add_class::<PyTrajectory>()?;
    m.add_class::<PyEnergyEstimator>()?;
    Ok(())
}
