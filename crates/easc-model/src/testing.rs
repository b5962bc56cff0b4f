//! Generated models for benchmarks and tests.

use std::fmt::Write;

/// A valid model of `systems` independent control structures (each the paper's use case with
/// its own names), 13 components each: a 1,001-component model is `fleet_model(77)`.
pub fn fleet_model(systems: usize) -> String {
    let mut s = String::from(
        "easc: 1\nname: fleet\ndimension: 1\nrates: { loop: 1 ms, sequence: 1 ms }\nduration: 3 s\ncomponents:\n",
    );
    let mut c = String::from("connections:\n");
    for i in 0..systems {
        let _ = write!(
            s,
            "  sys{i}:
    kind: system
    contains:
      easc{i}:
        kind: easc
        contains:
          planner{i}:
            kind: setpoint_computing
            params: {{ start: 0 m, waypoints: [{{ goal: {goal} m, duration: 1 s }}] }}
          estimator{i}:
            kind: energy_estimator
            contains:
              lcm{i}: {{ kind: lc_model, params: {{ kp: 400 N/m, ki: 1000 N/(m*s), kd: 40 N*s/m }} }}
              rm{i}: {{ kind: robot_model, params: {{ mass: 1 kg, damping: 1 N*s/m }} }}
              bs{i}: {{ kind: energy_sampling }}
      lc{i}:
        kind: loop_controller
        params: {{ kinetic_mass: 1 kg }}
        contains:
          pid{i}: {{ kind: control_law, params: {{ kp: 400 N/m, ki: 1000 N/(m*s), kd: 40 N*s/m }} }}
          obs{i}:
            kind: energy_observer
            contains:
              xs{i}: {{ kind: energy_sampling }}
              tank{i}: {{ kind: energy_tank, params: {{ initial: 0 J }} }}
      cart{i}: {{ kind: plant, params: {{ mass: 1 kg, damping: {b} N*s/m }} }}
",
            goal = 1 + i % 5,
            b = 1 + i % 3,
        );
        for (a, b) in [
            ("planner{}.sp", "lcm{}.sp"),
            ("planner{}.sp", "pid{}.sp"),
            ("lcm{}.st", "bs{}.st_in"),
            ("bs{}.st_out", "rm{}.st"),
            ("rm{}.fb", "bs{}.fb_in"),
            ("bs{}.fb_out", "lcm{}.fb"),
            ("bs{}.dh", "tank{}.dh_budget"),
            ("pid{}.st", "xs{}.st_in"),
            ("xs{}.st_out", "cart{}.st"),
            ("cart{}.fb", "xs{}.fb_in"),
            ("xs{}.fb_out", "pid{}.fb"),
            ("xs{}.dh", "tank{}.dh_ex"),
            ("pid{}.fb_rbt", "planner{}.fb_rbt"),
            ("pid{}.fb_lc", "planner{}.fb_lc"),
            ("pid{}.e_kin", "planner{}.e_kin"),
            ("pid{}.e_pot", "planner{}.e_pot"),
            ("tank{}.e_tank", "planner{}.e_tank"),
        ] {
            let _ = writeln!(
                c,
                "  - {} -> {}",
                a.replace("{}", &i.to_string()),
                b.replace("{}", &i.to_string())
            );
        }
    }
    s.push_str(&c);
    s
}
