//! The non-real-time path: record a plain simulation run ([`easc_core::System`]) to MCAP, with
//! the same topics and schemas as a real-time run (timing fields are zero, `mode` is
//! `simulation`, log times are simulated time since the UNIX epoch 0).

use crate::error::Result;
use crate::executor::Interruption;
use crate::record::{stats_json, LoopRecord, McapSink, RunCounters, RunInfo};
use crate::stats::LayerStats;
use easc_core::control::ControlLaw;
use easc_core::plant::{Environment, PhysicalSystem};
use easc_core::ports::Causality;
use easc_core::sequence::Estimator;
use easc_core::{ScenarioConfig, Summary, System, TickRecord};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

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
/// loop ticks ([`System::multi_rate`]). The trace is reserved up front, fallibly: a run whose
/// trace would not fit in memory is refused before any tick with the estimate and the limit.
pub fn record_simulation_multi_rate<const N: usize>(
    cfg: &ScenarioConfig<N>,
    divider: u32,
    path: &Path,
) -> Result<(Vec<TickRecord<N>>, Summary, u64)> {
    // the configuration's own stack (any plant type and causality)
    easc_core::with_stack!(cfg, S => {
        let sys = easc_core::stack::system::<N, S>(cfg, divider)?;
        let n = sys.total_ticks() - sys.ticks();
        let mut trace = easc_core::memory::try_vec(n, || {
            format!("the in-memory trace of a recorded simulation of {n} ticks ({N} DOF)")
        })?;
        let run = stream_simulation(sys, cfg, divider, path, &AtomicUsize::new(0), |r| {
            trace.push(*r)
        })?;
        Ok((trace, run.summary, run.messages))
    })
}

/// How a streamed, recorded simulation ended.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedRun {
    /// The run's summary (of the ticks run).
    pub summary: Summary,
    /// MCAP messages written.
    pub messages: u64,
    /// Ticks run.
    pub ticks: u64,
    /// Set if a signal stopped the run before its end (`unix_ns` is 0: simulated time).
    pub interrupted: Option<Interruption>,
}

/// Simulate `cfg` (sequence layer every `divider` loop ticks) and stream every tick to `path`
/// in constant memory: nothing is kept. `stop` holds the number of a signal that asks the run
/// to stop (0: none); it is read every 4096 ticks, and an interrupted run still finalizes its
/// recording (statistics, footer) and says so (`ended` metadata, `interrupted` in the stats).
pub fn record_simulation_streamed<const N: usize>(
    cfg: &ScenarioConfig<N>,
    divider: u32,
    path: &Path,
    stop: &AtomicUsize,
) -> Result<RecordedRun> {
    easc_core::with_stack!(cfg, S => {
        let sys = easc_core::stack::system::<N, S>(cfg, divider)?;
        stream_simulation(sys, cfg, divider, path, stop, |_| {})
    })
}

fn stream_simulation<const N: usize, L, P, E, M>(
    mut sys: System<N, L, P, E, M>,
    cfg: &ScenarioConfig<N>,
    divider: u32,
    path: &Path,
    stop: &AtomicUsize,
    mut keep: impl FnMut(&TickRecord<N>),
) -> Result<RecordedRun>
where
    L: ControlLaw<N>,
    P: PhysicalSystem<N, Port = L::Port>,
    E: Environment<N> + Clone + std::fmt::Debug,
    M: Estimator<N>,
{
    let period = sys.period();
    let info = RunInfo {
        scenario: cfg.name.clone(),
        dof: N,
        mode: "simulation",
        loop_period: period,
        divider,
        tank_initial: cfg.loop_controller.energy_tank.initial,
        // the port's feedback (position, or momentum on a velocity/momentum port), as the
        // real-time executor records it: the replay samples ΔH_ex = St·ΔFb from these
        initial_feedback: <L::Port as Causality<N>>::feedback(
            sys.loop_layer().observer().sampler.previous_feedback(),
        )
        .to_vec(),
        hardware: "easc_core::System (simulated plant)".into(),
        start_unix_ns: 0,
        // which optional blocks the loop layer had: `timeseries.csv` has their columns
        settings: serde_json::json!({"loop_blocks": {
            "passivity": cfg.loop_controller.passivity.enabled,
            "battery": cfg.loop_controller.battery.enabled,
        }}),
    };
    let mut sink = McapSink::<N>::create(path, &info)?;
    let mut counters = RunCounters::default();
    let mut builder = sys.summary_builder();
    let mut rec = TickRecord::<N>::default();
    let (mut down, mut up) = (
        easc_core::layers::Down::<N>::default(),
        easc_core::layers::Up::<N>::default(),
    );
    let mut k = 0u64;
    let mut interrupted = None;
    let mut detections = 0;
    while sys.ticks() < sys.total_ticks() {
        if k % 4096 == 0 {
            let signal = stop.load(Ordering::Relaxed);
            if signal != 0 {
                interrupted = Some(Interruption {
                    signal,
                    at_tick: k,
                    t_s: k as f64 * period,
                    unix_ns: 0,
                });
                break;
            }
        }
        sys.step_messages(&mut rec, &mut down, &mut up)?;
        let t_ns = (rec.t * 1e9).round() as u64;
        counters.budget_sent += rec.dh_budget;
        counters.budget_credited += rec.dh_budget;
        sink.write_loop(&LoopRecord {
            tick: k,
            t: rec.t,
            feedback_stamp_ns: t_ns,
            steering_stamp_ns: t_ns,
            feedback: up.feedback,
            position: rec.x,
            velocity: Some(rec.v),
            steering: rec.f,
            setpoint: rec.sp,
            setpoint_velocity: [0.0; N],
            x_model: rec.x_model,
            rate: rec.rate,
            tau: 0.0,
            in_window: rec.in_window,
            fresh: true,
            dh_budget: rec.dh_budget,
            dh_budget_aj: Some(up.budget_aj),
            dh_ex: rec.dh_ex,
            e_tank: rec.e_tank,
            e_kin: rec.e_kin,
            e_pot: rec.e_pot,
            limit_active: rec.limited,
            energy_withheld: rec.withheld,
            battery: rec.battery,
            ..LoopRecord::default()
        })?;
        // the detector's events, each once its alarm has ended (its magnitude final)
        let det = sys.sequence_layer().detector();
        for e in &det.events().as_slice()[detections..det.settled()] {
            sink.write_detection(e)?;
        }
        detections = det.settled();
        builder.push(&rec);
        keep(&rec);
        k += 1;
    }
    let summary = sys.finish_summary(builder);
    for e in &summary.events.as_slice()[detections..] {
        sink.write_detection(e)?;
    }
    let end = (k as f64 * period * 1e9) as u64;
    // no timing in a simulation; the loop's tick count makes the recording checkably complete
    let loop_stats = LayerStats {
        ticks_run: k,
        ..LayerStats::default()
    };
    let mut extra = serde_json::json!({"e_tank_final_J": summary.e_tank_final});
    let run_end = match &interrupted {
        None => vec![("ended", "completed".to_string())],
        Some(i) => {
            extra["interrupted"] = i.to_json();
            i.run_end()
        }
    };
    let stats = stats_json(&loop_stats, &LayerStats::default(), &counters, extra);
    let messages = sink.finish(&stats, end, &run_end)?;
    Ok(RecordedRun {
        summary,
        messages,
        ticks: k,
        interrupted,
    })
}
