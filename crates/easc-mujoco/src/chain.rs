//! The rigid-body terms the PD law needs, from the compiled model's parameters, without MuJoCo
//! at tick time: gravity torques `g(q)` and the kinetic energy `½ q̇ᵀ M(q) q̇` of a tree of hinge
//! joints (one per body). MuJoCo computes the same terms (and the tests compare them), but a
//! MuJoCo forward pass costs about a MuJoCo step's fifth per call, and the stack needs two per
//! tick (the loop controller's law and its model in the estimator).

use crate::error::{ArmError, Result};
use mujoco_rs::mujoco_c::mjtJoint;
use mujoco_rs::prelude::MjModel;

type V3 = [f64; 3];
type M3 = [[f64; 3]; 3];

/// The kinematic tree and inertias of a model with `N` hinge joints, body `b` (1..=N) moved by
/// joint `b − 1`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Chain<const N: usize> {
    /// Parent of each body, as a chain index (`None`: the world).
    parent: [Option<usize>; N],
    /// Body position and orientation in the parent at q = qpos0, and the two constant terms
    /// of its orientation at angle θ from there: `rot · Rot(axis, θ) = rot + sin θ · rot_k +
    /// (1 − cos θ) · rot_kk`, with `K = [axis]×`, `rot_k = rot·K`, `rot_kk = rot·K²` (Rodrigues).
    pos: [V3; N],
    rot: [M3; N],
    rot_k: [M3; N],
    rot_kk: [M3; N],
    /// Joint anchor and axis in the body frame, and the joint's reference angle.
    anchor: [V3; N],
    axis: [V3; N],
    qpos0: [f64; N],
    /// Mass, centre of mass (body frame), principal axes (body frame, columns) and moments.
    mass: [f64; N],
    com: [V3; N],
    principal: [M3; N],
    moments: [V3; N],
    /// Rotor inertia added to each joint (MuJoCo's armature).
    armature: [f64; N],
    gravity: V3,
}

/// Body frames at a configuration (world).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Frames<const N: usize> {
    x: [V3; N],
    r: [M3; N],
}

impl<const N: usize> Chain<N> {
    /// Read from a compiled model; refused unless it is a tree of `N` hinge joints, one per
    /// body, in body order.
    pub(crate) fn from_model(m: &MjModel) -> Result<Self> {
        let f = m.ffi();
        let bad = |what: String| ArmError::Structure { what };
        if f.nbody as usize != N + 1 || f.njnt as usize != N || f.nv as usize != N {
            return Err(bad(format!(
                "{} bodies, {} joints, {} DOF; expected {} bodies and {N} hinge joints",
                f.nbody,
                f.njnt,
                f.nv,
                N + 1
            )));
        }
        let mut c = Self {
            parent: [None; N],
            pos: [[0.0; 3]; N],
            rot: [[[0.0; 3]; 3]; N],
            rot_k: [[[0.0; 3]; 3]; N],
            rot_kk: [[[0.0; 3]; 3]; N],
            anchor: [[0.0; 3]; N],
            axis: [[0.0; 3]; N],
            qpos0: [0.0; N],
            mass: [0.0; N],
            com: [[0.0; 3]; N],
            principal: [[[0.0; 3]; 3]; N],
            moments: [[0.0; 3]; N],
            armature: [0.0; N],
            gravity: f.opt.gravity,
        };
        for i in 0..N {
            let b = i + 1;
            let j = m.body_jntadr()[b];
            if m.body_jntnum()[b] != 1
                || j as usize != i
                || m.jnt_type()[i] as i32 != mjtJoint::mjJNT_HINGE as i32
            {
                return Err(bad(format!(
                    "body {b} is not moved by exactly one hinge joint, number {i}"
                )));
            }
            let p = m.body_parentid()[b] as usize;
            c.parent[i] = if p == 0 { None } else { Some(p - 1) };
            c.pos[i] = m.body_pos()[b];
            c.rot[i] = quat_to_matrix(&m.body_quat()[b]);
            c.anchor[i] = m.jnt_pos()[i];
            c.axis[i] = m.jnt_axis()[i];
            let k = skew(&c.axis[i]);
            c.rot_k[i] = mul(&c.rot[i], &k);
            c.rot_kk[i] = mul(&c.rot_k[i], &k);
            c.qpos0[i] = m.qpos0()[i];
            c.mass[i] = m.body_mass()[b];
            c.com[i] = m.body_ipos()[b];
            c.principal[i] = quat_to_matrix(&m.body_iquat()[b]);
            c.moments[i] = m.body_inertia()[b];
            c.armature[i] = m.dof_armature()[i];
        }
        Ok(c)
    }

    /// Body frames in the world at `q`.
    pub(crate) fn frames(&self, q: &[f64; N]) -> Frames<N> {
        let mut x = [[0.0; 3]; N];
        let mut r = [[[0.0; 3]; 3]; N];
        for i in 0..N {
            let (xp, rp) = match self.parent[i] {
                Some(p) => (x[p], r[p]),
                None => ([0.0; 3], IDENTITY),
            };
            let (s, c) = (q[i] - self.qpos0[i]).sin_cos();
            let t = 1.0 - c;
            let mut local = self.rot[i];
            for (a, row) in local.iter_mut().enumerate() {
                for (b, v) in row.iter_mut().enumerate() {
                    *v += s * self.rot_k[i][a][b] + t * self.rot_kk[i][a][b];
                }
            }
            // the hinge turns the body about its anchor a: x + R a stays where it was
            let pivot = add(&self.pos[i], &apply(&self.rot[i], &self.anchor[i]));
            let offset = sub(&pivot, &apply(&local, &self.anchor[i]));
            x[i] = add(&xp, &apply(&rp, &offset));
            r[i] = mul(&rp, &local);
        }
        Frames { x, r }
    }

    /// Gravity torques `g(q)` [N·m]: the torques that hold the arm still (MuJoCo's `C(q, 0)`).
    pub(crate) fn gravity(&self, f: &Frames<N>) -> [f64; N] {
        // subtree mass and first moment, leaves first (parents come before children)
        let mut m_sub = self.mass;
        let mut c_sub = [[0.0; 3]; N];
        for i in 0..N {
            c_sub[i] = scale(&add(&f.x[i], &apply(&f.r[i], &self.com[i])), self.mass[i]);
        }
        let mut g = [0.0; N];
        for i in (0..N).rev() {
            let a = add(&f.x[i], &apply(&f.r[i], &self.anchor[i]));
            let axis = apply(&f.r[i], &self.axis[i]);
            // generalized gravity force: axis · ((c − M a) × g); compensating it is its negative
            let lever = sub(&c_sub[i], &scale(&a, m_sub[i]));
            g[i] = -dot(&axis, &cross(&lever, &self.gravity));
            if let Some(p) = self.parent[i] {
                m_sub[p] += m_sub[i];
                c_sub[p] = add(&c_sub[p], &c_sub[i]);
            }
        }
        g
    }

    /// Kinetic energy `½ q̇ᵀ M(q) q̇` [J], body by body (translation of the centre of mass,
    /// rotation about it) plus the joints' armature.
    pub(crate) fn kinetic_energy(&self, f: &Frames<N>, qdot: &[f64; N]) -> f64 {
        let mut w = [[0.0; 3]; N];
        let mut v = [[0.0; 3]; N]; // velocity of each body's centre of mass
        let mut com = [[0.0; 3]; N];
        let mut e = 0.0;
        for i in 0..N {
            com[i] = add(&f.x[i], &apply(&f.r[i], &self.com[i]));
            let a = add(&f.x[i], &apply(&f.r[i], &self.anchor[i]));
            let wj = scale(&apply(&f.r[i], &self.axis[i]), qdot[i]);
            let (wp, vp) = match self.parent[i] {
                // the parent's rigid motion at this body's centre of mass
                Some(p) => (w[p], add(&v[p], &cross(&w[p], &sub(&com[i], &com[p])))),
                None => ([0.0; 3], [0.0; 3]),
            };
            w[i] = add(&wp, &wj);
            v[i] = add(&vp, &cross(&wj, &sub(&com[i], &a)));
            let axes = mul(&f.r[i], &self.principal[i]);
            let mut rot = 0.0;
            for k in 0..3 {
                let wk = w[i][0] * axes[0][k] + w[i][1] * axes[1][k] + w[i][2] * axes[2][k];
                rot += self.moments[i][k] * wk * wk;
            }
            e += 0.5 * (self.mass[i] * dot(&v[i], &v[i]) + rot)
                + 0.5 * self.armature[i] * qdot[i] * qdot[i];
        }
        e
    }
}

const IDENTITY: M3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

fn quat_to_matrix(q: &[f64; 4]) -> M3 {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    let (w, x, y, z) = (q[0] / n, q[1] / n, q[2] / n, q[3] / n);
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// `[a]×`: the matrix of `v ↦ a × v`.
fn skew(a: &V3) -> M3 {
    [[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]]
}

#[inline(always)]
fn mul(a: &M3, b: &M3) -> M3 {
    let mut r = [[0.0; 3]; 3];
    for (i, row) in r.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    r
}

#[inline(always)]
fn apply(a: &M3, v: &V3) -> V3 {
    [dot(&a[0], v), dot(&a[1], v), dot(&a[2], v)]
}

#[inline(always)]
fn add(a: &V3, b: &V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline(always)]
fn sub(a: &V3, b: &V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline(always)]
fn scale(a: &V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

#[inline(always)]
fn dot(a: &V3, b: &V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
fn cross(a: &V3, b: &V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
