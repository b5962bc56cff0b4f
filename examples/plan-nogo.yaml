# yaml-language-server: $schema=../schema/easc-model.schema.json
# `easc plan` example (docs/plan.md): the same cart and limits as plan-go.yaml, but the way
# back is driven in 0.5 s: the peak kinetic energy of the return leg (segment 1) exceeds the
# `hand` limit, so the plan is refused (exit 1). The limits are ILLUSTRATIVE (docs/plan.md).
easc: 1
name: plan-nogo
dimension: 1
causality: force_position
rates: { loop: 1 ms, sequence: 1 ms }
duration: 3 s

safety:
  moving_mass: 1 kg
  body_regions: { hand: 1.0 J, upper_arm: 1.5 J }
  battery: 10 J
  max_power: 100 W

components:
  easc:
    kind: easc
    contains:
      planner:
        kind: setpoint_computing
        params:
          start: 0 m
          waypoints: [{ goal: 1 m, duration: 1 s }, { goal: 0 m, duration: 0.5 s }]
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
            params: { mass: 1 kg, damping: 1 N*s/m }
          budget_sampling: { kind: energy_sampling }
  lc:
    kind: loop_controller
    params: { kinetic_mass: 1 kg }
    contains:
      pid:
        kind: control_law
        params: { kp: 400 N/m, ki: 1000 N/(m*s), kd: 40 N*s/m }
      observer:
        kind: energy_observer
        contains:
          ex_sampling: { kind: energy_sampling }
          tank:
            kind: energy_tank
            params: { initial: 0 J }
  cart:
    kind: plant
    params: { mass: 1 kg, damping: 1 N*s/m }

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
  - ex_sampling.st_out -> cart.st
  - cart.fb -> ex_sampling.fb_in
  - ex_sampling.fb_out -> pid.fb
  - ex_sampling.dh -> tank.dh_ex
  # feedback and energy state back to the EaSC (Fig. 4)
  - pid.fb_rbt -> planner.fb_rbt
  - pid.fb_lc -> planner.fb_lc
  - pid.e_kin -> planner.e_kin
  - pid.e_pot -> planner.e_pot
  - tank.e_tank -> planner.e_tank
