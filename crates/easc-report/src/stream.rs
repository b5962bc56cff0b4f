//! A simulated run streamed to disk: `timeseries.csv` written as the run goes and the summary
//! computed as it goes, so memory stays constant whatever the run's length.

use crate::dir::free_disk;
use crate::{csv_bytes_estimate, summary_json_status, CsvWriter};
use easc_core::control::ControlLaw;
use easc_core::plant::{Environment, PhysicalSystem};
use easc_core::sequence::Estimator;
use easc_core::{ScenarioConfig, Summary, System};
use std::fmt;
use std::fs;
use std::io::{self, BufWriter};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// The stop flag is read once every this many ticks (an atomic load, no system call).
pub const STOP_CHECK_TICKS: u64 = 4096;

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RunStatus {
    /// Every tick of the scenario ran.
    Complete,
    /// Stopped early by a signal; the outputs hold the ticks up to `at_s`.
    Interrupted {
        /// The signal number (e.g. 2 for SIGINT, 15 for SIGTERM).
        signal: i32,
        /// Time of the last tick written [s].
        at_s: f64,
        /// Ticks written.
        ticks: u64,
    },
}

impl RunStatus {
    /// Name of a signal number, for messages and `summary.json`.
    pub fn signal_name(signal: i32) -> String {
        match signal {
            1 => "SIGHUP".into(),
            2 => "SIGINT".into(),
            15 => "SIGTERM".into(),
            n => format!("signal {n}"),
        }
    }
}

/// Why a streamed run failed.
#[derive(Debug)]
pub enum StreamError {
    /// A core error (a fault at tick time, or a run that cannot fit).
    Core(easc_core::Error),
    /// Writing a file failed.
    Io(PathBuf, io::Error),
}

impl fmt::Display for StreamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StreamError::Core(e) => write!(f, "error[{}]: {e}", e.kind()),
            StreamError::Io(p, e) => write!(f, "error[io]: cannot write {}: {e}", p.display()),
        }
    }
}

impl std::error::Error for StreamError {}

/// Refuse a run whose CSV would not fit on the disk holding `dir` (estimate: every value at
/// its longest form), before anything is written.
pub fn check_disk<const N: usize>(dir: &Path, ticks: u64) -> Result<(), StreamError> {
    let estimate = csv_bytes_estimate::<N>(ticks);
    match free_disk(dir) {
        Some(free) if estimate > free => Err(StreamError::Core(easc_core::Error::TooLarge {
            what: format!(
                "timeseries.csv of {ticks} ticks ({N} DOF) in {}",
                dir.display()
            ),
            estimate,
            limit: free,
            limit_source: "free space on that disk",
        })),
        _ => Ok(()),
    }
}

/// Run `sys` to its end (or until `stop` holds a signal number), writing `timeseries.csv` row by
/// row and then `summary.json` into `dir`. The stop flag is read every [`STOP_CHECK_TICKS`]
/// ticks; an interrupted run still writes the CSV so far and a summary saying when it stopped.
pub fn stream_run<const N: usize, L, P, E, M>(
    sys: &mut System<N, L, P, E, M>,
    cfg: &ScenarioConfig<N>,
    dir: &Path,
    stop: &AtomicUsize,
) -> Result<(Summary, RunStatus), StreamError>
where
    L: ControlLaw<N>,
    P: PhysicalSystem<N, Port = L::Port>,
    E: Environment<N> + Clone + std::fmt::Debug,
    M: Estimator<N>,
{
    check_disk::<N>(dir, sys.remaining_ticks())?;
    let csv_path = dir.join("timeseries.csv");
    let io_err = |p: &Path| {
        let p = p.to_path_buf();
        move |e| StreamError::Io(p, e)
    };
    let file = fs::File::create(&csv_path).map_err(io_err(&csv_path))?;
    let extras = crate::Extras::of(cfg);
    let mut csv = CsvWriter::<_, N>::with_extras(BufWriter::with_capacity(1 << 16, file), extras)
        .map_err(io_err(&csv_path))?;
    let mut builder = sys.summary_builder();
    let mut failed: Option<io::Error> = None;
    let mut signal = 0usize;
    let mut last_t = 0.0;
    sys.run_with(|r| {
        builder.push(r);
        last_t = r.t;
        if let Err(e) = csv.push(r) {
            failed = Some(e);
            return ControlFlow::Break(());
        }
        if builder.ticks() % STOP_CHECK_TICKS == 0 {
            signal = stop.load(Ordering::Relaxed);
            if signal != 0 {
                return ControlFlow::Break(());
            }
        }
        ControlFlow::Continue(())
    })
    .map_err(StreamError::Core)?;
    if let Some(e) = failed {
        return Err(StreamError::Io(csv_path, e));
    }
    csv.finish().map_err(io_err(&csv_path))?;
    let ticks = builder.ticks();
    let summary = sys.finish_summary(builder);
    let status = if signal != 0 && sys.remaining_ticks() > 0 {
        RunStatus::Interrupted {
            signal: signal as i32,
            at_s: last_t,
            ticks,
        }
    } else {
        RunStatus::Complete
    };
    let js = serde_json::to_string_pretty(&summary_json_status(cfg, &summary, status))
        .map_err(|e| StreamError::Io(dir.join("summary.json"), io::Error::other(e)))?;
    let path = dir.join("summary.json");
    fs::write(&path, js + "\n").map_err(io_err(&path))?;
    Ok((summary, status))
}
