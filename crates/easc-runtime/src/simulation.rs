//! The non-real-time path: record a plain simulation run ([`easc_core::System`]) to MCAP, with
//! the same topics and schemas as a real-time run (timing fields are zero, `mode` is
//! `simulation`, log times are simulated time since the UNIX epoch 0).

use crate::error::Result;
use crate::record::{stats_json, LoopRecord, McapSink, RunCounters, RunInfo};
use crate::stats::LayerStats;
use easc_core::{ScenarioConfig, Summary, System, TickRecord};
use std::path::Path;

/// Simulate `cfg` and write every tick to `path`. Returns the trace, its summary (as
/// [`easc_core::simulate`] computes it) and the number of MCAP messages written.
///
/// The recording carries no setpoint velocity and no plan time (`System` does not expose them);
/// those fields are 0.
pub fn record_simulation<const N: usize>(
    cfg: &ScenarioConfig<N>,
    path: &Path,
) -> Result<(Vec<TickRecord<N>>, Summary, u64)> {
    record_simulation_multi_rate(cfg, 1, path)
}

/// [`record_simulation`] of a multi-rate [`System`] whose sequence layer runs every `divider`
/// loop ticks ([`System::multi_rate`]).
pub fn record_simulation_multi_rate<const N: usize>(
    cfg: &ScenarioConfig<N>,
    divider: u32,
    path: &Path,
) -> Result<(Vec<TickRecord<N>>, Summary, u64)> {
    let mut sys = System::multi_rate(cfg, divider)?;
    let period = sys.period();
    let info = RunInfo {
        scenario: cfg.name.clone(),
        dof: N,
        mode: "simulation",
        loop_period: period,
        divider,
        tank_initial: cfg.tank_initial,
        initial_feedback: sys.position().0.to_vec(),
        hardware: "easc_core::System (simulated plant)".into(),
        start_unix_ns: 0,
        settings: serde_json::Value::Null,
    };
    let mut sink = McapSink::<N>::create(path, &info)?;
    let n = (sys.total_ticks() - sys.ticks()) as usize;
    let mut trace = vec![TickRecord::<N>::default(); n];
    let mut counters = RunCounters::default();
    for (k, rec) in trace.iter_mut().enumerate() {
        sys.step(rec)?;
        let t_ns = (rec.t * 1e9).round() as u64;
        counters.budget_sent += rec.dh_budget;
        counters.budget_credited += rec.dh_budget;
        sink.write_loop(&LoopRecord {
            tick: k as u64,
            t: rec.t,
            feedback_stamp_ns: t_ns,
            steering_stamp_ns: t_ns,
            feedback: rec.x,
            steering: rec.f,
            setpoint: rec.sp,
            setpoint_velocity: [0.0; N],
            x_model: rec.x_model,
            rate: rec.rate,
            tau: 0.0,
            in_window: rec.in_window,
            fresh: true,
            dh_budget: rec.dh_budget,
            dh_ex: rec.dh_ex,
            e_tank: rec.e_tank,
            e_kin: rec.e_kin,
            e_pot: rec.e_pot,
            ..LoopRecord::default()
        })?;
    }
    let summary = sys.summarize(&trace);
    let end = (n as f64 * period * 1e9) as u64;
    // no timing in a simulation; the loop's tick count makes the recording checkably complete
    let loop_stats = LayerStats {
        ticks_run: n as u64,
        ..LayerStats::default()
    };
    let stats = stats_json(
        &loop_stats,
        &LayerStats::default(),
        &counters,
        serde_json::json!({"e_tank_final_J": summary.e_tank_final}),
    );
    let written = sink.finish(&stats, end, &[("ended", "completed".to_string())])?;
    Ok((trace, summary, written))
}
