//! Cost of one full tick of the paper's use case, and batch throughput.
//!
//! Run: `cargo bench -p easc-core --bench tick`
//!
//! - `tick/full_1dof`: one `System::step` = EaSC (planner + lockstep estimator) + loop
//!   controller (PID + energy observer + tank) + exact-ZOH plant.
//! - `tick/full_1dof_any_plant`: `full_1dof` with the plant behind the run-time plant enum
//!   (`AnyPlant::MassDamper`, what a plant kind chosen by the model language steps), to
//!   compare with `full_1dof` (`cargo bench -p easc-core --bench tick -- 'tick/full_1dof($|_any)'`).
//! - `tick/full_3dof`: the same structure with 3 DOF.
//! - `batch/10000_scenarios`: 10,000 friction variants of the ideal scenario × 3,001 ticks,
//!   single thread (throughput in scenario-ticks per second = elements/s).
use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use easc_core::batch::Batch;
use easc_core::control::PidGains;
use easc_core::plant::{AnyPlant, MassDamperParams};
use easc_core::sequence::Segment;
use easc_core::system::Components;
use easc_core::{PaperScenario, ScenarioConfig, System, TickRecord};
use std::hint::black_box;

fn three_dof() -> ScenarioConfig<3> {
    let p = ScenarioConfig::paper(PaperScenario::Friction);
    let mut c = ScenarioConfig::<3>::broadcast(&p);
    c.name = "3dof".into();
    c.duration = 1e6;
    c.plant = MassDamperParams::new([1.0, 2.0, 0.5], [3.0, 1.0, 2.0]).into();
    c.easc.energy_estimator.robot_model =
        MassDamperParams::new([1.0, 2.0, 0.5], [1.0, 1.0, 1.0]).into();
    c.easc.energy_estimator.lc_model = PidGains::uniform(400.0, 1000.0, 40.0);
    c.loop_controller.control_law = PidGains::uniform(400.0, 1000.0, 40.0);
    c.loop_controller.kinetic_mass = [1.0, 2.0, 0.5];
    c.easc.setpoint_computing.waypoints = vec![Segment {
        goal: [1.0, -0.5, 0.25],
        duration: 1.0,
    }];
    c
}

fn tick(c: &mut Criterion) {
    let mut g = c.benchmark_group("tick");
    let mut cfg = ScenarioConfig::paper(PaperScenario::Friction);
    cfg.duration = 1e6; // never run out of ticks during measurement
    let mut sys = System::new(&cfg).unwrap();
    let mut rec = TickRecord::default();
    // Warm up past the trajectory so every branch (in and after window) is measured over time.
    g.bench_function("full_1dof", |b| {
        b.iter(|| {
            sys.step(black_box(&mut rec)).unwrap();
        })
    });
    // the same system with its plant behind the run-time enum (built as System::new builds it)
    let c = Components::new(&cfg).unwrap();
    let sequence = c.sequence_layer(&cfg, 1).unwrap();
    let mut any = System::from_layers(
        sequence,
        c.lc,
        AnyPlant::MassDamper(c.plant),
        cfg.environment,
        c.ticks as u64 + 1,
        cfg.easc.setpoint_computing.goal_tolerance,
    )
    .unwrap();
    g.bench_function("full_1dof_any_plant", |b| {
        b.iter(|| {
            any.step(black_box(&mut rec)).unwrap();
        })
    });
    let mut cfg = ScenarioConfig::paper(PaperScenario::Adapted);
    cfg.duration = 1e6;
    let mut sys = System::new(&cfg).unwrap();
    g.bench_function("full_1dof_adapted_preview", |b| {
        b.iter(|| sys.step(black_box(&mut rec)).unwrap())
    });
    let mut sys3 = System::new(&three_dof()).unwrap();
    let mut rec3 = TickRecord::default();
    g.bench_function("full_3dof", |b| {
        b.iter(|| sys3.step(black_box(&mut rec3)).unwrap())
    });
    g.finish();
}

fn batch(c: &mut Criterion) {
    let mut g = c.benchmark_group("batch");
    g.sample_size(10);
    let cfgs: Vec<_> = (0..10_000)
        .map(|i| {
            let mut c = ScenarioConfig::paper(PaperScenario::Ideal);
            *c.plant.damping_mut() = [0.5 + 4.5 * i as f64 / 9_999.0];
            c
        })
        .collect();
    let batch = Batch::new(&cfgs).unwrap();
    g.throughput(Throughput::Elements(batch.len() as u64 * batch.ticks()));
    g.bench_function("10000_scenarios", |b| {
        b.iter_batched_ref(
            || batch.clone(),
            |bt| {
                black_box(bt.run());
            },
            BatchSize::LargeInput,
        )
    });
    g.finish();
}

criterion_group!(benches, tick, batch);
criterion_main!(benches);
