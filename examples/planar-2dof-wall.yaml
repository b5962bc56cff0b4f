# yaml-language-server: $schema=../schema/easc-model.schema.json
# A 2-DOF planar base (x, y) through two waypoints with minimum-jerk segments, near a wall
# at x = 0.8 m that both the plant and the estimator's environment model know about.
# Shows: vectors per DOF, an environment model (Fig. 5, optional), explicit port
# declarations, a per-component frame, and the runtime/deployment sections.
easc: 1
name: planar-wall
description: 2-DOF base, two waypoints, wall contact
dimension: 2
causality: force_position
frame: odom
rates: { loop: 1 ms, sequence: 1 ms }
duration: 6 s

components:
  easc:
    kind: easc
    contains:
      planner:
        kind: setpoint_computing
        params:
          start: [0 m, 0 m]
          waypoints:
            - { goal: [50 cm, 20 cm], duration: 1 s }
            - { goal: [0.7 m, 0.4 m], duration: 1.5 s }
          profile: minimum_jerk
          goal_tolerance: 5 mm
          adaptation: { policy: tank_servo, band: 20 mJ }
      estimator:
        kind: energy_estimator
        params: { budget: preview }
        contains:
          lc_model:
            kind: lc_model
            params: { kp: [400 N/m, 300 N/m], ki: 1000 N/(m*s), kd: 40 N*s/m }
          robot_model:
            kind: robot_model
            params: { mass: [2 kg, 2 kg], damping: 2 N*s/m }
          wall_model:
            kind: environment_model
            params: { position: [0.8 m, 10 m], stiffness: 5000 N/m, damping: 10 N*s/m }
          budget_sampling: { kind: energy_sampling }
  lc:
    kind: loop_controller
    params: { kinetic_mass: 2 kg }
    contains:
      pid:
        kind: control_law
        params:
          kp: [400 N/m, 300 N/m]
          ki: 1000 N/(m*s)
          kd: 40 N*s/m
          force_limit: 80 N
        # explicit declarations restate the metamodel's ports (and may set the frame)
        ports:
          st: { direction: out, quantity: force, dimension: 2, frame: odom }
          fb: { direction: in, quantity: position, dimension: 2, frame: odom }
      observer:
        kind: energy_observer
        contains:
          ex_sampling: { kind: energy_sampling }
          tank: { kind: energy_tank, params: { initial: 10 mJ } }
  base:
    kind: plant
    params: { mass: [2 kg, 2 kg], damping: [2 N*s/m, 2 N*s/m] }
  wall:
    kind: environment
    params: { position: [0.8 m, 10 m], stiffness: 5000 N/m, damping: 10 N*s/m }

connections:
  - planner.sp -> lc_model.sp
  - planner.sp -> pid.sp
  - lc_model.st -> budget_sampling.st_in
  - budget_sampling.st_out -> robot_model.st
  - robot_model.fb -> budget_sampling.fb_in
  - budget_sampling.fb_out -> lc_model.fb
  - wall_model.f -> robot_model.f_env
  - robot_model.x_env -> wall_model.x
  - budget_sampling.dh -> tank.dh_budget
  - pid.st -> ex_sampling.st_in
  - ex_sampling.st_out -> base.st
  - base.fb -> ex_sampling.fb_in
  - ex_sampling.fb_out -> pid.fb
  - ex_sampling.dh -> tank.dh_ex
  - wall.f -> base.f_env
  - base.x_env -> wall.x
  - pid.fb_rbt -> planner.fb_rbt
  - pid.fb_lc -> planner.fb_lc
  - pid.e_kin -> planner.e_kin
  - pid.e_pot -> planner.e_pot
  - tank.e_tank -> planner.e_tank

runtime:
  watchdog: 5 ms
  deadline_miss: safe_stop
  realtime: { enabled: true, priority: 80, cpu: 1, lock_memory: true }

deployment:
  key_prefix: easc/base1
  endpoints: [tcp/127.0.0.1:7447]
  config: zenoh.json5
  limits: { max_force: 80 N, max_budget_per_tick: 50 mJ }
