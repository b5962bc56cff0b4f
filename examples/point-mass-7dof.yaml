# yaml-language-server: $schema=../schema/easc-model.schema.json
# Seven decoupled point masses (for example the joints of a 7-DOF arm, each seen as one
# mass with viscous friction), each driven by the paper's PID (Kp 400 N/m, Ki 1000 N/(m*s),
# Kd 40 N*s/m) to its own goal in 1 s. Every axis has its own mass and damping; the estimator's
# robot model knows them (model = reality, like the paper's ideal scenario, Fig. 8), so the
# tank stays at zero while the budget flows. Any dimension in easc_core::SUPPORTED_DIMENSIONS
# (crates/easc-core/src/dimensions.rs) runs the same way.
easc: 1
name: point-mass-7dof
description: 7 decoupled point masses, one waypoint in 7-D
dimension: 7
causality: force_position
rates: { loop: 1 ms, sequence: 1 ms }
duration: 3 s

components:
  easc:
    kind: easc
    contains:
      planner:
        kind: setpoint_computing
        params:
          start: 0 m
          waypoints:
            - { goal: [1 m, -0.5 m, 30 cm, 0.8 m, -20 cm, 0.6 m, 10 cm], duration: 1 s }
          profile: linear
          goal_tolerance: 1 cm
          adaptation: none
      estimator:
        kind: energy_estimator
        params: { budget: lockstep }
        contains:
          lc_model:
            kind: lc_model
            params: { kp: 400 N/m, ki: 1000 N/(m*s), kd: 40 N*s/m }
          robot_model:
            kind: robot_model
            params:
              mass: [1 kg, 1.5 kg, 2 kg, 2.5 kg, 3 kg, 0.5 kg, 800 g]
              damping: [1 N*s/m, 2 N*s/m, 0.5 N*s/m, 3 N*s/m, 1.5 N*s/m, 0.2 N*s/m, 1 N*s/m]
          budget_sampling: { kind: energy_sampling }
  lc:
    kind: loop_controller
    params: { kinetic_mass: [1 kg, 1.5 kg, 2 kg, 2.5 kg, 3 kg, 0.5 kg, 800 g] }
    contains:
      pid:
        kind: control_law
        params: { kp: 400 N/m, ki: 1000 N/(m*s), kd: 40 N*s/m }
      observer:
        kind: energy_observer
        contains:
          ex_sampling: { kind: energy_sampling }
          tank: { kind: energy_tank, params: { initial: 0 J } }
  arm:
    kind: plant
    params:
      mass: [1 kg, 1.5 kg, 2 kg, 2.5 kg, 3 kg, 0.5 kg, 800 g]
      damping: [1 N*s/m, 2 N*s/m, 0.5 N*s/m, 3 N*s/m, 1.5 N*s/m, 0.2 N*s/m, 1 N*s/m]

connections:
  # setpoints (Fig. 4: sp)
  - planner.sp -> lc_model.sp
  - planner.sp -> pid.sp
  # estimator (Fig. 6): LC model <-> energy sampling <-> robot model, {power}
  - lc_model.st -> budget_sampling.st_in
  - budget_sampling.st_out -> robot_model.st
  - robot_model.fb -> budget_sampling.fb_in
  - budget_sampling.fb_out -> lc_model.fb
  # energy budget to the tank (Fig. 4: dH_budget)
  - budget_sampling.dh -> tank.dh_budget
  # loop controller (Fig. 3): control law <-> energy sampling <-> robot, {power}
  - pid.st -> ex_sampling.st_in
  - ex_sampling.st_out -> arm.st
  - arm.fb -> ex_sampling.fb_in
  - ex_sampling.fb_out -> pid.fb
  - ex_sampling.dh -> tank.dh_ex
  # feedback and energy state back to the EaSC (Fig. 4)
  - pid.fb_rbt -> planner.fb_rbt
  - pid.fb_lc -> planner.fb_lc
  - pid.e_kin -> planner.e_kin
  - pid.e_pot -> planner.e_pot
  - tank.e_tank -> planner.e_tank
