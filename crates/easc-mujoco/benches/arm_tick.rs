//! The controller's own work per 7-DOF tick against the two MuJoCo steps it drives, side by side.
//!
//! Run: `eval "$(bash scripts/setup-mujoco.sh)"; cargo bench -p easc-mujoco --features mujoco --bench arm_tick`
//! (or `bash bench/arm_tick.sh`, which also prints the ratio).
//!
//! - `arm_tick/full_system_tick`: one `System::step` of the Panda stack (ideal move, lockstep):
//!   EaSC (setpoint + estimator: its PD model with gravity compensation and one MuJoCo step of
//!   the nominal arm) + loop layer (PD law with gravity compensation, observer, tank) + one
//!   MuJoCo step of the physical system.
//! - `arm_tick/two_mujoco_steps`: the two MuJoCo steps alone (physical system + robot model).
//! - `arm_tick/gravity_pd_steer`: one steer of the law (g(q) from its rigid-body tree); the
//!   tick runs two (the loop controller's and the estimator's model of it).
//!
//! The controller's own work is `full_system_tick − two_mujoco_steps`.
use criterion::{criterion_group, criterion_main, Criterion};
use easc_core::control::ControlLaw;
use easc_core::plant::PhysicalSystem;
use easc_core::{Force, Position, TickRecord};
use easc_mujoco::stack::JointMove;
use easc_mujoco::Reality;
use std::hint::black_box;

fn arm_tick(c: &mut Criterion) {
    let mut g = c.benchmark_group("arm_tick");
    // a plan long enough for any number of iterations (the move, then holding the goal)
    let mv = JointMove {
        settle: 1e5,
        ..JointMove::panda(Reality::nominal())
    };
    let mut sys = mv.system().unwrap();
    let mut rec = TickRecord::default();
    // start in the moving part of the plan
    for _ in 0..500 {
        sys.step(&mut rec).unwrap();
    }
    g.bench_function("full_system_tick", |b| {
        b.iter(|| {
            sys.step(&mut rec).unwrap();
            black_box(&rec);
        })
    });

    let mut plant = mv.physical_system().unwrap();
    let mut model = mv.robot_model().unwrap();
    let mut law = mv.law().unwrap();
    let hold = law.steer(&Position(mv.start), &plant.feedback());
    g.bench_function("two_mujoco_steps", |b| {
        b.iter(|| {
            plant.advance(black_box(&hold), &[0.0; 7]);
            model.advance(black_box(&hold), &[0.0; 7]);
        })
    });

    let q = Position(mv.start);
    let sp = Position(mv.goal);
    g.bench_function("gravity_pd_steer", |b| {
        b.iter(|| -> Force<7> { law.steer(black_box(&sp), black_box(&q)) })
    });
    g.finish();
}

criterion_group!(benches, arm_tick);
criterion_main!(benches);
