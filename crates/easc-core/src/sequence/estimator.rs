use super::Trajectory;
use crate::control::{Pid, PidGains};
use crate::energy::EnergySampler;
use crate::error::Result;
use crate::plant::{Environment, MassDamper, MassDamperParams, WallContact};
use crate::ports::{Force, ForcePosition, Position};

/// What the estimator produces each tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorOutput<const N: usize> {
    /// `ΔH_budget(k)` [J] (eq. 3) for the interval that just ended.
    pub dh_budget: f64,
    /// Model position `x̃(k)` [m] (`F̃b_rbt`).
    pub x_model: Position<N>,
    /// Model steering `F̃(k)` [N] (`S̃t_LC`), held over the next interval.
    pub force_model: Force<N>,
    /// Kinetic energy of the robot model [J].
    pub e_kin_model: f64,
}

impl<const N: usize> Default for EstimatorOutput<N> {
    fn default() -> Self {
        Self {
            dh_budget: 0.0,
            x_model: Position::ZERO,
            force_model: Force::ZERO,
            e_kin_model: 0.0,
        }
    }
}

/// Energy estimator (paper section 5.2, Fig. 5/6): simulates a loop-controller model, a robot
/// model and optionally an environment model, and samples the energy on the LC-model/robot-model
/// power port:
///
/// `ΔH_budget(k) = S̃t_LC(k)·(F̃b_rbt(k) − F̃b_rbt(k−1))` (eq. 3), with the held-steering index
/// convention of [`EnergySampler`].
///
/// Two modes:
/// - **lockstep** — [`step`](Self::step) with the setpoint actually sent this tick;
/// - **preview** — [`preview`](Self::preview) runs a copy over a planned trajectory ahead of time
///   and returns its [`BudgetProfile`] (the energy the sequence is expected to need, known before
///   it runs: paper section 6.3).
///
/// The environment model's force acts on the robot model but is not part of `S̃t_LC`: the budget
/// is the energy the LC model sends to the robot model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnergyEstimator<const N: usize> {
    lc_model: Pid<N>,
    robot_model: MassDamper<N>,
    environment: Option<WallContact<N>>,
    sampler: EnergySampler<ForcePosition, N>,
    held: Force<N>,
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
        Ok(Self {
            lc_model: Pid::new("lc_model", lc_gains, period)?,
            sampler: EnergySampler::new(robot_model.position()),
            robot_model,
            environment,
            held: Force::ZERO,
        })
    }

    /// One lockstep tick with the setpoint sent this tick (assumed finite).
    #[inline]
    pub fn step(&mut self, setpoint: &Position<N>) -> EstimatorOutput<N> {
        let x = self.robot_model.position();
        let dh_budget = self.sampler.sample_unchecked(&self.held, &x);
        let force = self.lc_model.step(setpoint, &x);
        let mut total = force;
        if let Some(env) = &self.environment {
            let fe = env.force(&x.0, &self.robot_model.velocity().0);
            for i in 0..N {
                total.0[i] += fe[i];
            }
        }
        let e_kin_model = self.robot_model.kinetic_energy();
        self.robot_model.step_unchecked(&total);
        self.held = force;
        EstimatorOutput {
            dh_budget,
            x_model: x,
            force_model: force,
            e_kin_model,
        }
    }

    /// Run a copy of this estimator over `trajectory` sampled every `period` for `ticks + 1`
    /// ticks (nominal time `0, T, …, ticks·T`) and return the budget profile. Allocates (it is
    /// a planning-time call, not a per-tick one).
    pub fn preview(
        &self,
        trajectory: &Trajectory<N>,
        period: f64,
        ticks: usize,
    ) -> BudgetProfile<N> {
        let mut est = *self;
        let mut quanta = Vec::with_capacity(ticks + 1);
        let mut cumulative = Vec::with_capacity(ticks + 1);
        let mut x_model = Vec::with_capacity(ticks + 1);
        let mut sum = 0.0;
        for j in 0..=ticks {
            let (sp, _) = trajectory.evaluate(j as f64 * period);
            let o = est.step(&sp);
            sum += o.dh_budget;
            quanta.push(o.dh_budget);
            cumulative.push(sum);
            x_model.push(o.x_model.0);
        }
        BudgetProfile {
            period,
            quanta,
            cumulative,
            x_model,
        }
    }

    /// The robot model.
    pub fn robot_model(&self) -> &MassDamper<N> {
        &self.robot_model
    }
    /// The loop-controller model.
    pub fn lc_model(&self) -> &Pid<N> {
        &self.lc_model
    }
}

/// The budget profile of a planned trajectory, computed ahead of time by
/// [`EnergyEstimator::preview`].
#[derive(Debug, Clone, PartialEq)]
pub struct BudgetProfile<const N: usize> {
    /// Sample period [s].
    pub period: f64,
    /// `ΔH_budget` at nominal tick `j` [J].
    pub quanta: Vec<f64>,
    /// Running sum of `quanta` [J].
    pub cumulative: Vec<f64>,
    /// Model position at nominal tick `j` [m].
    pub x_model: Vec<[f64; N]>,
}

impl<const N: usize> BudgetProfile<N> {
    /// Total budget of the plan [J] — what the sequence will need if the robot behaves as modelled.
    pub fn total(&self) -> f64 {
        self.cumulative.last().copied().unwrap_or(0.0)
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
        if phase >= last as f64 {
            return self.cumulative[last];
        }
        let j = phase as usize; // floor, phase ≥ 0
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
        let p = phase.clamp(0.0, last as f64);
        let j = (p as usize).min(last);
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
