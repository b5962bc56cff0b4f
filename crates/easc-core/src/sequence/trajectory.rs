use crate::error::{finite, positive, Error, Result};
use crate::ports::{Position, Velocity};

/// Shape of each segment between two waypoints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Profile {
    /// Straight line at constant velocity (the paper's use case): `s(u) = u`.
    #[default]
    Linear,
    /// Minimum jerk: `s(u) = 10u³ − 15u⁴ + 6u⁵` (zero velocity and acceleration at both ends).
    MinimumJerk,
}

crate::named_enum!(Profile, "profile", {
    Linear => "linear",
    MinimumJerk => "minimum_jerk",
});

/// One segment: go to `goal` [m] in `duration` [s].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment<const N: usize> {
    /// Waypoint reached at the end of the segment [m].
    pub goal: [f64; N],
    /// Nominal duration [s], > 0.
    pub duration: f64,
}

/// A trajectory through one or several waypoints, evaluated at a *nominal time* `τ` [s].
///
/// Position setpoint on segment `i` (from `p_i` to `p_{i+1}`, starting at `t_i`, duration `d_i`):
/// `sp(τ) = p_i + (p_{i+1} − p_i)·s((τ − t_i)/d_i)`. Before the start it holds `p_0`, after the
/// end the last waypoint. Time scaling is done by the caller advancing `τ` at a rate ≤ 1
/// (see [`SequenceController`](super::SequenceController)). Evaluation allocates nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory<const N: usize> {
    start: [f64; N],
    profile: Profile,
    points: Vec<[f64; N]>,
    times: Vec<f64>,
    /// The last of `times` and of `points` (read every tick once the plan has ended).
    end: f64,
    end_point: [f64; N],
}

impl<const N: usize> Trajectory<N> {
    /// Build and validate: at least one segment, finite waypoints, durations > 0.
    pub fn new(start: [f64; N], segments: &[Segment<N>], profile: Profile) -> Result<Self> {
        if segments.is_empty() {
            return Err(Error::InvalidParameter {
                name: "trajectory.waypoints".into(),
                value: "[]".into(),
                expected: "at least one waypoint",
                param: None,
            });
        }
        for (i, s) in start.iter().enumerate() {
            finite(
                || format!("trajectory.start[{i}]"),
                *s,
                "a finite position [m]",
            )?;
        }
        let mut points = Vec::with_capacity(segments.len() + 1);
        let mut times = Vec::with_capacity(segments.len() + 1);
        points.push(start);
        times.push(0.0);
        let mut t = 0.0;
        for (k, seg) in segments.iter().enumerate() {
            positive(
                || format!("trajectory.waypoints[{k}].duration"),
                seg.duration,
                "a finite duration > 0 [s]",
            )?;
            for (i, g) in seg.goal.iter().enumerate() {
                finite(
                    || format!("trajectory.waypoints[{k}].position[{i}]"),
                    *g,
                    "a finite position [m]",
                )?;
            }
            t += seg.duration;
            points.push(seg.goal);
            times.push(t);
        }
        Ok(Self {
            start,
            profile,
            end: t,
            end_point: segments[segments.len() - 1].goal,
            points,
            times,
        })
    }

    /// A single straight-line segment (the paper's "1 m in 1 s").
    pub fn line(start: [f64; N], goal: [f64; N], duration: f64) -> Result<Self> {
        Self::new(start, &[Segment { goal, duration }], Profile::Linear)
    }

    /// Total nominal duration [s].
    pub fn duration(&self) -> f64 {
        self.end
    }
    /// The start point [m].
    pub fn start(&self) -> &[f64; N] {
        &self.start
    }
    /// The final waypoint [m].
    pub fn goal(&self) -> &[f64; N] {
        &self.end_point
    }
    /// The profile.
    pub fn profile(&self) -> Profile {
        self.profile
    }
    /// Number of segments.
    pub fn segments(&self) -> usize {
        self.points.len() - 1
    }
    /// Waypoints including the start.
    pub fn waypoints(&self) -> &[[f64; N]] {
        &self.points
    }
    /// Segment end times in nominal time.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// Setpoint position and velocity (d sp/dτ) at nominal time `tau`.
    #[inline(always)]
    pub fn evaluate(&self, tau: f64) -> (Position<N>, Velocity<N>) {
        if tau <= 0.0 {
            return (Position(self.start), Velocity::ZERO);
        }
        if tau >= self.end {
            return (Position(self.end_point), Velocity::ZERO);
        }
        self.within(tau)
    }

    /// [`evaluate`](Self::evaluate) strictly inside the plan (`0 < tau < end`).
    #[inline]
    fn within(&self, tau: f64) -> (Position<N>, Velocity<N>) {
        // first segment end strictly after tau
        let i = self.times.partition_point(|&t| t <= tau).max(1) - 1;
        let d = self.times[i + 1] - self.times[i];
        let u = (tau - self.times[i]) / d;
        let (s, ds) = self.profile.shape(u);
        let a = &self.points[i];
        let b = &self.points[i + 1];
        let mut p = [0.0; N];
        let mut v = [0.0; N];
        for k in 0..N {
            p[k] = lerp(a[k], b[k], s);
            v[k] = (b[k] - a[k]) * ds / d;
        }
        (Position(p), Velocity(v))
    }
}

impl Profile {
    /// `(s(u), ds/du)` at the fraction `u` of a segment.
    #[inline(always)]
    pub(crate) fn shape(self, u: f64) -> (f64, f64) {
        match self {
            Profile::Linear => (u, 1.0),
            Profile::MinimumJerk => {
                let u2 = u * u;
                let u3 = u2 * u;
                (
                    u3 * (10.0 - 15.0 * u + 6.0 * u2),
                    30.0 * u2 * (1.0 - 2.0 * u + u2),
                )
            }
        }
    }
}

/// `a + (b − a)·s`: the position at shape value `s` between waypoints `a` and `b`.
#[inline(always)]
fn lerp(a: f64, b: f64, s: f64) -> f64 {
    a + (b - a) * s
}

/// The position [`Trajectory::evaluate`] gives at nominal time `tau` for a plan of one segment
/// from `start` to `goal` in `duration` (the same operations, for the batch kernel: the start up
/// to τ = 0, the goal from the end on, `start + (goal − start)·s((τ − 0)/(d − 0))` between).
#[inline(always)]
pub(crate) fn one_segment_position(
    profile: Profile,
    start: f64,
    goal: f64,
    duration: f64,
    tau: f64,
) -> f64 {
    // the plan's times are [0, 0 + duration]: its end is `duration` and so is the segment's
    // length (`x − 0.0` is `x` for every x > 0)
    if tau <= 0.0 {
        start
    } else if tau >= duration {
        goal
    } else {
        lerp(start, goal, profile.shape(tau / duration).0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_closed_form() {
        let t = Trajectory::line([0.0], [1.0], 1.0).unwrap();
        assert_eq!(t.evaluate(-1.0).0 .0, [0.0]);
        assert_eq!(t.evaluate(0.25).0 .0, [0.25]);
        assert_eq!(t.evaluate(0.25).1 .0, [1.0]);
        assert_eq!(t.evaluate(2.0).0 .0, [1.0]);
        assert_eq!(t.evaluate(2.0).1 .0, [0.0]);
    }

    #[test]
    fn min_jerk_multi_waypoint() {
        let t = Trajectory::new(
            [0.0, 0.0],
            &[
                Segment {
                    goal: [1.0, 2.0],
                    duration: 2.0,
                },
                Segment {
                    goal: [1.0, 0.0],
                    duration: 1.0,
                },
            ],
            Profile::MinimumJerk,
        )
        .unwrap();
        assert_eq!(t.duration(), 3.0);
        let (p, v) = t.evaluate(1.0); // midpoint of segment 0: s = 0.5, ds = 30/16
        assert!((p.0[0] - 0.5).abs() < 1e-15 && (p.0[1] - 1.0).abs() < 1e-15);
        assert!((v.0[0] - 30.0 / 16.0 / 2.0).abs() < 1e-12);
        let (p, v) = t.evaluate(2.0); // waypoint, at rest
        assert!((p.0[1] - 2.0).abs() < 1e-12 && v.0[1].abs() < 1e-12);
        let (p, _) = t.evaluate(2.5);
        assert!((p.0[1] - 1.0).abs() < 1e-12);
        // numerical derivative agrees with the analytic one
        let h = 1e-6;
        let (pa, _) = t.evaluate(0.7 - h);
        let (pb, _) = t.evaluate(0.7 + h);
        let (_, v) = t.evaluate(0.7);
        assert!(((pb.0[1] - pa.0[1]) / (2.0 * h) - v.0[1]).abs() < 1e-6);
    }

    #[test]
    fn one_segment_position_is_evaluate_to_the_bit() {
        for profile in [Profile::Linear, Profile::MinimumJerk] {
            for (start, goal, d) in [(0.0, 1.0, 1.0), (-3.7, 1e4, 0.37), (1e6, -1e6, 7e-3)] {
                let t = Trajectory::new(
                    [start],
                    &[Segment {
                        goal: [goal],
                        duration: d,
                    }],
                    profile,
                )
                .unwrap();
                for period in [1e-3, 1e-6, 3.3e-4, 0.01] {
                    for k in 0..(2.0 * d / period) as u64 + 3 {
                        let tau = k as f64 * period;
                        let a = t.evaluate(tau).0 .0[0];
                        let b = one_segment_position(profile, start, goal, d, tau);
                        assert_eq!(a.to_bits(), b.to_bits(), "{profile} {tau}");
                    }
                }
            }
        }
    }

    #[test]
    fn rejects_bad_segments() {
        let e = Trajectory::new(
            [0.0],
            &[Segment {
                goal: [1.0],
                duration: 0.0,
            }],
            Profile::Linear,
        )
        .unwrap_err();
        assert!(e.to_string().contains("waypoints[0].duration"), "{e}");
        assert!(Trajectory::<1>::new([0.0], &[], Profile::Linear).is_err());
        assert!(Trajectory::line([f64::NAN], [1.0], 1.0).is_err());
    }
}
