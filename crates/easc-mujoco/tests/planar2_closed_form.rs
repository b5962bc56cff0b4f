//! The planar 2-link arm (models/planar2.urdf, Robot::PLANAR2) against its closed form:
//! M(q), the gravity torques g(q), MuJoCo's kinetic and potential energy, and a payload as a
//! point mass at the last link's centre of mass.
#![cfg(feature = "mujoco")]
use easc_core::plant::PhysicalSystem;
use easc_mujoco::{GravityPd, MjArm, PdGains, Reality, Robot};

const G: f64 = 9.81;

/// Closed form (links along x, joints about −y, z up): M, g, and V = Σ m g z_com.
fn closed_form(q: [f64; 2], payload: f64) -> ([[f64; 2]; 2], [f64; 2], f64) {
    let p = Robot::PLANAR2;
    let (m1, m2) = (p.m[0], p.m[1] + payload);
    let (l1, lc1, lc2) = (p.l[0], p.lc[0], p.lc[1]);
    let (i1, i2) = (p.i[0], p.i[1]);
    let c2 = q[1].cos();
    let m11 = i1 + i2 + m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * c2);
    let m12 = i2 + m2 * (lc2 * lc2 + l1 * lc2 * c2);
    let m22 = i2 + m2 * lc2 * lc2;
    let c1 = q[0].cos();
    let c12 = (q[0] + q[1]).cos();
    let g1 = G * ((m1 * lc1 + m2 * l1) * c1 + m2 * lc2 * c12);
    let g2 = G * m2 * lc2 * c12;
    let v = G * (m1 * lc1 * q[0].sin() + m2 * (l1 * q[0].sin() + lc2 * (q[0] + q[1]).sin()));
    ([[m11, m12], [m12, m22]], [g1, g2], v)
}

/// Deterministic pseudo-random numbers in [-a, a] (no dependency).
fn configs(n: usize, a: f64) -> Vec<[f64; 2]> {
    let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 * a - a
    };
    (0..n).map(|_| [next(), next()]).collect()
}

/// M(q) from the law's kinetic energy by polarization: M_ij = E(e_i + e_j) − E(e_i) − E(e_j).
fn inertia(pd: &GravityPd<2>, q: &[f64; 2]) -> [[f64; 2]; 2] {
    let e = |v: [f64; 2]| pd.kinetic_energy_at(q, &v);
    let (e0, e1) = (e([1.0, 0.0]), e([0.0, 1.0]));
    let m01 = e([1.0, 1.0]) - e0 - e1;
    [[2.0 * e0, m01], [m01, 2.0 * e1]]
}

fn law(reality: &Reality) -> GravityPd<2> {
    let model = Robot::Planar2.model::<2>(reality, 1e-3).unwrap();
    let gains = PdGains {
        kp: [0.0; 2],
        kd: [0.0; 2],
    };
    GravityPd::new(&model, gains, 1e-3).unwrap()
}

#[test]
fn inertia_and_gravity_match_the_closed_form() {
    let pd = law(&Reality::nominal());
    let model = Robot::Planar2
        .model::<2>(&Reality::nominal(), 1e-3)
        .unwrap();
    let mut arm = MjArm::<2>::new(model, [0.0; 2]).unwrap();
    let mut worst = (0.0f64, 0.0f64);
    for q in configs(200, 3.0) {
        let (m, g, _) = closed_form(q, 0.0);
        // the law's own terms, and MuJoCo's
        arm.set_state(&q, &[0.0; 2]);
        let (gm, gj) = (pd.gravity_at(&q), arm.gravity_torques());
        let ml = inertia(&pd, &q);
        let cols = [
            arm.inertia_times(&[1.0, 0.0]),
            arm.inertia_times(&[0.0, 1.0]),
        ];
        for i in 0..2 {
            for j in 0..2 {
                worst.0 = worst.0.max((ml[i][j] - m[i][j]).abs());
                worst.0 = worst.0.max((cols[j][i] - m[i][j]).abs());
            }
            worst.1 = worst.1.max((gm[i] - g[i]).abs()).max((gj[i] - g[i]).abs());
        }
        // the terms are of the arm's size, so 1e-12 is a real bound
        assert!(m[0][0] > 0.2 && g[0].abs() + g[1].abs() > 1e-3);
    }
    assert!(worst.0 < 1e-12, "M(q): worst difference {}", worst.0);
    assert!(worst.1 < 1e-12, "g(q): worst difference {}", worst.1);
}

#[test]
fn mujoco_energy_matches_the_closed_form() {
    let model = Robot::Planar2
        .model::<2>(&Reality::nominal(), 1e-3)
        .unwrap();
    let mut arm = MjArm::<2>::new(model, [0.0; 2]).unwrap();
    let vs = configs(100, 4.0);
    for (q, v) in configs(100, 3.0).into_iter().zip(vs) {
        arm.set_state(&q, &v);
        let (m, _, pe) = closed_form(q, 0.0);
        let ke =
            0.5 * (m[0][0] * v[0] * v[0] + 2.0 * m[0][1] * v[0] * v[1] + m[1][1] * v[1] * v[1]);
        assert!((arm.kinetic_energy() - ke).abs() < 1e-12, "{q:?} {v:?}");
        assert!((arm.potential_energy() - pe).abs() < 1e-12, "{q:?}");
        assert_eq!(arm.energy(), [arm.potential_energy(), arm.kinetic_energy()]);
    }
}

#[test]
fn a_payload_is_a_point_mass_at_the_last_links_centre_of_mass() {
    let reality = Reality {
        payload: 2.0,
        ..Reality::nominal()
    };
    let pd = law(&reality);
    for q in configs(50, 3.0) {
        let (m, g, _) = closed_form(q, 2.0);
        let gm = pd.gravity_at(&q);
        let ml = inertia(&pd, &q);
        for i in 0..2 {
            assert!((gm[i] - g[i]).abs() < 1e-12);
            assert!((ml[i][1] - m[i][1]).abs() < 1e-12);
        }
    }
    // and the nominal model does not have it: g₂ differs by m_p g lc₂ cos(q₁ + q₂)
    let q = [0.3, -0.2];
    let d = law(&reality).gravity_at(&q)[1] - law(&Reality::nominal()).gravity_at(&q)[1];
    let expect = 2.0 * G * Robot::PLANAR2.lc[1] * (0.1f64).cos();
    assert!((d - expect).abs() < 1e-12, "{d} vs {expect}");
}

#[test]
fn a_wrong_joint_count_or_parameter_is_refused_by_name() {
    let e = Robot::Panda
        .model::<6>(&Reality::nominal(), 1e-3)
        .unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("panda.urdf") && msg.contains("7 joint DOF") && msg.contains("6"),
        "{msg}"
    );
    let bad = Reality {
        payload: -1.0,
        ..Reality::nominal()
    };
    let msg = Robot::Planar2
        .model::<2>(&bad, 1e-3)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("reality.payload") && msg.contains("-1"),
        "{msg}"
    );
    let msg = Robot::Planar2
        .model::<2>(&Reality::nominal(), 0.0)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("period"), "{msg}");
    let model = Robot::Planar2
        .model::<2>(&Reality::nominal(), 1e-3)
        .unwrap();
    let gains = PdGains {
        kp: [1.0, f64::NAN],
        kd: [0.0; 2],
    };
    let msg = GravityPd::new(&model, gains, 1e-3).unwrap_err().to_string();
    assert!(msg.contains("law.kp[1]"), "{msg}");
    let msg = MjArm::<2>::new(model, [0.0, f64::INFINITY])
        .unwrap_err()
        .to_string();
    assert!(msg.contains("q0[1]"), "{msg}");
}
