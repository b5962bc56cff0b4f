//! Many 1-DOF scenarios stepped together, for sweeps and Monte-Carlo studies.
//!
//! [`Batch`] runs the same closed loop as [`System`](crate::System) — lockstep estimator
//! (PID model + mass–damper model, eq. 3), loop controller (PID + energy observer, eq. 4/5) and
//! an exact-ZOH plant — for thousands of parameter sets at once, laid out as structure of
//! arrays and advanced [`LANES`] scenarios at a time over all ticks, so the compiler vectorises
//! the arithmetic and the working set stays in L1 cache.
//!
//! Scope: one DOF, one straight-line or minimum-jerk segment, budget from the lockstep
//! estimator, no adaptation, no environment model. Each lane has its own plant, model, gains,
//! sample period and plan duration. Differences from [`System`](crate::System): the tank is an
//! `f64` with Kahan-compensated summation instead of the integer ledger (agreement ≈ 1e-12 J,
//! tested), and energy state (E_kin, E_pot) is not produced.
//!
//! **Out-of-range runs.** The kernel also sums each lane's energy flow Σ|ΔH_budget| + Σ|ΔH_ex|
//! and tracks its largest |position|. A lane whose flow (plus |initial level|) comes near the
//! ledger's bound ([`LEDGER_MAX_J`]), whose position comes near the loop controller's run-time
//! range ([`FEEDBACK_POSITION`]) or whose signals became non-finite is one where the integer
//! ledger of [`System`](crate::System) could saturate or the system could refuse a signal; such
//! a lane is run again, exactly, by [`System`](crate::System) itself. Its result (with the
//! tank fault) or its error ([`Batch::failure`]) is therefore the system's, to the bit, and
//! every other lane provably never came near a bound.

use crate::config::ScenarioConfig;
use crate::control::PidGains;
use crate::error::{Error, Result};
use crate::limits::{FEEDBACK_POSITION, LEDGER_MAX_J};
use crate::plant::{Integrator, MassDamper, MassDamperParams, PlantKind};
use crate::sequence::{Adaptation, BudgetSource, Profile};

/// Scenarios advanced together by the kernel.
pub const LANES: usize = 8;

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

#[derive(Debug, Clone, Copy, Default)]
#[repr(C)]
struct Params {
    p_decay: f64,
    p_phi1: f64,
    p_phi2: f64,
    p_invm: f64,
    m_decay: f64,
    m_phi1: f64,
    m_phi2: f64,
    m_invm: f64,
    kp: f64,
    ki: f64,
    kd: f64,
    lim: f64,
    mkp: f64,
    mki: f64,
    mkd: f64,
    mlim: f64,
    period: f64,
    inv_period: f64,
    start: f64,
    delta: f64,
    u_per_tick: f64,
    end_phase: f64,
    x0: f64,
    v0: f64,
    tank0: f64,
    /// Initial state of the estimator's robot model (as in the system, not the plan's start).
    mx0: f64,
    mv0: f64,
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
        c.loop_controller.control_law = gains(self.kp, self.ki, self.kd, self.lim);
        c.loop_controller.kinetic_mass = [r.controller_mass];
        c.loop_controller.energy_tank.initial = self.tank0;
        let est = &mut c.easc.energy_estimator;
        est.robot_model =
            PlantKind::MassDamper(md(r.model_mass, r.model_damping, self.mx0, self.mv0));
        est.lc_model = gains(self.mkp, self.mki, self.mkd, self.mlim);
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
            out.tank_fault_at = Some(f.first_op as f64 * self.period);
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

fn coefficients(prefix: &str, p: &MassDamperParams<1>, period: f64) -> Result<[f64; 4]> {
    let md = MassDamper::new(prefix, *p, period)?;
    // Probe the discretisation: the kernel uses exactly the same coefficients as MassDamper.
    let mut probe = md;
    probe.set_state([0.0], [1.0]);
    probe.step_unchecked(&crate::Force([0.0]));
    let (phi1, decay) = (probe.position().0[0], probe.velocity().0[0]);
    let mut probe = md;
    probe.set_state([0.0], [0.0]);
    probe.step_unchecked(&crate::Force([p.mass[0]]));
    let phi2 = probe.position().0[0];
    Ok([decay, phi1, phi2, 1.0 / p.mass[0]])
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
            let [p_decay, p_phi1, p_phi2, p_invm] = coefficients("plant", plant, period)?;
            let [m_decay, m_phi1, m_phi2, m_invm] = coefficients("model", model, period)?;
            let g: &PidGains<1> = &c.loop_controller.control_law;
            let mg: &PidGains<1> = &est.lc_model;
            let seg = sc.waypoints[0];
            let end_phase = (seg.duration / period - 1e-9).ceil().max(0.0);
            params.push(Params {
                p_decay,
                p_phi1,
                p_phi2,
                p_invm,
                m_decay,
                m_phi1,
                m_phi2,
                m_invm,
                kp: g.kp[0],
                ki: g.ki[0],
                kd: g.kd[0],
                lim: g.force_limit[0],
                mkp: mg.kp[0],
                mki: mg.ki[0],
                mkd: mg.kd[0],
                mlim: mg.force_limit[0],
                period,
                inv_period: 1.0 / period,
                start: sc.start[0],
                delta: seg.goal[0] - sc.start[0],
                u_per_tick: period / seg.duration,
                end_phase,
                x0: plant.position[0],
                v0: plant.velocity[0],
                tank0: c.loop_controller.energy_tank.initial,
                mx0: model.position[0],
                mv0: model.velocity[0],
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

/// Whether a lane came near a bound where [`System`](crate::System) could saturate its ledger or
/// refuse a signal: its energy flow (with the initial level) or its largest |position| within a
/// relative margin of 1e-6 of the bound, or anything non-finite. Far larger than the kernel's
/// disagreement with the system (~1e-12 relative), so a lane not flagged cannot have reached a
/// bound in the system either.
fn near_a_bound(p: &Params, flow: f64, x_peak: f64) -> bool {
    const MARGIN: f64 = 1.0 - 1e-6;
    !(flow + p.tank0.abs() < LEDGER_MAX_J * MARGIN && x_peak < FEEDBACK_POSITION.max * MARGIN)
}

/// Run the lanes; lanes near a bound are re-run exactly. Returns the first lane the system
/// refuses, with its error.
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
        let (out, flow, x_peak) = match profile {
            Profile::Linear => kernel::<false>(&block, ticks),
            Profile::MinimumJerk => kernel::<true>(&block, ticks),
        };
        results[i..i + n].copy_from_slice(&out[..n]);
        for l in 0..n {
            let p = &params[i + l];
            if near_a_bound(p, flow[l], x_peak[l]) {
                match p.exact(profile) {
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

/// Per-lane results, energy flow Σ|ΔH_budget| + Σ|ΔH_ex| [J] and largest |position| [m].
type KernelOut = ([LaneResult; LANES], [f64; LANES], [f64; LANES]);

#[inline(always)]
fn kernel<const MIN_JERK: bool>(p: &[Params; LANES], ticks: u64) -> KernelOut {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512dq")
            && std::arch::is_x86_feature_detected!("avx512vl")
            && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU supports these features (checked above).
            return unsafe { kernel_avx512::<MIN_JERK>(p, ticks) };
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU supports AVX2 and FMA (checked above).
            return unsafe { kernel_avx2::<MIN_JERK>(p, ticks) };
        }
    }
    kernel_generic::<MIN_JERK, false>(p, ticks)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,fma")]
unsafe fn kernel_avx512<const MIN_JERK: bool>(p: &[Params; LANES], ticks: u64) -> KernelOut {
    kernel_generic::<MIN_JERK, true>(p, ticks)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn kernel_avx2<const MIN_JERK: bool>(p: &[Params; LANES], ticks: u64) -> KernelOut {
    kernel_generic::<MIN_JERK, true>(p, ticks)
}

/// `a·b + c`, fused where the CPU has FMA (the fused form rounds once; results agree with the
/// scalar path to ~1e-15 relative, tested at 1e-12 J).
#[inline(always)]
fn madd<const FMA: bool>(a: f64, b: f64, c: f64) -> f64 {
    if FMA {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

/// Symmetric saturation as compare-and-select (vectorises; `f64::clamp` asserts and does not).
#[inline(always)]
fn sat(u: f64, lim: f64) -> f64 {
    let hi = if u > lim { lim } else { u };
    if hi < -lim {
        -lim
    } else {
        hi
    }
}

macro_rules! lanes {
    ($p:ident . $f:ident) => {{
        let mut a = [0.0; LANES];
        for l in 0..LANES {
            a[l] = $p[l].$f;
        }
        a
    }};
}

/// The closed loop of [`System::step`](crate::System::step) for LANES scenarios, branch-free.
#[inline(always)]
fn kernel_generic<const MIN_JERK: bool, const FMA: bool>(
    p: &[Params; LANES],
    ticks: u64,
) -> KernelOut {
    let (p_decay, p_phi1, p_phi2, p_invm) = (
        lanes!(p.p_decay),
        lanes!(p.p_phi1),
        lanes!(p.p_phi2),
        lanes!(p.p_invm),
    );
    let (m_decay, m_phi1, m_phi2, m_invm) = (
        lanes!(p.m_decay),
        lanes!(p.m_phi1),
        lanes!(p.m_phi2),
        lanes!(p.m_invm),
    );
    let (kp, ki, kd, lim) = (lanes!(p.kp), lanes!(p.ki), lanes!(p.kd), lanes!(p.lim));
    let (mkp, mki, mkd, mlim) = (lanes!(p.mkp), lanes!(p.mki), lanes!(p.mkd), lanes!(p.mlim));
    let (period, inv_period) = (lanes!(p.period), lanes!(p.inv_period));
    let (start, delta, u_per_tick, end_phase) = (
        lanes!(p.start),
        lanes!(p.delta),
        lanes!(p.u_per_tick),
        lanes!(p.end_phase),
    );
    // state
    let mut x = lanes!(p.x0);
    let mut v = lanes!(p.v0);
    let mut xm = lanes!(p.mx0);
    let mut vm = lanes!(p.mv0);
    let (mut integ, mut e_prev, mut f_held, mut x_prev) =
        ([0.0; LANES], [0.0; LANES], [0.0; LANES], x);
    let (mut minteg, mut me_prev, mut mf_held, mut xm_prev) =
        ([0.0; LANES], [0.0; LANES], [0.0; LANES], xm);
    let mut tank = lanes!(p.tank0);
    let mut tank_c = [0.0; LANES];
    let (mut tmin, mut tmax, mut tend) = (
        [f64::INFINITY; LANES],
        [f64::NEG_INFINITY; LANES],
        [0.0; LANES],
    );
    let (mut sum_b, mut sum_ex) = ([0.0; LANES], [0.0; LANES]);
    let (mut flow, mut x_peak) = ([0.0f64; LANES], [0.0f64; LANES]);
    for k in 0..ticks {
        let kf = k as f64;
        let started = if k == 0 { 0.0 } else { 1.0 };
        for l in 0..LANES {
            // setpoint (nominal rate)
            let u = kf * u_per_tick[l];
            let u = if u < 1.0 { u } else { 1.0 };
            let s = if MIN_JERK {
                let u2 = u * u;
                u2 * u * (10.0 - 15.0 * u + 6.0 * u2)
            } else {
                u
            };
            let sp = madd::<FMA>(delta[l], s, start[l]);
            let in_window = kf <= end_phase[l];
            // estimator (eq. 3): budget of the interval that just ended, then the LC model
            let b_raw = mf_held[l] * (xm[l] - xm_prev[l]);
            let b = if in_window { b_raw } else { 0.0 };
            xm_prev[l] = xm[l];
            let me = sp - xm[l];
            let md = (me - me_prev[l]) * inv_period[l] * started;
            let mi = madd::<FMA>(period[l], me, minteg[l]);
            let mu = madd::<FMA>(mkp[l], me, madd::<FMA>(mki[l], mi, mkd[l] * md));
            let mf = sat(mu, mlim[l]);
            minteg[l] = if mu <= mlim[l] && mu >= -mlim[l] {
                mi
            } else {
                minteg[l]
            };
            me_prev[l] = me;
            let macc = mf * m_invm[l];
            let vm0 = vm[l];
            xm[l] += madd::<FMA>(m_phi1[l], vm0, m_phi2[l] * macc);
            vm[l] = madd::<FMA>(m_decay[l], vm0, m_phi1[l] * macc);
            mf_held[l] = mf;
            // loop controller: energy observer (eq. 4, 5), then PID
            let ex = f_held[l] * (x[l] - x_prev[l]);
            x_prev[l] = x[l];
            let y = (b - ex) - tank_c[l];
            let t = tank[l] + y;
            tank_c[l] = (t - tank[l]) - y;
            tank[l] = t;
            sum_b[l] += b;
            sum_ex[l] += ex;
            flow[l] += b.abs() + ex.abs();
            // the position the loop controller is fed this tick (NaN is caught by `flow`)
            x_peak[l] = if x[l].abs() > x_peak[l] {
                x[l].abs()
            } else {
                x_peak[l]
            };
            tmin[l] = if in_window && t < tmin[l] { t } else { tmin[l] };
            tmax[l] = if in_window && t > tmax[l] { t } else { tmax[l] };
            tend[l] = if in_window { t } else { tend[l] };
            let e = sp - x[l];
            let d = (e - e_prev[l]) * inv_period[l] * started;
            let ii = madd::<FMA>(period[l], e, integ[l]);
            let uu = madd::<FMA>(kp[l], e, madd::<FMA>(ki[l], ii, kd[l] * d));
            let f = sat(uu, lim[l]);
            integ[l] = if uu <= lim[l] && uu >= -lim[l] {
                ii
            } else {
                integ[l]
            };
            e_prev[l] = e;
            f_held[l] = f;
            // plant (exact ZOH)
            let acc = f * p_invm[l];
            let v0 = v[l];
            x[l] += madd::<FMA>(p_phi1[l], v0, p_phi2[l] * acc);
            v[l] = madd::<FMA>(p_decay[l], v0, p_phi1[l] * acc);
        }
    }
    let mut out = [LaneResult::default(); LANES];
    for l in 0..LANES {
        // x was advanced once past the last recorded tick; report the last sampled position.
        out[l] = LaneResult {
            e_tank_min_window: tmin[l],
            e_tank_max_window: tmax[l],
            e_tank_end_window: tend[l],
            e_tank_final: tank[l],
            budget_sent: sum_b[l],
            energy_exchanged: sum_ex[l],
            final_position: x_prev[l],
            final_position_error: (x_prev[l] - (start[l] + delta[l])).abs(),
            ..LaneResult::default()
        };
    }
    (out, flow, x_peak)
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
            assert!(
                (r.e_tank_final - s.e_tank_final).abs() < 1e-12,
                "{} vs {}",
                r.e_tank_final,
                s.e_tank_final
            );
            assert!((r.e_tank_min_window - s.e_tank_min_window).abs() < 1e-12);
            assert!((r.e_tank_max_window - s.e_tank_max_window).abs() < 1e-12);
            assert!((r.e_tank_end_window - s.e_tank_end_window).abs() < 1e-12);
            assert!((r.budget_sent - s.budget_sent).abs() < 1e-12);
            assert!((r.energy_exchanged - s.energy_exchanged).abs() < 1e-12);
            assert_eq!(r.final_position, trace.last().unwrap().x[0]);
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
    }
}
