//! Parameter sweeps run in Rust across cores (std scoped threads, GIL released).
//!
//! Each worker owns one trace buffer that it reuses for every scenario it runs, so a sweep
//! allocates per worker, not per scenario (the preview profile of a scenario is still built at
//! its construction). The calling thread only waits and reports progress.

use easc_core::{ScenarioConfig, Summary, System, TickRecord};
use numpy::{IntoPyArray, PyReadonlyArray2};
use pyo3::exceptions::{PyKeyboardInterrupt, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::time::Duration;

use crate::errors::guard;
use crate::scenario::{set_scalar, PyScenarioConfig, SWEEP_KEYS};

/// Run one scenario reusing `buf`; returns its summary.
fn run_one<const N: usize>(
    cfg: &ScenarioConfig<N>,
    buf: &mut Vec<TickRecord<N>>,
) -> Result<Summary, easc_core::Error> {
    let mut sys = System::new(cfg)?;
    let n = sys.total_ticks() as usize;
    buf.clear();
    buf.resize(n, TickRecord::default());
    for rec in buf.iter_mut() {
        sys.step(rec)?;
    }
    Ok(Summary::from_trace(
        buf,
        sys.goal(),
        sys.goal_tolerance(),
        sys.sequence_controller().preview().total(),
        sys.plant().kinetic_energy(),
    ))
}

struct Job<'a> {
    names: &'a [String],
    values: &'a [f64],
    width: usize,
    rows: usize,
    next: AtomicUsize,
    done: AtomicUsize,
    ticks: AtomicU64,
    stop: AtomicBool,
}

type Failure = (usize, easc_core::Error);

fn worker<const N: usize>(
    job: &Job<'_>,
    base: &ScenarioConfig<N>,
) -> (Vec<(usize, Summary)>, Option<Failure>) {
    let mut out = Vec::new();
    let mut buf: Vec<TickRecord<N>> = Vec::new();
    let mut cfg = base.clone();
    loop {
        if job.stop.load(Ordering::Relaxed) {
            return (out, None);
        }
        let i = job.next.fetch_add(1, Ordering::Relaxed);
        if i >= job.rows {
            return (out, None);
        }
        for (j, name) in job.names.iter().enumerate() {
            set_scalar(&mut cfg, name, job.values[i * job.width + j]);
        }
        match run_one(&cfg, &mut buf) {
            Ok(s) => {
                job.ticks.fetch_add(s.ticks, Ordering::Relaxed);
                out.push((i, s));
            }
            Err(e) => {
                job.stop.store(true, Ordering::Relaxed);
                return (out, Some((i, e)));
            }
        }
        job.done.fetch_add(1, Ordering::Relaxed);
    }
}

fn run_all<const N: usize>(
    py: Python<'_>,
    job: &Job<'_>,
    base: &ScenarioConfig<N>,
    threads: usize,
    progress: Option<&Bound<'_, PyAny>>,
    interval: Duration,
) -> PyResult<(Vec<Option<Summary>>, Option<Failure>)> {
    let mut results: Vec<Option<Summary>> = vec![None; job.rows];
    let mut failure = None;
    let mut callback_err: Option<PyErr> = None;
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|_| scope.spawn(|| worker(job, base)))
            .collect();
        // Wait without the GIL; report progress (with it) every `interval`.
        loop {
            let finished = py.detach(|| {
                let deadline = std::time::Instant::now() + interval;
                while std::time::Instant::now() < deadline {
                    if handles.iter().all(|h| h.is_finished()) {
                        return true;
                    }
                    std::thread::sleep(Duration::from_millis(2));
                }
                handles.iter().all(|h| h.is_finished())
            });
            if let Some(cb) = progress {
                if callback_err.is_none() {
                    if let Err(e) = cb.call1((job.done.load(Ordering::Relaxed), job.rows)) {
                        callback_err = Some(e);
                        job.stop.store(true, Ordering::Relaxed);
                    }
                }
            }
            if callback_err.is_none() {
                if let Err(e) = py.check_signals() {
                    callback_err = Some(e);
                    job.stop.store(true, Ordering::Relaxed);
                }
            }
            if finished {
                break;
            }
        }
        for h in handles {
            match h.join() {
                Ok((rows, fail)) => {
                    for (i, s) in rows {
                        results[i] = Some(s);
                    }
                    if let Some((i, e)) = fail {
                        if failure.as_ref().is_none_or(|(j, _): &Failure| i < *j) {
                            failure = Some((i, e));
                        }
                    }
                }
                Err(p) => std::panic::resume_unwind(p),
            }
        }
    });
    if let Some(e) = callback_err {
        return Err(e);
    }
    Ok((results, failure))
}

/// Run ``values.shape[0]`` variants of ``base`` in parallel and return their summaries.
///
/// Low-level entry point of :func:`easc.sweep` (which builds grids and shows a progress bar).
///
/// Parameters
/// ----------
/// base : ScenarioConfig
/// names : list of str
///     The varied parameters (numeric, broadcast to every DOF): see ``SWEEP_KEYS``.
/// values : numpy.ndarray of float, shape (scenarios, len(names))
/// threads : int, optional
///     Worker threads (default: the number of cores).
/// progress : callable, optional
///     Called as ``progress(done, total)`` from the calling thread about every
///     ``interval`` seconds and once at the end; an exception it raises stops the sweep.
/// interval : float, default 0.1
///
/// Returns
/// -------
/// dict of str to numpy.ndarray
///     One array per summary field (``goal_reached_s`` is NaN where the goal was never
///     reached), plus ``ticks_total`` (int) and ``elapsed_s`` (float) as 0-d entries.
#[pyfunction]
#[pyo3(signature = (base, names, values, threads = None, progress = None, interval = 0.1))]
pub fn sweep_raw<'py>(
    py: Python<'py>,
    base: PyRef<'py, PyScenarioConfig>,
    names: Vec<String>,
    values: PyReadonlyArray2<'py, f64>,
    threads: Option<usize>,
    progress: Option<Bound<'py, PyAny>>,
    interval: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let arr = values.as_array();
    let (rows, width) = arr.dim();
    if width != names.len() {
        return Err(PyValueError::new_err(format!(
            "invalid parameter `values`: expected {} columns (one per name), got {width}",
            names.len()
        )));
    }
    for n in &names {
        if !SWEEP_KEYS.contains(&n.as_str()) {
            return Err(PyValueError::new_err(format!(
                "invalid sweep parameter `{n}`: expected one of {}",
                SWEEP_KEYS.join(", ")
            )));
        }
    }
    let flat: Vec<f64> = arr.iter().copied().collect();
    for (k, x) in flat.iter().enumerate() {
        if !x.is_finite() && !names[k % width].ends_with("force_limit") {
            return Err(PyValueError::new_err(format!(
                "invalid parameter `{}` = {x} in scenario {}: expected a finite number",
                names[k % width],
                k / width
            )));
        }
    }
    if !(interval.is_finite() && interval > 0.0) {
        return Err(PyValueError::new_err(format!(
            "invalid parameter `interval` = {interval}: expected a finite time > 0 [s]"
        )));
    }
    let threads = match threads {
        Some(0) => {
            return Err(PyValueError::new_err(
                "invalid parameter `threads` = 0: expected at least 1",
            ))
        }
        Some(t) => t,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    }
    .min(rows.max(1));
    let job = Job {
        names: &names,
        values: &flat,
        width,
        rows,
        next: AtomicUsize::new(0),
        done: AtomicUsize::new(0),
        ticks: AtomicU64::new(0),
        stop: AtomicBool::new(false),
    };
    let start = std::time::Instant::now();
    let interval = Duration::from_secs_f64(interval);
    let any = base.inner.clone();
    let (results, failure) = guard(
        "sweep",
        || easc_core::with_scenario!(&any, c => run_all(py, &job, c, threads, progress.as_ref(), interval)),
    )?;
    let elapsed = start.elapsed().as_secs_f64();
    if let Some((i, e)) = failure {
        let vals: Vec<String> = names
            .iter()
            .enumerate()
            .map(|(j, n)| format!("{n}={}", flat[i * width + j]))
            .collect();
        return Err(PyValueError::new_err(format!(
            "scenario {i} ({}): {e} ({})",
            vals.join(", "),
            e.kind()
        )));
    }
    if results.iter().any(|r| r.is_none()) {
        return Err(PyKeyboardInterrupt::new_err("sweep stopped before the end"));
    }
    let results: Vec<Summary> = results.into_iter().map(|r| r.unwrap_or_default()).collect();
    let d = PyDict::new(py);
    let fields = Summary::default().fields();
    for (k, (name, _)) in fields.iter().enumerate() {
        if *name == "ticks" {
            let col: Vec<u64> = results.iter().map(|s| s.ticks).collect();
            d.set_item(*name, col.into_pyarray(py))?;
        } else {
            let col: Vec<f64> = results
                .iter()
                .map(|s| s.fields()[k].1.unwrap_or(f64::NAN))
                .collect();
            d.set_item(*name, col.into_pyarray(py))?;
        }
    }
    d.set_item("ticks_total", job.ticks.load(Ordering::Relaxed))?;
    d.set_item("elapsed_s", elapsed)?;
    d.set_item("threads", threads)?;
    Ok(d)
}

/// Register this module's functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(sweep_raw, m)?)?;
    m.add("SWEEP_KEYS", SWEEP_KEYS.to_vec())?;
    Ok(())
}
