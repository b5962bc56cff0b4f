//! Many 1-DOF scenarios stepped together, for sweeps and Monte-Carlo studies.
//!
//! [`Batch`] runs the same closed loop as [`System`](crate::System) — lockstep estimator
//! (PID model + mass–damper model, eq. 3), loop controller (PID + energy observer, eq. 4/5) and
//! an exact-ZOH plant — for thousands of parameter sets at once, laid out as structure of
//! arrays and advanced [`LANES`] scenarios at a time over all ticks, so the compiler vectorises
//! the arithmetic and the working set stays in L1 cache.
//!
//! Scope: one DOF, one straight-line or minimum-jerk segment, budget from the lockstep
//! estimator, no adaptation, no environment model, no passivity limiter, no reaction to a
//! contact. Each lane has its own plant, model, gains, sample period and plan duration.
//! Energy state (E_kin, E_pot) is not produced.
//!
//! **The system's arithmetic, to the bit.** Each lane is computed with the formulas the
//! system's components use, the same functions in the same order: the setpoint
//! ([`Trajectory::evaluate`](crate::sequence::Trajectory::evaluate) of one segment), the PID
//! step ([`Pid::step`](crate::control::Pid::step)), the exact-ZOH interval
//! ([`MassDamper::step_unchecked`](crate::plant::MassDamper::step_unchecked)) with the
//! coefficients of the components themselves, the sampled power quantum
//! ([`EnergySampler`](crate::energy::EnergySampler)), and the tank is the system's integer
//! ledger ([`EnergyTank`], booked with the same conversion to attojoules). There is no fused
//! multiply-add (the system has none), so results, tank faults included, are those of the
//! system bit for bit — also in a loop so unstable that a difference in the last bit would grow
//! into a different trajectory.
//!
//! **Refused lanes.** The kernel applies the system's run-time checks (setpoint and feedback in
//! [`FEEDBACK_POSITION`], a finite budget, a finite exchanged energy, which the tank refuses).
//! A lane the system would refuse is run again by [`System`](crate::System) itself, for its
//! error ([`Batch::failure`]), the system's own.

use crate::config::ScenarioConfig;
use crate::control::{Pid, PidDof, PidGains};
use crate::energy::tank::finite;
use crate::energy::{quantum, to_attojoules, to_joules, EnergyTank};
use crate::error::{in_signal_range, Error, Result};
use crate::limits::FEEDBACK_POSITION;
use crate::plant::{Integrator, Interval, MassDamper, MassDamperParams, PlantKind};
use crate::sequence::{one_segment_position, Adaptation, BudgetSource, Profile};

/// Scenarios advanced together by the kernel.
pub const LANES: usize = 8;

/// Bytes a batch keeps per scenario: the lane's parameters (its components' coefficients, its
/// tank, its configuration) and its result, for a caller that sizes a batch before building it.
pub const BYTES_PER_LANE: usize = std::mem::size_of::<Params>() + std::mem::size_of::<LaneResult>();

/// Per-lane results of a batch run.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LaneResult {
    /// min E_tank in the budget window [J].
    pub e_tank_min_window: f64,
    /// max E_tank in the budget window [J].
    pub e_tank_max_window: f64,
    /// E_tank at the window's end [J].
    pub e_tank_end_window: f64,
    /// E_tank at the end [J].
    pub e_tank_final: f64,
    /// Σ ΔH_budget [J].
    pub budget_sent: f64,
    /// Σ ΔH_ex [J].
    pub energy_exchanged: f64,
    /// Final plant position [m].
    pub final_position: f64,
    /// |x(end) − goal| [m].
    pub final_position_error: f64,
    /// The tank's ledger saturated (see [`EnergyTank`](crate::energy::EnergyTank)).
    pub tank_fault: bool,
    /// Time of the first saturated tick [s].
    pub tank_fault_at: Option<f64>,
    /// Ledger operations affected by the fault.
    pub tank_fault_count: u64,
}

/// A lane's configuration as given (what [`Params`] derives its coefficients from), kept so
/// that a lane can be re-run exactly by [`System`](crate::System).
#[derive(Debug, Clone, Copy, Default)]
struct Raw {
    duration: f64,
    plant_mass: f64,
    plant_damping: f64,
    model_mass: f64,
    model_damping: f64,
    controller_mass: f64,
    goal: f64,
    segment: f64,
    goal_tolerance: f64,
}

/// A lane: the coefficients of its components (taken from the components the system builds)
/// and its initial state.
#[derive(Debug, Clone, Copy)]
struct Params {
    plant: Interval,
    model: Interval,
    pid: PidDof,
    mpid: PidDof,
    period: f64,
    start: f64,
    goal: f64,
    /// Plan duration [s].
    segment: f64,
    end_phase: f64,
    x0: f64,
    v0: f64,
    /// Initial state of the estimator's robot model (as in the system, not the plan's start).
    mx0: f64,
    mv0: f64,
    tank0: f64,
    /// The loop controller's tank at the start (`EnergyTank::new` of the initial level).
    tank: EnergyTank,
    raw: Raw,
}

impl Params {
    /// The lane as a scenario for [`System`](crate::System) (the configuration it was built
    /// from, field for field).
    fn config(&self, profile: Profile) -> ScenarioConfig<1> {
        let r = &self.raw;
        let md = |mass, damping, position, velocity| MassDamperParams {
            mass: [mass],
            damping: [damping],
            position: [position],
            velocity: [velocity],
            integrator: Integrator::ExactZoh,
        };
        let gains = |kp, ki, kd, lim| PidGains {
            kp: [kp],
            ki: [ki],
            kd: [kd],
            force_limit: [lim],
        };
        let mut c = ScenarioConfig::defaults(
            "batch lane",
            r.duration,
            crate::config::Rates::single(self.period),
        );
        c.plant = PlantKind::MassDamper(md(r.plant_mass, r.plant_damping, self.x0, self.v0));
        let (g, m) = (&self.pid, &self.mpid);
        c.loop_controller.control_law = gains(g.kp, g.ki, g.kd, g.limit);
        c.loop_controller.kinetic_mass = [r.controller_mass];
        c.loop_controller.energy_tank.initial = self.tank0;
        let est = &mut c.easc.energy_estimator;
        est.robot_model =
            PlantKind::MassDamper(md(r.model_mass, r.model_damping, self.mx0, self.mv0));
        est.lc_model = gains(m.kp, m.ki, m.kd, m.limit);
        est.budget = BudgetSource::Lockstep;
        let sc = &mut c.easc.setpoint_computing;
        sc.start = [self.start];
        sc.waypoints = vec![crate::sequence::Segment {
            goal: [r.goal],
            duration: r.segment,
        }];
        sc.profile = profile;
        sc.adaptation = Adaptation::None;
        sc.goal_tolerance = r.goal_tolerance;
        c
    }

    /// Run this lane with [`System`](crate::System), exactly (integer ledger, all checks).
    fn exact(&self, profile: Profile) -> Result<LaneResult> {
        let mut sys = crate::System::new(&self.config(profile))?;
        let mut rec = crate::TickRecord::default();
        let mut out = LaneResult {
            e_tank_min_window: f64::INFINITY,
            e_tank_max_window: f64::NEG_INFINITY,
            ..LaneResult::default()
        };
        for _ in 0..sys.total_ticks() {
            sys.step(&mut rec)?;
            if rec.in_window {
                out.e_tank_min_window = out.e_tank_min_window.min(rec.e_tank);
                out.e_tank_max_window = out.e_tank_max_window.max(rec.e_tank);
                out.e_tank_end_window = rec.e_tank;
            }
            out.budget_sent += rec.dh_budget;
            out.energy_exchanged += rec.dh_ex;
        }
        out.e_tank_final = rec.e_tank;
        out.final_position = rec.x[0];
        out.final_position_error = (rec.x[0] - self.raw.goal).abs();
        if let Some(f) = sys.tank_fault() {
            out.tank_fault = true;
            out.tank_fault_at = Some(f.at(self.period));
            out.tank_fault_count = f.count;
        }
        Ok(out)
    }
}

/// A batch of 1-DOF scenarios.
#[derive(Debug, Clone)]
pub struct Batch {
    params: Vec<Params>,
    profile: Profile,
    ticks: u64,
    results: Vec<LaneResult>,
    failure: Option<(usize, Error)>,
}

impl Batch {
    /// Build from scenario configurations. All must share the profile and the number of ticks
    /// (`duration/period`); each must be lockstep, unadapted, without environment, single
    /// segment, exact ZOH.
    pub fn new(configs: &[ScenarioConfig<1>]) -> Result<Self> {
        let first = configs.first().ok_or_else(|| Error::InvalidParameter {
            name: "batch".into(),
            value: "[]".into(),
            expected: "at least one scenario",
            param: None,
        })?;
        let ticks = first.ticks();
        let mut params = Vec::with_capacity(configs.len());
        for (i, c) in configs.iter().enumerate() {
            let bad = |p: &'static crate::config::Param, value: String, expected: &'static str| {
                let key = crate::config::ParamKey::of(p);
                Error::InvalidParameter {
                    name: format!("batch[{i}].{key}"),
                    value,
                    expected,
                    param: Some(key),
                }
            };
            let sc = &c.easc.setpoint_computing;
            let est = &c.easc.energy_estimator;
            let period = c.period();
            // Validate everything the scalar path validates.
            crate::System::validate(c).map_err(|e| match e {
                Error::InvalidParameter {
                    name,
                    value,
                    expected,
                    param,
                } => Error::InvalidParameter {
                    name: format!("batch[{i}].{name}"),
                    value,
                    expected,
                    param,
                },
                Error::OutOfRange {
                    name,
                    value,
                    limit,
                    param,
                } => Error::OutOfRange {
                    name: format!("batch[{i}].{name}"),
                    value,
                    limit,
                    param,
                },
                other => other,
            })?;
            if c.rates.sequence_period != c.rates.loop_period {
                return Err(bad(
                    &crate::config::RATES_SEQUENCE,
                    format!("{} s", c.rates.sequence_period),
                    "the sequence layer at the loop rate in a batch",
                ));
            }
            if est.budget != BudgetSource::Lockstep || sc.adaptation != Adaptation::None {
                return Err(bad(
                    &crate::config::BUDGET,
                    format!("{}/{}", est.budget, sc.adaptation),
                    "lockstep budget without adaptation in a batch",
                ));
            }
            if sc.waypoints.len() != 1 {
                return Err(bad(
                    &crate::config::WAYPOINTS,
                    format!("{}", sc.waypoints.len()),
                    "exactly one segment in a batch",
                ));
            }
            if sc.profile != first.easc.setpoint_computing.profile {
                return Err(bad(
                    &crate::config::PROFILE,
                    sc.profile.to_string(),
                    "the same profile in every lane",
                ));
            }
            if c.loop_controller.passivity.enabled {
                return Err(bad(
                    &crate::config::PASSIVITY_FLOOR,
                    "enabled".into(),
                    "no passivity limiter in a batch (it scales the steering the kernel computes)",
                ));
            }
            if c.easc.detector.reaction != crate::layers::Reaction::None {
                return Err(bad(
                    &crate::config::DETECTOR[3],
                    c.easc.detector.reaction.name().into(),
                    "reaction none in a batch (a reaction replaces the plan's setpoints)",
                ));
            }
            if c.environment.is_some() || est.environment_model.is_some() {
                return Err(bad(
                    &crate::config::ENVIRONMENT,
                    "set".into(),
                    "no environment model in a batch",
                ));
            }
            let (PlantKind::MassDamper(plant), PlantKind::MassDamper(model)) =
                (&c.plant, &est.robot_model)
            else {
                let (key, kind) = match c.plant {
                    PlantKind::MassDamper(_) => {
                        (&crate::config::ROBOT_MODEL_TYPE, &est.robot_model)
                    }
                    _ => (&crate::config::PLANT_TYPE, &c.plant),
                };
                return Err(bad(key, kind.name().into(), "mass_damper in a batch"));
            };
            if plant.integrator != Integrator::ExactZoh || model.integrator != Integrator::ExactZoh
            {
                return Err(bad(
                    &crate::config::PLANT[7],
                    Integrator::SemiImplicitEuler.to_string(),
                    "exact ZOH in a batch",
                ));
            }
            let t = c.ticks();
            if t != ticks {
                return Err(bad(
                    &crate::config::DURATION,
                    format!("{t} ticks"),
                    "the same number of ticks in every lane",
                ));
            }
            // the components the system builds, for their coefficients
            let g: &PidGains<1> = &c.loop_controller.control_law;
            let mg: &PidGains<1> = &est.lc_model;
            let seg = sc.waypoints[0];
            let end_phase = (seg.duration / period - 1e-9).ceil().max(0.0);
            params.push(Params {
                plant: MassDamper::new("plant", *plant, period)?.dof(0),
                model: MassDamper::new("model", *model, period)?.dof(0),
                pid: Pid::new("loop_controller.control_law", *g, period)?.dof(0),
                mpid: Pid::new("lc_model", *mg, period)?.dof(0),
                period,
                start: sc.start[0],
                goal: seg.goal[0],
                segment: seg.duration,
                end_phase,
                x0: plant.position[0],
                v0: plant.velocity[0],
                mx0: model.position[0],
                mv0: model.velocity[0],
                tank0: c.loop_controller.energy_tank.initial,
                tank: EnergyTank::new(c.loop_controller.energy_tank.initial)?,
                raw: Raw {
                    duration: c.duration,
                    plant_mass: plant.mass[0],
                    plant_damping: plant.damping[0],
                    model_mass: model.mass[0],
                    model_damping: model.damping[0],
                    controller_mass: c.loop_controller.kinetic_mass[0],
                    goal: seg.goal[0],
                    segment: seg.duration,
                    goal_tolerance: sc.goal_tolerance,
                },
            });
        }
        let n = params.len();
        Ok(Self {
            params,
            profile: first.easc.setpoint_computing.profile,
            ticks,
            results: vec![LaneResult::default(); n],
            failure: None,
        })
    }

    /// Number of scenarios.
    pub fn len(&self) -> usize {
        self.params.len()
    }
    /// True when empty (never: construction requires one scenario).
    pub fn is_empty(&self) -> bool {
        self.params.is_empty()
    }
    /// Ticks per scenario.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// Run every scenario from its initial state over all ticks; returns the per-lane results.
    pub fn run(&mut self) -> &[LaneResult] {
        self.failure = None;
        self.run_range(0, self.params.len());
        &self.results
    }

    /// Run lanes `[from, to)` (for splitting a batch across threads).
    pub fn run_range(&mut self, from: usize, to: usize) {
        let (params, results) = (&self.params[from..to], &mut self.results[from..to]);
        if let Some((lane, e)) = run_lanes(params, results, self.profile, self.ticks) {
            let lane = from + lane;
            if self.failure.as_ref().is_none_or(|(l, _)| lane < *l) {
                self.failure = Some((lane, e));
            }
        }
    }

    /// The first lane (by index) that [`System`](crate::System) refuses to run to the end, and
    /// its error (the system's own, e.g. a runaway position or a non-finite energy); that lane's
    /// result is left at its default. `None` when every lane ran.
    pub fn failure(&self) -> Option<&(usize, Error)> {
        self.failure.as_ref()
    }

    /// Results of the last run.
    pub fn results(&self) -> &[LaneResult] {
        &self.results
    }

    /// Split into independent parts of about equal size (for threads); results are per part.
    pub fn split(&self, parts: usize) -> Vec<Batch> {
        let parts = parts.max(1);
        let chunk = self.params.len().div_ceil(parts).max(1);
        self.params
            .chunks(chunk)
            .map(|p| Batch {
                params: p.to_vec(),
                profile: self.profile,
                ticks: self.ticks,
                results: vec![LaneResult::default(); p.len()],
                failure: None,
            })
            .collect()
    }
}

/// Run the lanes; a lane the system refuses is run again by it, for its error. Returns the
/// first such lane with its error.
fn run_lanes(
    params: &[Params],
    results: &mut [LaneResult],
    profile: Profile,
    ticks: u64,
) -> Option<(usize, Error)> {
    let mut failure = None;
    let mut i = 0;
    while i < params.len() {
        let n = (params.len() - i).min(LANES);
        let mut block = [params[i.min(params.len() - 1)]; LANES];
        block[..n].copy_from_slice(&params[i..i + n]);
        let (out, refused) = match profile {
            Profile::Linear => kernel::<false>(&block, ticks),
            Profile::MinimumJerk => kernel::<true>(&block, ticks),
        };
        results[i..i + n].copy_from_slice(&out[..n]);
        for l in 0..n {
            if refused[l] {
                // the system's own error (the kernel's checks are the system's, on the same
                // values; should the system run it after all, its result is the one kept)
                match params[i + l].exact(profile) {
                    Ok(r) => results[i + l] = r,
                    Err(e) => {
                        results[i + l] = LaneResult::default();
                        if failure.is_none() {
                            failure = Some((i + l, e));
                        }
                    }
                }
            }
        }
        i += n;
    }
    failure
}

/// Per-lane results, and whether the system refuses the lane at some tick.
type KernelOut = ([LaneResult; LANES], [bool; LANES]);

#[inline(always)]
fn kernel<const MIN_JERK: bool>(p: &[Params; LANES], ticks: u64) -> KernelOut {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512dq")
            && std::arch::is_x86_feature_detected!("avx512vl")
        {
            // SAFETY: the CPU supports these features (checked above).
            return unsafe { kernel_avx512::<MIN_JERK>(p, ticks) };
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked above).
            return unsafe { kernel_avx2::<MIN_JERK>(p, ticks) };
        }
    }
    kernel_generic::<MIN_JERK>(p, ticks)
}

// Wider vectors only: the same operations, each rounded once as in the system (Rust never
// contracts a multiply and an add into a fused multiply-add).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl")]
unsafe fn kernel_avx512<const MIN_JERK: bool>(p: &[Params; LANES], ticks: u64) -> KernelOut {
    kernel_generic::<MIN_JERK>(p, ticks)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn kernel_avx2<const MIN_JERK: bool>(p: &[Params; LANES], ticks: u64) -> KernelOut {
    kernel_generic::<MIN_JERK>(p, ticks)
}

macro_rules! lanes {
    ($p:ident . $($f:ident).+) => {
        core::array::from_fn::<_, LANES, _>(|l| $p[l].$($f).+)
    };
}

/// A component's coefficients as one array per field (structure of arrays, so that a loop over
/// the lanes loads each field as one vector); `.at(l)` is lane `l`'s coefficients again.
macro_rules! soa {
    ($name:ident of $ty:ident { $($f:ident),+ }) => {
        #[derive(Clone, Copy)]
        struct $name {
            $($f: [f64; LANES],)+
        }
        impl $name {
            #[inline(always)]
            fn new(p: &[$ty; LANES]) -> Self {
                Self { $($f: core::array::from_fn(|l| p[l].$f),)+ }
            }
            #[inline(always)]
            fn at(&self, l: usize) -> $ty {
                $ty { $($f: self.$f[l],)+ }
            }
        }
    };
}
soa!(Intervals of Interval { inv_mass, decay, phi1, phi2, vgain });
soa!(PidDofs of PidDof { kp, ki, kd, limit, period, inv_period });

/// The closed loop of [`System::step`](crate::System::step) for LANES scenarios: per tick, the
/// arithmetic of every lane (vectorised), then each lane's ledger.
#[inline(always)]
fn kernel_generic<const MIN_JERK: bool>(p: &[Params; LANES], ticks: u64) -> KernelOut {
    let profile = if MIN_JERK {
        Profile::MinimumJerk
    } else {
        Profile::Linear
    };
    let (plant, model) = (
        Intervals::new(&lanes!(p.plant)),
        Intervals::new(&lanes!(p.model)),
    );
    let (pid, mpid) = (PidDofs::new(&lanes!(p.pid)), PidDofs::new(&lanes!(p.mpid)));
    let (period, start, goal, segment, end_phase) = (
        lanes!(p.period),
        lanes!(p.start),
        lanes!(p.goal),
        lanes!(p.segment),
        lanes!(p.end_phase),
    );
    // state: plant and loop controller, robot model and LC model (as the components start)
    let (mut x, mut v) = (lanes!(p.x0), lanes!(p.v0));
    let (mut xm, mut vm) = (lanes!(p.mx0), lanes!(p.mv0));
    let (mut integ, mut e_prev, mut f_held, mut x_prev) =
        ([0.0; LANES], [0.0; LANES], [0.0; LANES], x);
    let (mut minteg, mut me_prev, mut mf_held, mut xm_prev) =
        ([0.0; LANES], [0.0; LANES], [0.0; LANES], xm);
    let mut tank: [EnergyTank; LANES] = lanes!(p.tank);
    let (mut sum_b, mut sum_ex) = ([0.0; LANES], [0.0; LANES]);
    // the window's lowest, highest and last level [aJ] (tick 0 is always in it)
    let (mut lo, mut hi, mut end) = ([i128::MAX; LANES], [i128::MIN; LANES], [0i128; LANES]);
    let mut refused = [false; LANES];
    let (mut budget, mut exchanged, mut window) = ([0.0; LANES], [0.0; LANES], [false; LANES]);
    for k in 0..ticks {
        // the EaSC's phase at the nominal rate: k, and k − 1 before (−1 at the first tick)
        let phase = k as i64 as f64;
        let previous_phase = if k == 0 { -1.0 } else { phase - 1.0 };
        let started = k != 0;
        for l in 0..LANES {
            // sequence layer: setpoint, then the estimator (eq. 3) on its models
            let sp =
                one_segment_position(profile, start[l], goal[l], segment[l], phase * period[l]);
            let in_window = previous_phase < end_phase[l];
            let dh = quantum(&[mf_held[l]], &[xm[l]], &[xm_prev[l]]);
            xm_prev[l] = xm[l];
            let me = sp - xm[l];
            let mf = mpid.at(l).force(me, me_prev[l], &mut minteg[l], started);
            (me_prev[l], mf_held[l]) = (me, mf);
            // (free space: the environment model's force is 0, added as the system adds it)
            (xm[l], vm[l]) = model.at(l).advance(xm[l], vm[l], mf + 0.0);
            let b = if in_window { dh } else { 0.0 };
            // loop layer: the checks of `offer` and of the feedback, ΔH_ex (eq. 4), the PID
            refused[l] |= !(in_signal_range(sp, &FEEDBACK_POSITION)
                && finite(b)
                && in_signal_range(x[l], &FEEDBACK_POSITION));
            let ex = quantum(&[f_held[l]], &[x[l]], &[x_prev[l]]);
            x_prev[l] = x[l];
            let e = sp - x[l];
            let f = pid.at(l).force(e, e_prev[l], &mut integ[l], started);
            (e_prev[l], f_held[l]) = (e, f);
            // physical system (free space, as above)
            (x[l], v[l]) = plant.at(l).advance(x[l], v[l], f + 0.0);
            // the records' sums (the loop layer reports the budget as 0 + the offered joules)
            sum_b[l] += 0.0 + b;
            sum_ex[l] += ex;
            (budget[l], exchanged[l], window[l]) = (b, ex, in_window);
        }
        for l in 0..LANES {
            // the tank (eq. 5): the system's ledger, booking what the sequence layer sends
            refused[l] |= tank[l]
                .update_exact(to_attojoules(budget[l]), exchanged[l])
                .is_err();
            let level = tank[l].level_attojoules();
            if window[l] {
                lo[l] = lo[l].min(level);
                hi[l] = hi[l].max(level);
                end[l] = level;
            }
        }
    }
    let mut out = [LaneResult::default(); LANES];
    for l in 0..LANES {
        // x was advanced once past the last tick; report the position sampled at it. The
        // levels are converted once: `to_joules` is monotonic, so the lowest level in joules is
        // the conversion of the lowest in attojoules.
        let fault = tank[l].fault();
        out[l] = LaneResult {
            e_tank_min_window: to_joules(lo[l]),
            e_tank_max_window: to_joules(hi[l]),
            e_tank_end_window: to_joules(end[l]),
            e_tank_final: tank[l].level(),
            budget_sent: sum_b[l],
            energy_exchanged: sum_ex[l],
            final_position: x_prev[l],
            final_position_error: (x_prev[l] - goal[l]).abs(),
            tank_fault: fault.is_some(),
            tank_fault_at: fault.map(|f| f.at(period[l])),
            tank_fault_count: fault.map_or(0, |f| f.count),
        };
    }
    (out, refused)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{simulate, PaperScenario};

    #[test]
    fn batch_matches_scalar_system() {
        let mut cfgs = Vec::new();
        for i in 0..19 {
            let mut c = ScenarioConfig::paper(PaperScenario::Ideal);
            *c.plant.damping_mut() = [0.5 + 0.25 * i as f64];
            c.loop_controller.control_law.kp = [300.0 + 10.0 * i as f64];
            if i % 3 == 0 {
                c.loop_controller.control_law.force_limit = [20.0];
            }
            c.loop_controller.energy_tank.initial = 0.01 * i as f64;
            cfgs.push(c);
        }
        let mut batch = Batch::new(&cfgs).unwrap();
        let res = batch.run().to_vec();
        for (c, r) in cfgs.iter().zip(res) {
            let (trace, s) = simulate(c).unwrap();
            // the system's arithmetic and ledger: the same bits
            for (x, y) in [
                (r.e_tank_final, s.e_tank_final),
                (r.e_tank_min_window, s.e_tank_min_window),
                (r.e_tank_max_window, s.e_tank_max_window),
                (r.e_tank_end_window, s.e_tank_end_window),
                (r.budget_sent, s.budget_sent),
                (r.energy_exchanged, s.energy_exchanged),
                (r.final_position, trace.last().unwrap().x[0]),
                (r.final_position_error, s.final_position_error),
            ] {
                assert_eq!(x.to_bits(), y.to_bits(), "{x} vs {y}");
            }
            assert!(!r.tank_fault && !s.tank_fault);
        }
    }

    #[test]
    fn batch_rejects_what_it_cannot_run() {
        let a = ScenarioConfig::paper(PaperScenario::Adapted);
        assert!(Batch::new(&[a]).is_err());
        let mut c = ScenarioConfig::paper(PaperScenario::Ideal);
        *c.plant.mass_mut() = [-1.0];
        let e = Batch::new(&[ScenarioConfig::paper(PaperScenario::Ideal), c]).unwrap_err();
        assert!(e.to_string().contains("batch[1].plant.mass[0]"), "{e}");
        assert!(Batch::new(&[]).is_err());
        // what would change the system's trajectory and the kernel does not model: refused,
        // naming the parameter
        let mut c = ScenarioConfig::paper(PaperScenario::Ideal);
        c.loop_controller.passivity.enabled = true;
        let e = Batch::new(&[c]).unwrap_err();
        assert!(
            e.to_string().contains("batch[0].loop_controller.passivity"),
            "{e}"
        );
        let mut c = ScenarioConfig::paper(PaperScenario::Ideal);
        c.easc.detector.reaction = crate::layers::Reaction::Stop;
        let e = Batch::new(&[c]).unwrap_err();
        assert!(
            e.to_string().contains("batch[0].easc.detector.reaction"),
            "{e}"
        );
    }
}
