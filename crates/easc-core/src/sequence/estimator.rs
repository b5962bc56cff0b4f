use super::Trajectory;
use crate::control::{ControlLaw, Pid, PidGains};
use crate::energy::EnergySampler;
use crate::error::{Error, Result};
use crate::memory::{bytes_for, check_fits, try_vec};
use crate::plant::{Environment, MassDamper, MassDamperParams, PhysicalSystem, WallContact};
use crate::ports::{Causality, Position, Velocity};
use std::sync::{Arc, OnceLock};

/// What the estimator produces each tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorOutput<const N: usize> {
    /// `ΔH_budget(k)` [J] (eq. 3) for the interval that just ended.
    pub dh_budget: f64,
    /// Model position `x̃(k)` [m].
    pub x_model: Position<N>,
    /// Model steering `S̃t_LC(k)` (force [N], or velocity [m/s] on a velocity/momentum port),
    /// held over the next interval.
    pub steering_model: [f64; N],
    /// Kinetic energy of the robot model [J].
    pub e_kin_model: f64,
}

impl<const N: usize> Default for EstimatorOutput<N> {
    fn default() -> Self {
        Self {
            dh_budget: 0.0,
            x_model: Position::ZERO,
            steering_model: [0.0; N],
            e_kin_model: 0.0,
        }
    }
}

/// The energy-estimator slot of the EaSC (paper Fig. 5): anything that, given the setpoint
/// sent this tick, predicts the energy the loop controller will exchange with the robot.
/// [`EnergyEstimator`] (models of the loop controller, the robot and the environment) is the
/// paper's; the preview methods are provided.
pub trait Estimator<const N: usize>: Clone + std::fmt::Debug + Send + Sync + 'static {
    /// One lockstep tick with the setpoint sent this tick (assumed finite). Allocates nothing.
    fn step(&mut self, setpoint: &Position<N>) -> EstimatorOutput<N>;

    /// The kinetic energy the robot model would have moving at `velocity` [J], or `None` if
    /// the estimator cannot tell (the [`Guaranteed`](super::Guaranteed) adaptation's kinetic
    /// reference, docs/adaptation.md). Default: `None`.
    fn kinetic_energy_at(&self, velocity: &Velocity<N>) -> Option<f64> {
        let _ = velocity;
        None
    }

    /// Run a copy of this estimator over `trajectory` sampled every `period` for `ticks + 1`
    /// ticks (nominal time `0, T, …, ticks·T`) and return the budget profile. Allocates (it is
    /// a planning-time call, not a per-tick one); aborts like any allocation if the profile does
    /// not fit in memory — see [`try_preview`](Self::try_preview) for the bounded form.
    fn preview(&self, trajectory: &Trajectory<N>, period: f64, ticks: usize) -> BudgetProfile<N> {
        let mut p = BudgetProfile::empty(period);
        p.quanta.reserve_exact(ticks + 1);
        p.cumulative.reserve_exact(ticks + 1);
        p.x_model.reserve_exact(ticks + 1);
        fill(self, trajectory, &mut p, ticks);
        p
    }

    /// [`preview`](Self::preview), refused up front with [`Error::TooLarge`] (naming the tick
    /// count, the estimate and the limit) if the profile would exceed [`PREVIEW_MAX_BYTES`] or
    /// the memory available to the process.
    fn try_preview(
        &self,
        trajectory: &Trajectory<N>,
        period: f64,
        ticks: u64,
    ) -> Result<BudgetProfile<N>> {
        let n = ticks.saturating_add(1);
        let estimate = bytes_for(n, BudgetProfile::<N>::BYTES_PER_TICK);
        let what = || {
            format!(
                "the preview budget profile of the plan ({n} ticks of {period} s, budget source \"preview\")"
            )
        };
        if estimate > PREVIEW_MAX_BYTES {
            return Err(Error::TooLarge {
                what: what(),
                estimate,
                limit: PREVIEW_MAX_BYTES,
                limit_source: "the preview limit: a shorter plan, a longer period or budget source \"lockstep\" fits",
            });
        }
        check_fits(what, estimate)?;
        let mut p = BudgetProfile::empty(period);
        p.quanta = try_vec(n, what)?;
        p.cumulative = try_vec(n, what)?;
        p.x_model = try_vec(n, what)?;
        fill(self, trajectory, &mut p, ticks as usize);
        Ok(p)
    }

    /// A profile that holds only the plan's total, computed on first use by streaming a copy of
    /// this estimator over the plan in constant memory (for the lockstep budget source, whose
    /// ticks never read the profile).
    fn lazy_total(&self, trajectory: &Trajectory<N>, period: f64, ticks: u64) -> BudgetProfile<N> {
        let mut p = BudgetProfile::empty(period);
        let est = self.clone();
        let trajectory = trajectory.clone();
        p.lazy = Some(Arc::new(LazyTotal {
            compute: Box::new(move || {
                if ticks > LAZY_TOTAL_MAX_TICKS {
                    return f64::NAN;
                }
                // the same sum as `fill`, in constant memory
                let mut est = est.clone();
                let mut sum = 0.0;
                for j in 0..=ticks {
                    let (sp, _) = trajectory.evaluate(j as f64 * period);
                    sum += est.step(&sp).dh_budget;
                }
                sum
            }),
            total: OnceLock::new(),
        }));
        p
    }
}

/// The preview loop: sample `ticks + 1` nominal ticks into `p` (one summation order for every
/// form, so totals agree bit for bit).
fn fill<const N: usize, M: Estimator<N>>(
    m: &M,
    trajectory: &Trajectory<N>,
    p: &mut BudgetProfile<N>,
    ticks: usize,
) {
    let mut est = m.clone();
    let mut sum = 0.0;
    for j in 0..=ticks {
        let (sp, _) = trajectory.evaluate(j as f64 * p.period);
        let o = est.step(&sp);
        sum += o.dh_budget;
        p.quanta.push(o.dh_budget);
        p.cumulative.push(sum);
        p.x_model.push(o.x_model.0);
    }
}

/// Energy estimator (paper section 5.2, Fig. 5/6): simulates a loop-controller model `L`, a
/// robot model `R` and an environment model `E`, and samples the energy on the
/// LC-model/robot-model power port:
///
/// `ΔH_budget(k) = S̃t_LC(k)·(F̃b_rbt(k) − F̃b_rbt(k−1))` (eq. 3), with the held-steering index
/// convention of [`EnergySampler`].
///
/// Two modes:
/// - **lockstep** — [`step`](Estimator::step) with the setpoint actually sent this tick;
/// - **preview** — [`preview`](Estimator::preview) runs a copy over a planned trajectory ahead
///   of time and returns its [`BudgetProfile`] (the energy the sequence is expected to need,
///   known before it runs: paper section 6.3).
///
/// The environment model's force acts on the robot model but is not part of `S̃t_LC`: the budget
/// is the energy the LC model sends to the robot model. The models are the same plug-in traits
/// the loop layer and the simulated physical system use ([`ControlLaw`], [`PhysicalSystem`],
/// [`Environment`]); the defaults are the paper's PID, mass-damper and optional wall.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnergyEstimator<
    const N: usize,
    L: ControlLaw<N> = Pid<N>,
    R: PhysicalSystem<N, Port = L::Port> = MassDamper<N>,
    E: Environment<N> + Clone + std::fmt::Debug = Option<WallContact<N>>,
> {
    lc_model: L,
    robot_model: R,
    environment: E,
    sampler: EnergySampler<L::Port, N>,
    held: <L::Port as Causality<N>>::Steering,
}

impl<const N: usize> EnergyEstimator<N> {
    /// Build from the LC model's gains, the robot model and an optional environment model.
    pub fn new(
        lc_gains: PidGains<N>,
        robot: MassDamperParams<N>,
        environment: Option<WallContact<N>>,
        period: f64,
    ) -> Result<Self> {
        let robot_model = MassDamper::new("model", robot, period)?;
        Ok(Self::from_models(
            Pid::new("lc_model", lc_gains, period)?,
            robot_model,
            environment,
        ))
    }
}

impl<const N: usize, L, R, E> EnergyEstimator<N, L, R, E>
where
    L: ControlLaw<N>,
    R: PhysicalSystem<N, Port = L::Port>,
    E: Environment<N> + Clone + std::fmt::Debug,
{
    /// An estimator from its three models (any control law, robot model and environment model
    /// on the same port).
    pub fn from_models(lc_model: L, robot_model: R, environment: E) -> Self {
        Self {
            sampler: EnergySampler::new(robot_model.feedback()),
            lc_model,
            robot_model,
            environment,
            held: Default::default(),
        }
    }

    /// The robot model.
    pub fn robot_model(&self) -> &R {
        &self.robot_model
    }
    /// The loop-controller model.
    pub fn lc_model(&self) -> &L {
        &self.lc_model
    }
}

impl<const N: usize, L, R, E> Estimator<N> for EnergyEstimator<N, L, R, E>
where
    L: ControlLaw<N> + Sync,
    R: PhysicalSystem<N, Port = L::Port> + Sync,
    E: Environment<N> + Clone + std::fmt::Debug + Send + Sync + 'static,
{
    #[inline]
    fn step(&mut self, setpoint: &Position<N>) -> EstimatorOutput<N> {
        let x = self.robot_model.position();
        let fb = self.robot_model.feedback();
        let dh_budget = self.sampler.sample_unchecked(&self.held, &fb);
        let steering = self.lc_model.steer(setpoint, &fb);
        let fe = self.environment.force(&x.0, &self.robot_model.velocity().0);
        let e_kin_model = self.robot_model.kinetic_energy();
        self.robot_model.advance(&steering, &fe);
        self.held = steering;
        EstimatorOutput {
            dh_budget,
            x_model: x,
            steering_model: *<L::Port as Causality<N>>::steering(&steering),
            e_kin_model,
        }
    }

    fn kinetic_energy_at(&self, velocity: &Velocity<N>) -> Option<f64> {
        self.robot_model.kinetic_energy_at(velocity)
    }
}

/// Largest preview budget profile built in memory [bytes] (256 MiB: 11 million ticks at one
/// DOF, 4 million at six).
pub const PREVIEW_MAX_BYTES: u64 = 256 << 20;

/// Longest plan whose total a lazy profile computes [ticks]: about ten seconds of streaming on
/// one core. Beyond it [`BudgetProfile::total`] is NaN ("not computed").
pub const LAZY_TOTAL_MAX_TICKS: u64 = 1 << 30;

/// The plan total a lazy profile sums on first use (shared by clones of the profile).
struct LazyTotal {
    compute: Box<dyn Fn() -> f64 + Send + Sync>,
    total: OnceLock<f64>,
}

impl std::fmt::Debug for LazyTotal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LazyTotal")
            .field("total", &self.total.get())
            .finish()
    }
}

/// Two lazy totals are equal when they are the same computation.
fn same_lazy(a: &Option<Arc<LazyTotal>>, b: &Option<Arc<LazyTotal>>) -> bool {
    match (a, b) {
        (Some(a), Some(b)) => Arc::ptr_eq(a, b),
        (None, None) => true,
        _ => false,
    }
}

/// The budget profile of a planned trajectory, computed ahead of time by
/// [`Estimator::preview`] / [`Estimator::try_preview`], or only its total, on first use, by
/// [`Estimator::lazy_total`].
#[derive(Debug, Clone)]
pub struct BudgetProfile<const N: usize> {
    /// Sample period [s].
    pub period: f64,
    /// `ΔH_budget` at nominal tick `j` [J] (empty in a lazy profile).
    pub quanta: Vec<f64>,
    /// Running sum of `quanta` [J] (empty in a lazy profile).
    pub cumulative: Vec<f64>,
    /// Model position at nominal tick `j` [m] (empty in a lazy profile).
    pub x_model: Vec<[f64; N]>,
    lazy: Option<Arc<LazyTotal>>,
}

impl<const N: usize> PartialEq for BudgetProfile<N> {
    fn eq(&self, o: &Self) -> bool {
        self.period == o.period
            && self.quanta == o.quanta
            && self.cumulative == o.cumulative
            && self.x_model == o.x_model
            && same_lazy(&self.lazy, &o.lazy)
    }
}

impl<const N: usize> BudgetProfile<N> {
    /// Bytes one nominal tick of a built profile takes.
    pub const BYTES_PER_TICK: usize =
        2 * std::mem::size_of::<f64>() + std::mem::size_of::<[f64; N]>();

    fn empty(period: f64) -> Self {
        Self {
            period,
            quanta: Vec::new(),
            cumulative: Vec::new(),
            x_model: Vec::new(),
            lazy: None,
        }
    }

    /// Total budget of the plan [J] — what the sequence will need if the robot behaves as modelled.
    /// A lazy profile computes it on the first call (constant memory, time proportional to the
    /// plan; NaN, "not computed", for plans longer than [`LAZY_TOTAL_MAX_TICKS`]).
    pub fn total(&self) -> f64 {
        match &self.lazy {
            Some(l) => *l.total.get_or_init(|| (l.compute)()),
            None => self.cumulative.last().copied().unwrap_or(0.0),
        }
    }

    /// True if only the total is available (the per-tick vectors are empty).
    pub fn is_lazy(&self) -> bool {
        self.lazy.is_some()
    }

    /// Last nominal tick index.
    pub fn last_tick(&self) -> f64 {
        (self.quanta.len() - 1) as f64
    }

    /// Budget credited up to nominal phase `phase` (in ticks), linear between ticks [J].
    #[inline]
    pub fn cumulative_at(&self, phase: f64) -> f64 {
        if phase < 0.0 {
            return 0.0;
        }
        let last = self.quanta.len() - 1;
        // through i64 (a length is below 2^63, a phase here in [0, last)): the same values, and
        // one conversion instruction each instead of the unsigned forms' eight to twelve
        if phase >= last as i64 as f64 {
            return self.cumulative[last];
        }
        let j = phase as i64 as usize; // floor, phase ≥ 0
        let frac = phase - j as f64;
        if frac == 0.0 {
            self.cumulative[j]
        } else {
            self.cumulative[j] + frac * self.quanta[j + 1]
        }
    }

    /// Model position at nominal phase `phase` (in ticks), linear between ticks [m].
    #[inline]
    pub fn x_model_at(&self, phase: f64) -> Position<N> {
        let last = self.x_model.len() - 1;
        // through i64 as in `cumulative_at` (p in [0, last], or NaN: 0 either way)
        let p = phase.clamp(0.0, last as i64 as f64);
        let j = (p as i64 as usize).min(last);
        let frac = p - j as f64;
        if frac == 0.0 || j == last {
            return Position(self.x_model[j]);
        }
        let mut x = [0.0; N];
        for (i, x) in x.iter_mut().enumerate() {
            *x = self.x_model[j][i] + frac * (self.x_model[j + 1][i] - self.x_model[j][i]);
        }
        Position(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn estimator_budget_is_model_work() {
        // Σ budget over a run = ΔKE of the model + friction dissipation of the model; checked
        // against an independent fine quadrature of b·v² elsewhere (system tests). Here: with
        // zero friction, Σ budget = ΔKE exactly (ZOH work is exact).
        let t = 1e-3;
        let mut est = EnergyEstimator::<1>::new(
            PidGains::uniform(100.0, 0.0, 20.0),
            MassDamperParams::new([1.0], [0.0]),
            None,
            t,
        )
        .unwrap();
        let mut sum = 0.0;
        let mut last = EstimatorOutput::default();
        for k in 0..500 {
            last = est.step(&Position([k as f64 * t]));
            sum += last.dh_budget;
        }
        assert!(
            (sum - last.e_kin_model).abs() < 1e-12,
            "{sum} vs {}",
            last.e_kin_model
        );
    }

    #[test]
    fn preview_equals_lockstep_at_nominal_rate() {
        let t = 1e-3;
        let est = EnergyEstimator::<1>::new(
            PidGains::uniform(400.0, 1000.0, 40.0),
            MassDamperParams::new([1.0], [1.0]),
            None,
            t,
        )
        .unwrap();
        let traj = Trajectory::line([0.0], [1.0], 1.0).unwrap();
        let prof = est.preview(&traj, t, 1000);
        let mut lock = est;
        for j in 0..=1000 {
            let (sp, _) = traj.evaluate(j as f64 * t);
            let o = lock.step(&sp);
            assert_eq!(o.dh_budget, prof.quanta[j]);
            assert_eq!(o.x_model.0, prof.x_model[j]);
        }
        assert!(
            (prof.cumulative_at(500.5) - (prof.cumulative[500] + 0.5 * prof.quanta[501])).abs()
                < 1e-15
        );
        assert_eq!(prof.cumulative_at(-1.0), 0.0);
        assert_eq!(prof.cumulative_at(5000.0), prof.total());
        assert!(prof.total() > 1.0); // friction work ≈ 1 J plus kinetic energy at the end of the window
    }
}
