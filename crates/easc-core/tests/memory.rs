//! Runs in bounded memory: the streamed summary equals the in-memory one bit for bit and an
//! independent reference; what cannot fit is refused up front; lockstep plans build no preview.

use easc_core::sequence::{BudgetSource, Segment, LAZY_TOTAL_MAX_TICKS, PREVIEW_MAX_BYTES};
use easc_core::{
    simulate, simulate_summary, Error, PaperScenario, ScenarioConfig, Summary, System, TickRecord,
};
use std::time::Instant;

const PAPER: [PaperScenario; 3] = [
    PaperScenario::Ideal,
    PaperScenario::Friction,
    PaperScenario::Adapted,
];

fn bits(s: &Summary) -> Vec<(&'static str, Option<u64>)> {
    s.fields()
        .iter()
        .map(|(k, v)| (*k, v.map(f64::to_bits)))
        .collect()
}

/// The figures recomputed from a trace with plain iterator code, independently of
/// `SummaryBuilder` (same summation order, so equal bit for bit).
fn reference(trace: &[TickRecord<1>], goal: f64, tol: f64) -> [f64; 8] {
    let budget: f64 = trace.iter().fold(0.0, |a, r| a + r.dh_budget);
    let exchanged: f64 = trace.iter().fold(0.0, |a, r| a + r.dh_ex);
    let window: Vec<&TickRecord<1>> = trace.iter().filter(|r| r.in_window).collect();
    let min_w = window
        .iter()
        .map(|r| r.e_tank)
        .fold(f64::INFINITY, f64::min);
    let max_w = window
        .iter()
        .map(|r| r.e_tank)
        .fold(f64::NEG_INFINITY, f64::max);
    let neg = window.iter().filter(|r| r.e_tank < 0.0).count() as f64 / window.len() as f64;
    // goal reached: the first tick of the last run of ticks within tolerance that lasts to the end
    let inside = |r: &TickRecord<1>| (r.x[0] - goal).abs() <= tol;
    let tail = trace.iter().rev().take_while(|r| inside(r)).count();
    let reached = trace[trace.len() - tail].t;
    let last = trace.last().unwrap();
    [
        budget,
        exchanged,
        min_w,
        max_w,
        neg,
        reached,
        last.e_tank,
        (last.x[0] - goal).abs(),
    ]
}

#[test]
fn streamed_summary_equals_in_memory_and_reference_bit_for_bit() {
    for which in PAPER {
        let cfg = ScenarioConfig::paper(which);
        let (trace, in_memory) = simulate(&cfg).unwrap();
        let streamed = simulate_summary(&cfg).unwrap();
        assert_eq!(bits(&streamed), bits(&in_memory), "{which:?}");
        assert_eq!(streamed.ticks, trace.len() as u64);
        let r = reference(&trace, 1.0, cfg.easc.setpoint_computing.goal_tolerance);
        let s = &streamed;
        let got = [
            s.budget_sent,
            s.energy_exchanged,
            s.e_tank_min_window,
            s.e_tank_max_window,
            s.fraction_negative_window,
            s.goal_reached.unwrap(),
            s.e_tank_final,
            s.final_position_error,
        ];
        assert_eq!(
            got.map(f64::to_bits),
            r.map(f64::to_bits),
            "{which:?}: {got:?} vs {r:?}"
        );
    }
}

#[test]
fn lockstep_preview_total_is_lazy_and_equal_to_the_built_preview() {
    for which in [PaperScenario::Ideal, PaperScenario::Friction] {
        let cfg = ScenarioConfig::paper(which);
        let sys = System::new(&cfg).unwrap();
        let lazy = sys.sequence_controller().preview();
        assert!(lazy.is_lazy() && lazy.quanta.is_empty());
        let mut pre = cfg.clone();
        pre.easc.energy_estimator.budget = BudgetSource::Preview;
        let built = System::new(&pre).unwrap();
        let built = built.sequence_controller().preview();
        assert_eq!(built.quanta.len(), 1001);
        assert_eq!(lazy.total().to_bits(), built.total().to_bits());
        assert_eq!(built.total().to_bits(), 1.5127663202424946f64.to_bits()); // summary.json before streaming
    }
}

#[test]
fn a_plan_of_a_trillion_ticks_builds_instantly_with_lockstep_and_is_refused_with_preview() {
    let mut cfg = ScenarioConfig::paper(PaperScenario::Ideal);
    cfg.easc.setpoint_computing.waypoints = vec![Segment {
        goal: [1.0],
        duration: 1e9,
    }]; // 1e12 ticks at 1 ms
    let t0 = Instant::now();
    let sys = System::new(&cfg).unwrap();
    assert!(t0.elapsed().as_secs_f64() < 1.0);
    // longer than the lazy limit: not computed (NaN → null in summary.json), never a hang
    assert!(1e12 > LAZY_TOTAL_MAX_TICKS as f64);
    assert!(sys.sequence_controller().preview().total().is_nan());
    cfg.easc.energy_estimator.budget = BudgetSource::Preview;
    let e = System::new(&cfg).unwrap_err();
    let Error::TooLarge {
        what,
        estimate,
        limit,
        ..
    } = &e
    else {
        panic!("{e:?}")
    };
    assert!(what.contains("1000000000001 ticks"), "{what}");
    assert_eq!(*estimate, 1_000_000_000_001 * 24);
    assert_eq!(*limit, PREVIEW_MAX_BYTES);
    assert!(
        e.to_string()
            .contains(&format!("{PREVIEW_MAX_BYTES} bytes")),
        "{e}"
    );
}

#[test]
fn an_in_memory_trace_that_cannot_fit_is_refused_before_any_tick() {
    let mut cfg = ScenarioConfig::paper(PaperScenario::Ideal);
    cfg.duration = 1e7; // 1e10 ticks: 1.1 TB of trace
    let mut sys = System::new(&cfg).unwrap();
    let e = sys.run().unwrap_err();
    let Error::TooLarge {
        what,
        estimate,
        limit,
        ..
    } = &e
    else {
        panic!("{e:?}")
    };
    assert!(what.contains("10000000001 ticks"), "{what}");
    assert_eq!(
        *estimate,
        10_000_000_001 * std::mem::size_of::<TickRecord<1>>() as u64
    );
    assert!(limit < estimate);
    assert_eq!(sys.ticks(), 0, "refused before any tick");
    // streaming the same system needs no trace: a few ticks run and stop on request
    let mut n = 0;
    sys.run_with(|_| {
        n += 1;
        if n == 10 {
            std::ops::ControlFlow::Break(())
        } else {
            std::ops::ControlFlow::Continue(())
        }
    })
    .unwrap();
    assert_eq!(sys.ticks(), 10);
}
