//! The 2-DOF example: vectors per DOF, units, the environment slots, and the typed
//! runtime/deployment sections other crates read.

use easc_core::plant::WallContact;
use easc_core::sequence::{Adaptation, BudgetSource, Profile};
use easc_core::AnyScenario;
use easc_model::{load_path, load_str, Code, DeadlineMissPolicy};
use std::path::PathBuf;

fn example(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(name)
}

#[test]
fn planar_example_lowers_every_field() {
    let m = load_path(&example("planar-2dof-wall.yaml")).unwrap_or_else(|d| panic!("{d}"));
    let AnyScenario::D2(c) = &m.scenario else {
        panic!("2 DOF expected")
    };
    assert_eq!(c.name, "planar-wall");
    assert_eq!(c.duration, 6.0);
    assert_eq!(*c.plant.mass(), [2.0, 2.0]);
    assert_eq!(*c.plant.damping(), [2.0, 2.0]);
    assert_eq!(*c.easc.energy_estimator.robot_model.mass(), [2.0, 2.0]);
    assert_eq!(c.loop_controller.control_law.kp, [400.0, 300.0]);
    assert_eq!(c.loop_controller.control_law.force_limit, [80.0, 80.0]);
    assert_eq!(
        c.easc.energy_estimator.lc_model.force_limit,
        [f64::INFINITY; 2]
    );
    assert_eq!(c.easc.setpoint_computing.waypoints.len(), 2);
    assert_eq!(c.easc.setpoint_computing.waypoints[0].goal, [0.5, 0.2]);
    assert_eq!(c.easc.setpoint_computing.waypoints[1].duration, 1.5);
    assert_eq!(c.easc.setpoint_computing.profile, Profile::MinimumJerk);
    assert_eq!(c.easc.setpoint_computing.goal_tolerance, 0.005);
    assert_eq!(c.loop_controller.energy_tank.initial, 0.01);
    assert_eq!(c.easc.energy_estimator.budget, BudgetSource::Preview);
    let Adaptation::TankServo(ts) = c.easc.setpoint_computing.adaptation else {
        panic!("tank servo expected")
    };
    assert_eq!(ts.band, 0.02);
    assert_eq!(ts.min_rate, 0.05); // default
    let wall = WallContact {
        position: [0.8, 10.0],
        stiffness: [5000.0; 2],
        damping: [10.0; 2],
    };
    assert_eq!(c.environment, Some(wall));
    assert_eq!(c.easc.energy_estimator.environment_model, Some(wall));

    let rt = m.runtime.expect("runtime section");
    assert_eq!(rt.watchdog_timeout, Some(0.005));
    assert_eq!(rt.deadline_miss, DeadlineMissPolicy::SafeStop);
    let r = rt.realtime.unwrap();
    assert!(r.enabled && r.lock_memory);
    assert_eq!((r.priority, r.cpu), (Some(80), Some(1)));
    let dep = m.deployment.clone().expect("deployment section");
    assert_eq!(dep.key_prefix, "easc/base1");
    assert_eq!(dep.endpoints, vec!["tcp/127.0.0.1:7447".to_string()]);
    assert_eq!(dep.limits.max_force, Some(80.0));
    assert_eq!(dep.limits.max_budget_per_tick, Some(0.05));
    assert_eq!(
        m.resolve(dep.config_file.as_deref().unwrap()),
        example("zenoh.json5")
    );
}

#[test]
fn planar_example_runs_and_reaches_its_goal() {
    let m = load_path(&example("planar-2dof-wall.yaml")).unwrap();
    let AnyScenario::D2(c) = &m.scenario else {
        panic!()
    };
    let (trace, s) = easc_core::simulate(c).unwrap();
    assert_eq!(trace.len(), 6001);
    assert!(
        s.final_position_error < c.easc.setpoint_computing.goal_tolerance,
        "{s:?}"
    );
}

#[test]
fn bad_runtime_and_deployment_values_are_located() {
    let src = std::fs::read_to_string(example("planar-2dof-wall.yaml"))
        .unwrap()
        .replace("watchdog: 5 ms", "watchdog: -5 ms")
        .replace("deadline_miss: safe_stop", "deadline_miss: panic")
        .replace("priority: 80", "priority: 100")
        .replace("key_prefix: easc/base1", "key_prefix: easc/*")
        .replace("tcp/127.0.0.1:7447", "localhost")
        .replace("max_force: 80 N", "max_force: 80 J");
    let d = load_str(&src, "w.yaml").unwrap_err();
    assert_eq!(
        d.codes(),
        vec![
            Code::OutOfRange,
            Code::BadChoice,
            Code::OutOfRange,
            Code::OutOfRange,
            Code::OutOfRange,
            Code::WrongUnit
        ],
        "{d}"
    );
    let text = d.to_string();
    for key in [
        "runtime.watchdog",
        "runtime.deadline_miss",
        "runtime.realtime.priority",
        "deployment.key_prefix",
        "deployment.endpoints[0]",
        "deployment.limits.max_force",
    ] {
        assert!(text.contains(key), "{key} not named in\n{text}");
    }
}
