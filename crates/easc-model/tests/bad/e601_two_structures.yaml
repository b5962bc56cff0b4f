# two control structures in one model conform, but the simulator runs one
# expect: E601
easc: 1
name: fleet
dimension: 1
rates: { loop: 1 ms, sequence: 1 ms }
duration: 3 s
components:
  sys0:
    kind: system
    contains:
      easc0:
        kind: easc
        contains:
          planner0:
            kind: setpoint_computing
            params: { start: 0 m, waypoints: [{ goal: 1 m, duration: 1 s }] }
          estimator0:
            kind: energy_estimator
            contains:
              lcm0: { kind: lc_model, params: { kp: 400 N/m, ki: 1000 N/(m*s), kd: 40 N*s/m } }
              rm0: { kind: robot_model, params: { mass: 1 kg, damping: 1 N*s/m } }
              bs0: { kind: energy_sampling }
      lc0:
        kind: loop_controller
        params: { kinetic_mass: 1 kg }
        contains:
          pid0: { kind: control_law, params: { kp: 400 N/m, ki: 1000 N/(m*s), kd: 40 N*s/m } }
          obs0:
            kind: energy_observer
            contains:
              xs0: { kind: energy_sampling }
              tank0: { kind: energy_tank, params: { initial: 0 J } }
      cart0: { kind: plant, params: { mass: 1 kg, damping: 1 N*s/m } }
  sys1:
    kind: system
    contains:
      easc1:
        kind: easc
        contains:
          planner1:
            kind: setpoint_computing
            params: { start: 0 m, waypoints: [{ goal: 2 m, duration: 1 s }] }
          estimator1:
            kind: energy_estimator
            contains:
              lcm1: { kind: lc_model, params: { kp: 400 N/m, ki: 1000 N/(m*s), kd: 40 N*s/m } }
              rm1: { kind: robot_model, params: { mass: 1 kg, damping: 1 N*s/m } }
              bs1: { kind: energy_sampling }
      lc1:
        kind: loop_controller
        params: { kinetic_mass: 1 kg }
        contains:
          pid1: { kind: control_law, params: { kp: 400 N/m, ki: 1000 N/(m*s), kd: 40 N*s/m } }
          obs1:
            kind: energy_observer
            contains:
              xs1: { kind: energy_sampling }
              tank1: { kind: energy_tank, params: { initial: 0 J } }
      cart1: { kind: plant, params: { mass: 1 kg, damping: 2 N*s/m } }
connections:
  - planner0.sp -> lcm0.sp
  - planner0.sp -> pid0.sp
  - lcm0.st -> bs0.st_in
  - bs0.st_out -> rm0.st
  - rm0.fb -> bs0.fb_in
  - bs0.fb_out -> lcm0.fb
  - bs0.dh -> tank0.dh_budget
  - pid0.st -> xs0.st_in
  - xs0.st_out -> cart0.st
  - cart0.fb -> xs0.fb_in
  - xs0.fb_out -> pid0.fb
  - xs0.dh -> tank0.dh_ex
  - pid0.fb_rbt -> planner0.fb_rbt
  - pid0.fb_lc -> planner0.fb_lc
  - pid0.e_kin -> planner0.e_kin
  - pid0.e_pot -> planner0.e_pot
  - tank0.e_tank -> planner0.e_tank
  - planner1.sp -> lcm1.sp
  - planner1.sp -> pid1.sp
  - lcm1.st -> bs1.st_in
  - bs1.st_out -> rm1.st
  - rm1.fb -> bs1.fb_in
  - bs1.fb_out -> lcm1.fb
  - bs1.dh -> tank1.dh_budget
  - pid1.st -> xs1.st_in
  - xs1.st_out -> cart1.st
  - cart1.fb -> xs1.fb_in
  - xs1.fb_out -> pid1.fb
  - xs1.dh -> tank1.dh_ex
  - pid1.fb_rbt -> planner1.fb_rbt
  - pid1.fb_lc -> planner1.fb_lc
  - pid1.e_kin -> planner1.e_kin
  - pid1.e_pot -> planner1.e_pot
  - tank1.e_tank -> planner1.e_tank
