//! The published robots load with their joint counts, and the law's gravity compensation (from
//! its own copy of the nominal model) holds each one still where the plan holds it.
#![cfg(feature = "mujoco")]
use easc_core::control::ControlLaw;
use easc_core::plant::PhysicalSystem;
use easc_core::Position;
use easc_mujoco::{GravityPd, MjArm, Obstacle, PdGains, Reality, Robot};

fn hold<const N: usize>(robot: Robot, q: [f64; N], reality: Reality) -> f64 {
    let t = 1e-3;
    let gains = PdGains {
        kp: [0.0; N],
        kd: [0.0; N],
    };
    let mut law =
        GravityPd::new(&robot.model::<N>(&Reality::nominal(), t).unwrap(), gains, t).unwrap();
    let mut arm = MjArm::new(robot.model::<N>(&reality, t).unwrap(), q).unwrap();
    for _ in 0..1000 {
        let tau = law.steer(&Position(q), &arm.feedback());
        arm.advance(&tau, &[0.0; N]);
    }
    let qe = arm.q();
    (0..N).map(|i| (qe[i] - q[i]).abs()).fold(0.0, f64::max)
}

#[test]
fn gravity_compensation_holds_the_panda_and_the_ur5_and_a_payload_pulls_them_down() {
    let ur5 = [0.3, -1.2, 1.1, -0.8, 0.5, 0.2];
    let panda = Robot::PANDA_DEFAULT;
    // pure gravity compensation, no PD: the nominal arm stays where it is
    assert!(hold(Robot::Ur5, ur5, Reality::nominal()) < 1e-9);
    assert!(hold(Robot::Panda, panda, Reality::nominal()) < 1e-9);
    // with 1 kg the law does not know, it falls within a second
    let heavy = Reality {
        payload: 1.0,
        ..Reality::nominal()
    };
    assert!(hold(Robot::Ur5, ur5, heavy) > 1e-2);
    assert!(hold(Robot::Panda, panda, heavy) > 1e-2);
}

#[test]
fn the_robots_have_their_published_joint_counts_and_masses() {
    let panda = Robot::Panda.model::<7>(&Reality::nominal(), 1e-3).unwrap();
    let ur5 = Robot::Ur5.model::<6>(&Reality::nominal(), 1e-3).unwrap();
    // example-robot-data: Panda links 0–7 + hand + fingers, UR5 links without the base
    let mass = |m: &easc_mujoco::MjModel| m.body_mass().iter().sum::<f64>();
    assert!((mass(&panda) - 16.822132).abs() < 1e-9, "{}", mass(&panda));
    assert!((mass(&ur5) - (3.7 + 8.393 + 2.275 + 1.219 + 1.219 + 0.1879)).abs() < 1e-9);
    assert_eq!(Robot::Panda.dof(), 7);
    assert_eq!(Robot::Ur5.dof(), 6);
}

#[test]
fn an_obstacle_is_placed_where_asked_and_touched_only_by_the_arm() {
    let at = [0.4, 0.1, 0.8];
    let reality = Reality {
        obstacle: Some(Obstacle {
            centre: at,
            half_size: [0.05, 0.06, 0.07],
        }),
        ..Reality::nominal()
    };
    let m = Robot::Panda.model::<7>(&reality, 1e-3).unwrap();
    let boxes: Vec<usize> = (0..m.ffi().ngeom as usize)
        .filter(|&g| m.geom_conaffinity()[g] == 1)
        .collect();
    assert_eq!(boxes.len(), 1);
    let g = boxes[0];
    assert_eq!(m.geom_bodyid()[g], 0);
    for (p, a) in m.geom_pos()[g].iter().zip(at) {
        assert!((p - a).abs() < 1e-12);
    }
    assert!((m.geom_size()[g][2] - 0.07).abs() < 1e-12);
    // the arm's own geoms never touch each other
    for h in 0..m.ffi().ngeom as usize {
        if h != g {
            assert_eq!(m.geom_conaffinity()[h], 0);
        }
    }
    // an obstacle out of range is refused by name
    let bad = Reality {
        obstacle: Some(Obstacle {
            centre: [0.0, f64::NAN, 0.0],
            half_size: [0.05; 3],
        }),
        ..Reality::nominal()
    };
    let msg = Robot::Panda.model::<7>(&bad, 1e-3).unwrap_err().to_string();
    assert!(msg.contains("reality.obstacle.centre[1]"), "{msg}");
}

/// Deterministic pseudo-random numbers in [-a, a].
fn numbers(seed: u64) -> impl FnMut(f64) -> f64 {
    let mut s = seed;
    move |a| {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 * a - a
    }
}

fn law_terms_match_mujoco<const N: usize>(robot: Robot) -> (f64, f64) {
    let model = robot.model::<N>(&Reality::nominal(), 1e-3).unwrap();
    let gains = PdGains {
        kp: [0.0; N],
        kd: [0.0; N],
    };
    let law = GravityPd::new(&model, gains, 1e-3).unwrap();
    let mut arm = MjArm::<N>::new(model, [0.0; N]).unwrap();
    let mut r = numbers(7 + N as u64);
    let (mut wg, mut we) = (0.0f64, 0.0f64);
    for _ in 0..200 {
        let q: [f64; N] = std::array::from_fn(|_| r(2.5));
        let v: [f64; N] = std::array::from_fn(|_| r(2.0));
        arm.set_state(&q, &[0.0; N]);
        let g = arm.gravity_torques();
        let gl = law.gravity_at(&q);
        arm.set_state(&q, &v);
        let mv = arm.inertia_times(&v);
        let ek = 0.5 * (0..N).map(|i| v[i] * mv[i]).sum::<f64>();
        assert!((ek - arm.kinetic_energy()).abs() < 1e-12);
        for i in 0..N {
            wg = wg.max((g[i] - gl[i]).abs());
        }
        we = we.max((law.kinetic_energy_at(&q, &v) - ek).abs());
    }
    (wg, we)
}

#[test]
fn the_laws_rigid_body_terms_are_mujocos() {
    let (g, e) = law_terms_match_mujoco::<7>(Robot::Panda);
    assert!(g < 1e-11 && e < 1e-12, "Panda: g {g}, E_kin {e}");
    let (g, e) = law_terms_match_mujoco::<6>(Robot::Ur5);
    assert!(g < 1e-11 && e < 1e-12, "UR5: g {g}, E_kin {e}");
}

#[test]
fn the_laws_terms_hold_for_joints_off_the_body_origin_and_with_a_reference_angle() {
    // MJCF: hinge anchors away from the body origins, tilted axes, a reference angle, armature
    let xml = r#"<mujoco><worldbody>
      <body pos="0.1 0 0.2" quat="0.9 0.1 0.3 0.2">
        <joint type="hinge" pos="0.05 -0.02 0.1" axis="0.3 0.4 0.86" ref="0.4" armature="0.02"/>
        <inertial pos="0.1 0.05 -0.03" mass="1.7" fullinertia="0.05 0.04 0.03 0.004 -0.002 0.001"/>
        <body pos="0.3 0.1 0" quat="0.7 0 0.7 0.1">
          <joint type="hinge" pos="-0.1 0 0.05" axis="1 0 0"/>
          <inertial pos="0.0 0.2 0.01" mass="0.9" diaginertia="0.02 0.015 0.01"/>
          <body pos="0 0.25 0.05">
            <joint type="hinge" axis="0 1 0"/>
            <inertial pos="0.02 0.08 0" mass="0.4" diaginertia="0.004 0.003 0.002"/>
          </body>
        </body>
      </body></worldbody></mujoco>"#;
    let model = std::sync::Arc::new(easc_mujoco::MjModel::from_xml_string(xml).unwrap());
    let gains = PdGains {
        kp: [0.0; 3],
        kd: [0.0; 3],
    };
    let law = GravityPd::new(&model, gains, 1e-3).unwrap();
    let mut arm = MjArm::<3>::new(model, [0.0; 3]).unwrap();
    let mut r = numbers(3);
    for _ in 0..100 {
        let q: [f64; 3] = std::array::from_fn(|_| r(3.0));
        let v: [f64; 3] = std::array::from_fn(|_| r(2.0));
        arm.set_state(&q, &[0.0; 3]);
        let (g, gl) = (arm.gravity_torques(), law.gravity_at(&q));
        arm.set_state(&q, &v);
        let mv = arm.inertia_times(&v);
        let ek = 0.5 * (0..3).map(|i| v[i] * mv[i]).sum::<f64>();
        for i in 0..3 {
            assert!((g[i] - gl[i]).abs() < 1e-12, "{q:?}: {g:?} vs {gl:?}");
        }
        assert!((law.kinetic_energy_at(&q, &v) - ek).abs() < 1e-12, "{q:?}");
        assert!(g.iter().any(|x| x.abs() > 0.1) && ek > 1e-3);
    }
    // a joint that is not a hinge is refused, naming the body
    let slide = xml.replacen(
        r#"<joint type="hinge" axis="0 1 0"/>"#,
        r#"<joint type="slide" axis="0 1 0"/>"#,
        1,
    );
    let model = easc_mujoco::MjModel::from_xml_string(&slide).unwrap();
    let msg = GravityPd::<3>::new(&model, gains, 1e-3)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("body 3") && msg.contains("hinge"), "{msg}");
}
