//! Ahead-of-time go/no-go (paper section 6.3: the budget of a plan is known before it runs).
//!
//! [`assess`] runs the energy estimator's preview ([`Estimator::try_preview`]) of a
//! configuration's plan, at a speed scale `s` (every segment's duration divided by `s`), and
//! reports per segment (between waypoints): the energy budget, the peak power the budget asks
//! for, and the peak kinetic energy of the moving mass (the robot model's velocity from its
//! positions, `v_j = (x_j − x_{j−1})/T`, times the declared moving mass). It compares them with
//! [`PlanLimits`]: an energy a contact may transfer per body region (in the style of
//! ISO/TS 15066, docs/plan.md), the battery energy available and the drive's power.
//! [`max_speed`] searches the largest speed scale that passes.

use crate::error::{Error, Result};
use crate::sequence::{Segment, Trajectory};
use crate::ScenarioConfig;

/// What the plan is checked against (every entry optional; none: always go).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlanLimits {
    /// The mass a contact would stop, per degree of freedom [kg] (`None`: the robot model's).
    pub moving_mass: Option<f64>,
    /// Body region name → the largest energy a contact may transfer to it [J].
    pub body_regions: Vec<(String, f64)>,
    /// Energy available to the robot [J]: the energy the plan draws (Σ of the positive budget
    /// quanta) must not exceed it.
    pub battery: Option<f64>,
    /// Largest power the drive may deliver [W].
    pub max_power: Option<f64>,
}

impl PlanLimits {
    /// Check that every limit is a finite value > 0; the error names the limit.
    pub fn validate(&self) -> Result<()> {
        let check = |name: String, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::InvalidParameter {
                    name,
                    value: format!("{v}"),
                    expected: "a finite value > 0",
                    param: None,
                })
            }
        };
        if let Some(m) = self.moving_mass {
            check("safety.moving_mass".into(), m)?;
        }
        for (n, e) in &self.body_regions {
            check(format!("safety.body_regions.{n}"), *e)?;
        }
        if let Some(b) = self.battery {
            check("safety.battery".into(), b)?;
        }
        if let Some(p) = self.max_power {
            check("safety.max_power".into(), p)?;
        }
        Ok(())
    }
}

/// The figures of one segment of the plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentFigures {
    /// Segment index (0: from the start to the first waypoint).
    pub index: usize,
    /// Start and end of the segment on the (scaled) plan [s].
    pub from_s: f64,
    /// See [`from_s`](Self::from_s).
    pub to_s: f64,
    /// Σ ΔH_budget over the segment [J].
    pub budget: f64,
    /// Largest |ΔH_budget|/T in the segment [W].
    pub peak_power: f64,
    /// Largest kinetic energy of the moving mass in the segment [J].
    pub peak_kinetic_energy: f64,
}

/// A limit the plan exceeds.
#[derive(Debug, Clone, PartialEq)]
pub struct Violation {
    /// The segment where it is first exceeded.
    pub segment: usize,
    /// Which limit: `body_region:<name>`, `battery` or `max_power`.
    pub limit: String,
    /// The plan's figure (J or W).
    pub value: f64,
    /// The limit (J or W).
    pub bound: f64,
    /// `J` or `W`.
    pub unit: &'static str,
}

/// The assessment of one plan at one speed scale.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanReport {
    /// Speed scale (1: as planned; 2: twice as fast).
    pub speed_scale: f64,
    /// Per segment.
    pub segments: Vec<SegmentFigures>,
    /// Σ ΔH_budget of the plan [J].
    pub total_budget: f64,
    /// Σ of the positive quanta: the energy the plan draws from the supply [J].
    pub energy_drawn: f64,
    /// Limits exceeded, in segment order (empty: go).
    pub violations: Vec<Violation>,
}

impl PlanReport {
    /// No limit is exceeded.
    pub fn go(&self) -> bool {
        self.violations.is_empty()
    }
}

/// Largest speed scale [`max_speed`] tries.
pub const MAX_SPEED_SCALE: f64 = 1e3;
/// Smallest speed scale [`max_speed`] tries.
pub const MIN_SPEED_SCALE: f64 = 1e-3;

/// Assess the plan of `cfg` at speed scale `speed` against `limits`.
pub fn assess<const N: usize>(
    cfg: &ScenarioConfig<N>,
    limits: &PlanLimits,
    speed: f64,
) -> Result<PlanReport> {
    crate::limits::check_scenario(cfg)?;
    limits.validate()?;
    if !(speed.is_finite() && (MIN_SPEED_SCALE..=MAX_SPEED_SCALE).contains(&speed)) {
        return Err(Error::InvalidParameter {
            name: "speed scale".into(),
            value: format!("{speed}"),
            expected: "a value in [0.001, 1000]",
            param: None,
        });
    }
    let sc = &cfg.easc.setpoint_computing;
    let segments: Vec<Segment<N>> = sc
        .waypoints
        .iter()
        .map(|s| Segment {
            goal: s.goal,
            duration: s.duration / speed,
        })
        .collect();
    let trajectory = Trajectory::new(sc.start, &segments, sc.profile)?;
    let est = &cfg.easc.energy_estimator;
    let period = cfg.rates.loop_period;
    let end = (trajectory.duration() / period - 1e-9).ceil().max(0.0) as u64;
    // the estimator of the configuration's own stack (robot model of any plant type)
    let profile = crate::with_stack!(cfg, S => {
        use crate::sequence::Estimator as _;
        <S as crate::stack::Stack<N>>::estimator(cfg, period)
            .and_then(|e| e.try_preview(&trajectory, period, end))
    })?;
    let mass: [f64; N] = match limits.moving_mass {
        Some(m) => [m; N],
        None => *est.robot_model.mass(),
    };
    // segment boundaries on the scaled plan
    let mut bounds = Vec::with_capacity(segments.len() + 1);
    let mut t = 0.0;
    bounds.push(t);
    for s in &segments {
        t += s.duration;
        bounds.push(t);
    }
    let mut figs: Vec<SegmentFigures> = (0..segments.len())
        .map(|i| SegmentFigures {
            index: i,
            from_s: bounds[i],
            to_s: bounds[i + 1],
            budget: 0.0,
            peak_power: 0.0,
            peak_kinetic_energy: 0.0,
        })
        .collect();
    let mut report = PlanReport {
        speed_scale: speed,
        segments: Vec::new(),
        total_budget: 0.0,
        energy_drawn: 0.0,
        violations: Vec::new(),
    };
    let mut seg = 0;
    let mut battery_hit = false;
    for (j, q) in profile.quanta.iter().enumerate() {
        let t = j as f64 * period;
        // tick j pays for the interval ending at t: it belongs to the segment that holds t
        while seg + 1 < figs.len() && t > bounds[seg + 1] + 1e-12 {
            seg += 1;
        }
        let f = &mut figs[seg];
        f.budget += q;
        f.peak_power = f.peak_power.max(q.abs() / period);
        if j > 0 {
            let (a, b) = (&profile.x_model[j - 1], &profile.x_model[j]);
            let mut ke = 0.0;
            for i in 0..N {
                let v = (b[i] - a[i]) / period;
                ke += 0.5 * mass[i] * v * v;
            }
            f.peak_kinetic_energy = f.peak_kinetic_energy.max(ke);
        }
        report.total_budget += q;
        report.energy_drawn += q.max(0.0);
        if let Some(b) = limits.battery {
            if !battery_hit && report.energy_drawn > b {
                battery_hit = true;
                report.violations.push(Violation {
                    segment: seg,
                    limit: "battery".into(),
                    value: f64::NAN, // the plan's whole draw, set below
                    bound: b,
                    unit: "J",
                });
            }
        }
    }
    for v in report.violations.iter_mut() {
        v.value = report.energy_drawn;
    }
    for f in &figs {
        for (name, e) in &limits.body_regions {
            if f.peak_kinetic_energy > *e {
                report.violations.push(Violation {
                    segment: f.index,
                    limit: format!("body_region:{name}"),
                    value: f.peak_kinetic_energy,
                    bound: *e,
                    unit: "J",
                });
            }
        }
        if let Some(p) = limits.max_power {
            if f.peak_power > p {
                report.violations.push(Violation {
                    segment: f.index,
                    limit: "max_power".into(),
                    value: f.peak_power,
                    bound: p,
                    unit: "W",
                });
            }
        }
    }
    report.violations.sort_by_key(|v| v.segment);
    report.segments = figs;
    Ok(report)
}

/// The largest speed scale in [[`MIN_SPEED_SCALE`], [`MAX_SPEED_SCALE`]] whose plan passes,
/// to a relative tolerance `rel_tol`, by bisection (the limits are assumed to tighten as the
/// plan speeds up); `None` if even the slowest fails. Returns the scale and its report.
pub fn max_speed<const N: usize>(
    cfg: &ScenarioConfig<N>,
    limits: &PlanLimits,
    rel_tol: f64,
) -> Result<Option<(f64, PlanReport)>> {
    let tol = if rel_tol.is_finite() && rel_tol > 0.0 {
        rel_tol
    } else {
        1e-4
    };
    let at = |s: f64| assess(cfg, limits, s);
    let first = at(1.0)?;
    let (mut lo, mut hi, mut best) = if first.go() {
        let mut lo = (1.0, first);
        let mut hi = 2.0;
        loop {
            if hi > MAX_SPEED_SCALE {
                let r = at(MAX_SPEED_SCALE)?;
                if r.go() {
                    return Ok(Some((MAX_SPEED_SCALE, r)));
                }
                hi = MAX_SPEED_SCALE;
                break;
            }
            let r = at(hi)?;
            if !r.go() {
                break;
            }
            lo = (hi, r);
            hi *= 2.0;
        }
        (lo.0, hi, lo.1)
    } else {
        let mut hi = 1.0;
        let mut lo = 0.5;
        loop {
            if lo < MIN_SPEED_SCALE {
                let r = at(MIN_SPEED_SCALE)?;
                if !r.go() {
                    return Ok(None);
                }
                break (MIN_SPEED_SCALE, hi, r);
            }
            let r = at(lo)?;
            if r.go() {
                break (lo, hi, r);
            }
            hi = lo;
            lo *= 0.5;
        }
    };
    while hi - lo > tol * lo {
        let mid = 0.5 * (lo + hi);
        let r = at(mid)?;
        if r.go() {
            lo = mid;
            best = r;
        } else {
            hi = mid;
        }
    }
    Ok(Some((lo, best)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PaperScenario;

    #[test]
    fn kinetic_energy_scales_with_the_square_of_the_speed_and_the_search_finds_the_root() {
        // a linear plan on a linear model (PID + mass-damper, no force limit): the response to
        // a ramp s times as steep is s times the response, so KE(s) = s²·KE(1) while the
        // peak (the PID's overshoot, ≈ 0.1 s) lies inside the ramp
        let cfg = ScenarioConfig::paper(PaperScenario::Ideal);
        let none = PlanLimits::default();
        let k1 = assess(&cfg, &none, 1.0).unwrap().segments[0].peak_kinetic_energy;
        for s in [0.5, 2.0, 3.0] {
            let ks = assess(&cfg, &none, s).unwrap().segments[0].peak_kinetic_energy;
            assert!((ks / k1 - s * s).abs() < 1e-9 * s * s, "{s}: {}", ks / k1);
        }
        // a body-region limit E: the largest speed is √(E/KE(1))
        let e = 2.0;
        let lim = PlanLimits {
            body_regions: vec![("hand".into(), e)],
            ..Default::default()
        };
        let (s, r) = max_speed(&cfg, &lim, 1e-6).unwrap().unwrap();
        let closed = (e / k1).sqrt();
        assert!((s - closed).abs() < 2e-6 * closed, "{s} vs {closed}");
        assert!(r.go());
        assert!(!assess(&cfg, &lim, closed * 1.001).unwrap().go());
    }

    #[test]
    fn the_budget_of_the_segments_is_the_preview_total_and_the_battery_names_its_segment() {
        let mut cfg = ScenarioConfig::paper(PaperScenario::Ideal);
        cfg.easc.setpoint_computing.waypoints = vec![
            Segment {
                goal: [1.0],
                duration: 1.0,
            },
            Segment {
                goal: [0.0],
                duration: 1.0,
            },
        ];
        let r = assess(&cfg, &PlanLimits::default(), 1.0).unwrap();
        assert_eq!(r.segments.len(), 2);
        let sum: f64 = r.segments.iter().map(|s| s.budget).sum();
        assert!((sum - r.total_budget).abs() < 1e-12);
        // the first leg draws ≈ 1 J of friction + the kinetic energy (≈ 1.5 J): a battery of
        // 2 J runs out in the second leg
        assert!(r.segments[0].budget < 2.0 && r.energy_drawn > 2.0, "{r:?}");
        let lim = PlanLimits {
            battery: Some(2.0),
            ..Default::default()
        };
        let r = assess(&cfg, &lim, 1.0).unwrap();
        assert_eq!(r.violations.len(), 1);
        assert_eq!(r.violations[0].segment, 1);
        assert_eq!(r.violations[0].limit, "battery");
        // a bad limit is refused by name
        let bad = PlanLimits {
            body_regions: vec![("chest".into(), -1.0)],
            ..Default::default()
        };
        let e = assess(&cfg, &bad, 1.0).unwrap_err().to_string();
        assert!(e.contains("safety.body_regions.chest"), "{e}");
    }
}
