//! A joint-space PD law with gravity compensation from the (nominal) model.

use crate::chain::{Chain, Frames};
use crate::error::{check, Result};
use easc_core::control::ControlLaw;
use easc_core::ports::{Force, ForcePosition, Position};
use mujoco_rs::prelude::MjModel;

/// PD gains per joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PdGains<const N: usize> {
    /// Stiffness [N·m/rad].
    pub kp: [f64; N],
    /// Damping [N·m·s/rad].
    pub kd: [f64; N],
}

/// `τ(k) = Kp (sp(k) − q(k)) − Kd (q(k) − q(k−1))/T + g(q(k))`: a joint-space PD law with the
/// gravity torques `g(q)` of the model it was built from (what the planner believes).
///
/// `E_pot = ½ Σ Kp e²` (the law's virtual springs). `E_kin = ½ q̇ᵀ M(q) q̇` of the model, with
/// `q̇` the feedback's finite difference. The `brake` of the safe behaviour damps and keeps
/// compensating gravity (`g` of the last steer), so that the arm does not fall while it comes
/// to rest. The rigid-body terms come from the model's tree of hinge joints, read once at
/// construction and evaluated without MuJoCo per tick (tests compare them with MuJoCo's).
#[derive(Debug, Clone)]
pub struct GravityPd<const N: usize> {
    gains: PdGains<N>,
    chain: Chain<N>,
    inv_period: f64,
    previous: Option<[f64; N]>,
    error: [f64; N],
    gravity: [f64; N],
    /// The body frames at the feedback of the last steer (`frames_at`), for `E_kin` in the
    /// same tick.
    frames: Frames<N>,
    frames_at: Option<[f64; N]>,
}

impl<const N: usize> GravityPd<N> {
    /// The law at sample period `period` [s] with the rigid-body terms of `model` (a tree of
    /// `N` hinge joints). Gains must be finite and ≥ 0.
    pub fn new(model: &MjModel, gains: PdGains<N>, period: f64) -> Result<Self> {
        for i in 0..N {
            check(
                || format!("law.kp[{i}]"),
                gains.kp[i],
                0.0,
                1e7,
                "0 to 1e7 N·m/rad",
            )?;
            check(
                || format!("law.kd[{i}]"),
                gains.kd[i],
                0.0,
                1e6,
                "0 to 1e6 N·m·s/rad",
            )?;
        }
        check(|| "law.period".into(), period, 1e-6, 0.1, "1e-6 to 0.1 s")?;
        Ok(Self {
            gains,
            chain: Chain::from_model(model)?,
            inv_period: 1.0 / period,
            previous: None,
            error: [0.0; N],
            gravity: [0.0; N],
            frames: Frames::default(),
            frames_at: None,
        })
    }

    /// The gains.
    pub fn gains(&self) -> &PdGains<N> {
        &self.gains
    }

    /// Gravity torques `g(q)` of the model at `q` [N·m] (the torques that hold it still).
    pub fn gravity_at(&self, q: &[f64; N]) -> [f64; N] {
        self.chain.gravity(&self.chain.frames(q))
    }

    /// Kinetic energy `½ q̇ᵀ M(q) q̇` of the model [J].
    pub fn kinetic_energy_at(&self, q: &[f64; N], qdot: &[f64; N]) -> f64 {
        if self.frames_at.as_ref() == Some(q) {
            self.chain.kinetic_energy(&self.frames, qdot)
        } else {
            self.chain.kinetic_energy(&self.chain.frames(q), qdot)
        }
    }
}

impl<const N: usize> ControlLaw<N> for GravityPd<N> {
    type Port = ForcePosition;

    #[inline]
    fn steer(&mut self, setpoint: &Position<N>, feedback: &Position<N>) -> Force<N> {
        let q = feedback.0;
        let previous = self.previous.unwrap_or(q);
        self.chain.frames_into(&q, &mut self.frames);
        self.frames_at = Some(q);
        self.gravity = self.chain.gravity(&self.frames);
        let mut tau = [0.0; N];
        for i in 0..N {
            let e = setpoint.0[i] - q[i];
            self.error[i] = e;
            let v = (q[i] - previous[i]) * self.inv_period;
            tau[i] = self.gains.kp[i] * e - self.gains.kd[i] * v + self.gravity[i];
        }
        self.previous = Some(q);
        Force(tau)
    }

    fn potential_energy(&self) -> f64 {
        let mut e = 0.0;
        for i in 0..N {
            e += 0.5 * self.gains.kp[i] * self.error[i] * self.error[i];
        }
        e
    }

    #[inline]
    fn position(&self, feedback: &Position<N>) -> Position<N> {
        *feedback
    }

    fn brake(&mut self, feedback: &Position<N>, previous: &Position<N>, dt: f64) -> Force<N> {
        Force(std::array::from_fn(|i| {
            -self.gains.kd[i] * (feedback.0[i] - previous.0[i]) / dt + self.gravity[i]
        }))
    }

    fn kinetic_energy(
        &self,
        _mass: &[f64; N],
        feedback: &Position<N>,
        previous: &Position<N>,
        _held: &Force<N>,
        inv_period: f64,
    ) -> f64 {
        let v: [f64; N] = std::array::from_fn(|i| (feedback.0[i] - previous.0[i]) * inv_period);
        self.kinetic_energy_at(&feedback.0, &v)
    }

    fn damping_gain(&self) -> [f64; N] {
        self.gains.kd
    }
}
