//! The two nodes' control paths ([`LoopHost`], [`SequenceHost`]) closed in one process over
//! the wire format, without a network: every message encoded, decoded and passed through the
//! ledger as over Zenoh. With every setpoint delivered before its tick the split run must be
//! the one-process run of the same layers, `System::multi_rate`, bit for bit — every column
//! of every record and the tank's ledger — at every sequence rate; and the loop layer's
//! watchdog and safe behaviour act on the Zenoh host as on any other.

use easc_core::policy::SafeBehaviour;
use easc_core::sequence::Segment;
use easc_core::{PaperScenario, ScenarioConfig, System, TickRecord};
use easc_wire::{Up, MAX_MESSAGE_LEN};
use easc_zenoh::loop_node::LoopHost;
use easc_zenoh::sequence_node::SequenceHost;
use easc_zenoh::{Keys, LoopOptions};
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

/// One loop tick: its state report, decoded as the sequence node decodes it.
fn tick<const N: usize>(lp: &mut LoopHost<N>, buf: &mut [u8; MAX_MESSAGE_LEN]) -> Up<N> {
    let n = lp.tick(buf).unwrap();
    Up::<N>::decode(&buf[..n]).unwrap()
}

/// Send the current burst (or end message) of `sq` to `lp`, as the network would.
fn deliver<const N: usize>(
    sq: &SequenceHost<N>,
    lp: &mut LoopHost<N>,
    buf: &mut [u8; MAX_MESSAGE_LEN],
) {
    for d in sq.messages() {
        let n = d.encode(buf).unwrap();
        assert!(lp.accept(&buf[..n]), "message {} refused", d.seq);
    }
}

/// The whole protocol in lockstep: `idle` loop ticks before the plan, then bursts, reports
/// and the end of the plan. Returns the sequence's records and the loop host at the end.
fn split_run<const N: usize>(
    cfg: &ScenarioConfig<N>,
    divider: u32,
    idle: usize,
    pipelined: bool,
) -> (Vec<TickRecord<N>>, easc_core::Summary, LoopHost<N>) {
    let mut lp = LoopHost::new(cfg, &options(divider, 200, SafeBehaviour::Brake), 7).unwrap();
    let mut sq = SequenceHost::new(cfg, divider, 9, None).unwrap();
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
