//! A joint-space PD law with gravity compensation from the (nominal) model.

use crate::error::{check, Result};
use easc_core::control::ControlLaw;
use easc_core::ports::{Force, ForcePosition, Position};
use mujoco_rs::mujoco_c::{mj_comPos, mj_comVel, mj_kinematics, mj_makeM, mj_mulM, mj_rne};
use mujoco_rs::prelude::{MjData, MjModel};
use std::sync::Arc;

/// PD gains per joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PdGains<const N: usize> {
    /// Stiffness [N·m/rad].
    pub kp: [f64; N],
    /// Damping [N·m·s/rad].
    pub kd: [f64; N],
}

/// `τ(k) = Kp (sp(k) − q(k)) − Kd (q(k) − q(k−1))/T + g(q(k))`: a joint-space PD law with the
/// gravity torques `g(q)` of its own copy of the model (what the planner believes; MuJoCo's
/// `C(q, 0)`).
///
/// `E_pot = ½ Σ Kp e²` (the law's virtual springs). `E_kin = ½ q̇ᵀ M(q) q̇` with `q̇` the
/// feedback's finite difference and `M(q)` the model's inertia at the feedback of the law's last
/// [`steer`](ControlLaw::steer) (every tick, also in the safe behaviour). The `brake` of the safe
/// behaviour damps and keeps compensating gravity (`g` of the last steer), so that the arm does
/// not fall while it comes to rest.
#[derive(Debug, Clone)]
pub struct GravityPd<const N: usize> {
    gains: PdGains<N>,
    data: MjData<Arc<MjModel>>,
    inv_period: f64,
    previous: Option<[f64; N]>,
    error: [f64; N],
    gravity: [f64; N],
}

impl<const N: usize> GravityPd<N> {
    /// The law at sample period `period` [s] with gravity compensation from `model`
    /// (`N` DOF). Gains must be finite and ≥ 0.
    pub fn new(model: Arc<MjModel>, gains: PdGains<N>, period: f64) -> Result<Self> {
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
        let nv = model.ffi().nv as usize;
        if nv != N {
            return Err(crate::ArmError::Dof {
                path: "(law model)".into(),
                expected: N,
                found: nv,
            });
        }
        let mut data = MjData::new(model);
        data.qvel_mut().fill(0.0);
        Ok(Self {
            gains,
            data,
            inv_period: 1.0 / period,
            previous: None,
            error: [0.0; N],
            gravity: [0.0; N],
        })
    }

    /// The gains.
    pub fn gains(&self) -> &PdGains<N> {
        &self.gains
    }

    /// Gravity torques `g(q)` of the model at `q` [N·m]; also leaves `M(q)` computed for
    /// [`inertia_times`](Self::inertia_times).
    pub fn gravity_at(&mut self, q: &[f64; N]) -> [f64; N] {
        self.data.qpos_mut().copy_from_slice(q);
        let mut g = [0.0; N];
        // SAFETY: model and data belong together; qvel is zero, so mj_rne without the
        // acceleration term is C(q, 0) = g(q); g has nv elements
        unsafe {
            let m = self.data.model().ffi() as *const _;
            let d = self.data.ffi_mut();
            mj_kinematics(m, d);
            mj_comPos(m, d);
            mj_makeM(m, d);
            mj_comVel(m, d);
            mj_rne(m, d, 0, g.as_mut_ptr());
        }
        g
    }

    /// `M(q) v` at the `q` of the last [`gravity_at`](Self::gravity_at) / steer.
    pub fn inertia_times(&self, v: &[f64; N]) -> [f64; N] {
        let mut r = [0.0; N];
        // SAFETY: model and data belong together; M was made by gravity_at; r, v have nv entries
        unsafe {
            mj_mulM(
                self.data.model().ffi(),
                self.data.ffi(),
                r.as_mut_ptr(),
                v.as_ptr(),
            )
        };
        r
    }
}

impl<const N: usize> ControlLaw<N> for GravityPd<N> {
    type Port = ForcePosition;

    #[inline]
    fn steer(&mut self, setpoint: &Position<N>, feedback: &Position<N>) -> Force<N> {
        let q = feedback.0;
        let previous = self.previous.unwrap_or(q);
        self.gravity = self.gravity_at(&q);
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

    fn brake(&self, feedback: &Position<N>, previous: &Position<N>, dt: f64) -> Force<N> {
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
        let mv = self.inertia_times(&v);
        let mut e = 0.0;
        for i in 0..N {
            e += 0.5 * v[i] * mv[i];
        }
        e
    }

    fn damping_gain(&self) -> [f64; N] {
        self.gains.kd
    }
}
