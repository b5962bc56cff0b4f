//! The two nodes' control paths ([`LoopHost`], [`SequenceHost`]) closed in one process over
//! the wire format, without a network: every message encoded, decoded and passed through the
//! ledger as over Zenoh. With every setpoint delivered before its tick the split run must be
//! the one-process run of the same layers, `System::multi_rate`, bit for bit — every column
//! of every record and the tank's ledger — at every sequence rate; and the loop layer's
//! watchdog and safe behaviour act on the Zenoh host as on any other.

use easc_core::control::ControlLaw;
use easc_core::plant::{Environment, PhysicalSystem};
use easc_core::policy::SafeBehaviour;
use easc_core::sequence::{Estimator, Segment};
use easc_core::{PaperScenario, ScenarioConfig, System, TickRecord};
use easc_wire::{Up, MAX_MESSAGE_LEN};
use easc_zenoh::loop_node::LoopHost;
use easc_zenoh::sequence_node::SequenceHost;
use easc_zenoh::{Keys, LoopOptions};

mod common;
use common::{deliver, tick};
use std::time::Duration;

fn options(divider: u32, watchdog_ms: u64, safe: SafeBehaviour) -> LoopOptions {
    let mut o = LoopOptions::new(Keys::new("easc/test").unwrap());
    o.sequence_divider = divider;
    o.watchdog = Duration::from_millis(watchdog_ms);
    o.safe_behaviour = safe;
    o.exit_on_end = true;
    o.quiet = true;
    o
}

/// The whole protocol in lockstep: `idle` loop ticks before the plan, then bursts, reports
/// and the end of the plan. Returns the sequence's records and the loop host at the end.
fn split_run<const N: usize>(
    cfg: &ScenarioConfig<N>,
    divider: u32,
    idle: usize,
    pipelined: bool,
) -> (Vec<TickRecord<N>>, easc_core::Summary, LoopHost<N>) {
    let lp = LoopHost::new(cfg, &options(divider, 200, SafeBehaviour::Brake), 7).unwrap();
    let sq = SequenceHost::new(cfg, divider, 9, None).unwrap();
    split_hosts(lp, sq, idle, pipelined)
}

/// [`split_run`] of any two hosts (any law, physical system, environment and estimator).
fn split_hosts<const N: usize, M: Estimator<N>, L, P, E>(
    mut lp: LoopHost<N, L, P, E>,
    mut sq: SequenceHost<N, M>,
    idle: usize,
    pipelined: bool,
) -> (Vec<TickRecord<N>>, easc_core::Summary, LoopHost<N, L, P, E>)
where
    L: ControlLaw<N>,
    P: PhysicalSystem<N, Port = L::Port>,
    E: Environment<N>,
{
    let mut buf = [0u8; MAX_MESSAGE_LEN];
    let mut up = tick(&mut lp, &mut buf);
    for _ in 0..idle {
        up = tick(&mut lp, &mut buf);
        assert!(up.idle);
    }
    sq.start(&up);
    while !sq.done() {
        sq.next_burst(sq.loop_tick().unwrap()).unwrap();
        deliver(&sq, &mut lp, &mut buf);
        while !sq.burst_done() {
            let up = tick(&mut lp, &mut buf);
            assert_eq!(
                sq.report(&up, pipelined),
                1,
                "tick {}: one record per report",
                up.tick
            );
        }
    }
    sq.end_message(sq.loop_tick().unwrap()).unwrap();
    deliver(&sq, &mut lp, &mut buf);
    let up = tick(&mut lp, &mut buf);
    assert_eq!(sq.report(&up, false), 1);
    assert!(lp.finished());
    let (trace, summary) = sq.finish();
    (trace, summary, lp)
}

/// Equal to the bit: `f64`'s `Debug` is its shortest exact representation (and tells -0
/// from 0).
fn same_bits<const N: usize>(a: &TickRecord<N>, b: &TickRecord<N>) -> bool {
    format!("{a:?}") == format!("{b:?}")
}

fn check_against_system<const N: usize>(cfg: &ScenarioConfig<N>, divider: u32, idle: usize) {
    check_split(cfg, divider, idle, false)
}

fn check_split<const N: usize>(
    cfg: &ScenarioConfig<N>,
    divider: u32,
    idle: usize,
    pipelined: bool,
) {
    let (trace, summary, lp) = split_run(cfg, divider, idle, pipelined);
    let mut sys = System::multi_rate(cfg, divider).unwrap();
    let reference = sys.run().unwrap();
    assert_eq!(trace.len(), reference.len(), "{} / {divider}", cfg.name);
    for (i, (a, b)) in trace.iter().zip(&reference).enumerate() {
        assert!(
            same_bits(a, b),
            "{} at sequence rate 1/{divider}: record {i} differs\n split {a:?}\n  one  {b:?}",
            cfg.name
        );
    }
    // the same quanta reached the same tank, to the attojoule
    assert_eq!(
        lp.loop_layer().tank().snapshot(),
        sys.loop_layer().tank().snapshot(),
        "{} / {divider}",
        cfg.name
    );
    let rep = lp.report();
    assert_eq!(rep.ledger.accepted, trace.len() as u64 + 1); // + the end of the plan
    assert_eq!(rep.ledger.rejected(), 0);
    assert_eq!(rep.watchdog_trips, 0);
    // the summary is the core's, from the same records and the plant's final state
    let want = sys.summarize(&reference);
    let bits = |s: &easc_core::Summary| s.fields().map(|(n, v)| (n, v.map(f64::to_bits)));
    assert_eq!(bits(&summary), bits(&want), "{} / {divider}", cfg.name);
}

#[test]
fn split_paper_runs_are_the_one_process_runs_bit_for_bit_at_every_sequence_rate() {
    for which in [
        PaperScenario::Ideal,
        PaperScenario::Friction,
        PaperScenario::Adapted,
    ] {
        let cfg = ScenarioConfig::paper(which);
        for divider in [1, 10, 7] {
            check_against_system(&cfg, divider, 25);
        }
    }
}

/// Streaming (`--pipelined`: every report completes the next record, acknowledged or not) in
/// lockstep is the same run.
#[test]
fn streaming_in_lockstep_is_the_same_run() {
    let cfg = ScenarioConfig::paper(PaperScenario::Adapted);
    for divider in [1, 10] {
        check_split(&cfg, divider, 2, true);
    }
}

#[test]
fn split_planar_run_with_a_wall_is_the_one_process_run() {
    let model = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/planar-2dof-wall.yaml");
    let m = easc_model::load_path(&model).unwrap();
    let easc_core::AnyScenario::D2(mut cfg) = m.scenario else {
        panic!("planar-2dof-wall is 2-DOF")
    };
    cfg.duration = 1.5;
    assert!(cfg.environment.is_some(), "the example has its wall");
    for divider in [1, 4] {
        check_against_system(&cfg, divider, 3);
    }
}

/// Silence after a burst: the watchdog counts the loop's ticks from the last setpoint's tick
/// (a burst's queued setpoints feed it), then latches the configured safe behaviour; budget
/// arriving while it is active is discarded, never booked; a new session after the takeover
/// time resumes the loop layer and is booked again — every attojoule accounted.
#[test]
fn watchdog_latches_the_safe_behaviour_and_a_new_session_resumes() {
    let mut cfg = ScenarioConfig::paper(PaperScenario::Ideal);
    cfg.duration = 2.0;
    cfg.easc.setpoint_computing.waypoints = vec![Segment {
        goal: [1.0],
        duration: 2.0,
    }];
    for safe in [SafeBehaviour::Brake, SafeBehaviour::HoldPosition] {
        let divider = 10;
        // 20 ms watchdog at 1 ms: trips on the 21st tick after the last setpoint's tick
        let mut lp = LoopHost::new(&cfg, &options(divider, 20, safe), 7).unwrap();
        let mut sq = SequenceHost::new(&cfg, divider, 9, None).unwrap();
        let mut buf = [0u8; MAX_MESSAGE_LEN];
        let up = tick(&mut lp, &mut buf);
        sq.start(&up);
        for _ in 0..50 {
            sq.next_burst(sq.loop_tick().unwrap()).unwrap();
            deliver(&sq, &mut lp, &mut buf);
            while !sq.burst_done() {
                let up = tick(&mut lp, &mut buf);
                sq.report(&up, false);
            }
        }
        let last = sq.messages().last().unwrap().tick;
        let moving = lp.physical_system().velocity().0[0];
        assert!(moving > 0.1, "{safe}: the robot moves ({moving} m/s)");
        let mut tripped_at = None;
        let mut x_trip = 0.0;
        for _ in 0..600 {
            let up = tick(&mut lp, &mut buf);
            if up.watchdog && tripped_at.is_none() {
                tripped_at = Some(up.tick);
                x_trip = up.position[0];
            }
        }
        assert_eq!(tripped_at, Some(last + 21), "{safe}");
        let rep = lp.report();
        assert_eq!(rep.watchdog_trips, 1);
        assert_eq!(
            rep.watchdog_ticks,
            lp.next_tick() - last - 21,
            "{safe}: every tick since the trip is a safe tick"
        );
        let x = lp.physical_system().position().0[0];
        let v = lp.physical_system().velocity().0[0];
        match safe {
            // damped to rest: the cart has stopped within the braking distance
            SafeBehaviour::Brake => assert!(v.abs() < 1e-6, "brake: v = {v}"),
            // held where the trip found it
            SafeBehaviour::HoldPosition => {
                assert!((x - x_trip).abs() < 0.1, "hold: {x} vs {x_trip}");
                assert!(v.abs() < 1e-2, "hold: v = {v}")
            }
        }
        // a restarted sequence (a new session, after the takeover time of silence): the
        // layer follows it again, and its budget is booked
        let tank_before = lp.loop_layer().tank().snapshot();
        let mut sq2 = SequenceHost::new(&cfg, divider, 10, None).unwrap();
        let up = tick(&mut lp, &mut buf);
        sq2.start(&up);
        sq2.next_burst(sq2.loop_tick().unwrap()).unwrap();
        deliver(&sq2, &mut lp, &mut buf);
        let mut booked = 0;
        while !sq2.burst_done() {
            let up = tick(&mut lp, &mut buf);
            assert!(!up.watchdog, "{safe}: resumed");
            sq2.report(&up, false);
            booked += 1;
        }
        assert_eq!(booked, divider);
        let tank = lp.loop_layer().tank().snapshot();
        assert_eq!(
            tank.credited_aj - tank_before.credited_aj,
            sq2.sender().net_aj(),
            "{safe}: the new session's budget is booked exactly"
        );
        // the account: the ledger credited = booked into the tank + discarded in the safe
        // behaviour (+ nothing still pending)
        let c = lp.loop_layer().counters();
        assert_eq!(lp.loop_layer().pending_aj(), 0);
        assert_eq!(
            lp.ledger().stats().lifetime_credit_aj - lp.ledger().stats().lifetime_debit_aj,
            lp.loop_layer().tank().credited_attojoules() + c.discarded_aj,
            "{safe}"
        );
        assert_eq!(lp.report().watchdog_trips, 1);
    }
}

/// Setpoints of a burst that arrive after their tick (a delayed link) are offered at once, in
/// order; their budgets are all booked, none twice.
#[test]
fn late_setpoints_are_booked_once_in_order() {
    let cfg = ScenarioConfig::paper(PaperScenario::Friction);
    let divider = 5;
    let mut lp = LoopHost::new(&cfg, &options(divider, 200, SafeBehaviour::Brake), 7).unwrap();
    let mut sq = SequenceHost::new(&cfg, divider, 9, None).unwrap();
    let mut buf = [0u8; MAX_MESSAGE_LEN];
    let up = tick(&mut lp, &mut buf);
    sq.start(&up);
    let mut late = 0;
    for b in 0..100 {
        sq.next_burst(sq.loop_tick().unwrap()).unwrap();
        if b % 3 == 1 {
            // two ticks pass before the burst arrives
            for _ in 0..2 {
                let up = tick(&mut lp, &mut buf);
                late += usize::from(sq.report(&up, false) == 0);
            }
        }
        deliver(&sq, &mut lp, &mut buf);
        while !sq.burst_done() {
            let up = tick(&mut lp, &mut buf);
            sq.report(&up, false);
        }
    }
    assert!(late > 0);
    let tick_left = lp.next_tick();
    let up = tick(&mut lp, &mut buf);
    assert_eq!(up.tick, tick_left);
    let c = lp.loop_layer().counters();
    assert_eq!(c.discarded_aj, 0);
    assert_eq!(
        lp.loop_layer().tank().credited_attojoules(),
        sq.sender().net_aj()
    );
    assert_eq!(
        lp.loop_layer().tank().snapshot().credited_aj,
        sq.sender().net_aj()
    );
    assert!(c.starved > 0, "the late ticks ran on the held setpoint");
}

// ---- other plant kinds and the other causality, through the same two hosts -------------

mod kinds {
    use super::*;
    use easc_core::layers::{LoopLayer, SequenceLayer};
    use easc_core::plant::FreeSpace;
    use easc_core::sequence::EnergyEstimator;
    use easc_wire::PortKind;

    use common::{layers, pid, spring, velocity_law, velocity_source, K, MASS, T, TICKS};

    /// The split run of these layers equals `System::from_layers` of the same layers bit for
    /// bit (every record, the summary, the tank to the attojoule); returns the split trace and
    /// the loop host.
    fn split_equals_system<L, P>(
        make: impl Fn() -> (
            SequenceLayer<1, EnergyEstimator<1, L, P, FreeSpace>>,
            LoopLayer<L, 1>,
            P,
        ),
        divider: u32,
        port: PortKind,
    ) -> (Vec<TickRecord<1>>, LoopHost<1, L, P, FreeSpace>)
    where
        L: ControlLaw<1> + Sync,
        P: PhysicalSystem<1, Port = L::Port> + Sync,
    {
        let (sequence, lc, plant) = make();
        let mut sys = System::from_layers(sequence, lc, plant, FreeSpace, TICKS, 0.01).unwrap();
        let reference = sys.run().unwrap();
        let (sequence, lc, plant) = make();
        let opt = options(divider, 200, SafeBehaviour::Brake);
        let lp = LoopHost::from_parts(lc, plant, FreeSpace, &opt, 7).unwrap();
        let sq = SequenceHost::from_layer(sequence, port, T, TICKS, 0.01, 9).unwrap();
        assert_eq!(sq.port(), port);
        let (trace, summary, lp) = split_hosts(lp, sq, 5, false);
        assert_eq!(trace.len(), reference.len());
        for (i, (a, b)) in trace.iter().zip(&reference).enumerate() {
            assert!(
                same_bits(a, b),
                "1/{divider}: record {i}\n split {a:?}\n  one  {b:?}"
            );
        }
        assert_eq!(
            lp.loop_layer().tank().snapshot(),
            sys.loop_layer().tank().snapshot()
        );
        let want = sys.summarize(&reference);
        let bits = |s: &easc_core::Summary| s.fields().map(|(n, v)| (n, v.map(f64::to_bits)));
        assert_eq!(bits(&summary), bits(&want), "1/{divider}");
        let rep = lp.report();
        assert_eq!(rep.ledger.rejected(), 0);
        assert_eq!(rep.watchdog_trips, 0);
        (trace, lp)
    }

    #[test]
    fn a_velocity_source_over_the_wire_is_the_one_process_run_and_balances_its_energy() {
        for (real_b, divider) in [(1.0, 1), (3.0, 10), (0.5, 7)] {
            let make = || layers(velocity_law, velocity_source, real_b, 1.0, divider);
            let (trace, lp) = split_equals_system(make, divider, PortKind::VelocityMomentum);
            // Σ ΔH_ex = ΔE_kin + friction b v² T + the jump losses ½ m Δv² of an ideal
            // velocity drive, in closed form from the velocities it was commanded (the
            // steering column; record k's ΔH_ex samples interval k−1)
            let exchanged: f64 = trace.iter().map(|r| r.dh_ex).sum();
            let (mut friction, mut jumps, mut v_before) = (0.0, 0.0, 0.0);
            for r in &trace[..trace.len() - 1] {
                let v = r.f[0];
                friction += real_b * v * v * T;
                jumps += 0.5 * MASS * (v - v_before) * (v - v_before);
                v_before = v;
            }
            let ke = 0.5 * MASS * v_before * v_before;
            let balance = exchanged - ke - friction - jumps;
            assert!(
                balance.abs() < 1e-9,
                "b {real_b}: {exchanged} = {ke} + {friction} + {jumps}?"
            );
            assert!(friction > 0.5 * real_b * 0.64, "{friction}");
            // the robot got there, and the loop's robot is the one that did the work
            let x = PhysicalSystem::position(lp.physical_system()).0[0];
            assert!((x - 0.8).abs() < 2e-3, "{x}");
            assert_eq!(lp.report().position, vec![x]);
        }
    }

    #[test]
    fn a_spring_plant_over_the_wire_is_the_one_process_run_and_stores_what_it_is_given() {
        for (b, divider) in [(0.0, 1), (2.0, 10)] {
            let make = || layers(pid, spring, b, b, divider);
            let (trace, lp) = split_equals_system(make, divider, PortKind::ForcePosition);
            // Σ ΔH_ex over intervals 0..n−1 = ΔE_kin + ΔE_spring + ∫ b v² dt (the plant's
            // exact zero-order hold: without friction to rounding; with it, the dissipation
            // by the trapezoid rule on the recorded velocities, good to O(T²))
            let stored =
                |r: &TickRecord<1>| 0.5 * MASS * r.v[0] * r.v[0] + 0.5 * K * r.x[0] * r.x[0];
            let (first, last) = (&trace[0], trace.last().unwrap());
            let exchanged: f64 = trace.iter().map(|r| r.dh_ex).sum();
            let mut dissipated = 0.0;
            for w in trace.windows(2) {
                dissipated += b * 0.5 * (w[0].v[0].powi(2) + w[1].v[0].powi(2)) * T;
            }
            let de = stored(last) - stored(first);
            assert!(de > 0.5 * 0.5 * K * 0.64, "{de}");
            let balance = exchanged - de - dissipated;
            let tol = if b == 0.0 { 1e-9 } else { 1e-3 * dissipated };
            assert!(
                balance.abs() < tol,
                "b {b}: {exchanged} = {de} + {dissipated}? ({balance})"
            );
            assert!(lp.physical_system().potential_energy() > 0.0);
        }
    }

    #[test]
    fn nodes_of_the_two_causalities_refuse_each_other() {
        // a velocity/momentum loop host and the paper's (force/position) sequence host
        let (_, lc, plant) = layers(velocity_law, velocity_source, 1.0, 1.0, 1);
        let opt = options(1, 200, SafeBehaviour::Brake);
        let mut lp = LoopHost::from_parts(lc, plant, FreeSpace, &opt, 7).unwrap();
        let cfg = ScenarioConfig::paper(PaperScenario::Ideal);
        let mut sq = SequenceHost::new(&cfg, 1, 9, None).unwrap();
        let mut buf = [0u8; MAX_MESSAGE_LEN];
        let n = lp.tick(&mut buf).unwrap();
        let up = Up::<1>::decode(&buf[..n]).unwrap();
        assert_eq!(up.port, PortKind::VelocityMomentum);
        let mut mine = Up::<1>::default();
        let e = mine.decode_on(&buf[..n], sq.port()).unwrap_err();
        assert_eq!(e.kind(), "port_mismatch", "{e}");
        sq.start(&up);
        sq.next_burst(0).unwrap();
        let tank = lp.loop_layer().tank().snapshot();
        for d in sq.messages() {
            let n = d.encode(&mut buf).unwrap();
            assert!(
                !lp.accept(&buf[..n]),
                "a force/position setpoint was accepted"
            );
        }
        // nothing was credited, the tank is untouched and the refusals are counted
        let rep = lp.report();
        assert_eq!(rep.decode_rejected, 1);
        assert_eq!(rep.ledger.accepted, 0);
        assert_eq!(lp.loop_layer().tank().snapshot(), tank);
    }
}
