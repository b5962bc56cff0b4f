//! Parameter sweeps run in Rust across cores (std scoped threads, GIL released).
//!
//! Each scenario's summary is computed as it runs, without a trace, so a sweep's memory does
//! not grow with the run length (a preview profile is still built, bounded, for scenarios with
//! the preview budget source). The calling thread only waits and reports progress.

use easc_core::batch::{Batch, LaneResult};
use easc_core::plant::{Integrator, PlantKind};
use easc_core::sequence::{Adaptation, BudgetSource};
use easc_core::{AnyScenario, ScenarioConfig, Summary, System};
use numpy::{IntoPyArray, PyReadonlyArray2};
use pyo3::exceptions::{PyKeyboardInterrupt, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Duration;

use crate::errors::guard;
use crate::scenario::{set_scalar, sweep_keys, PyScenarioConfig};

/// Run one scenario; returns its summary (streamed: no trace is kept). The stack is this
/// build's ([`easc_mujoco::host_stack`]: an arm with the feature `mujoco`).
fn run_one<const N: usize>(cfg: &ScenarioConfig<N>) -> Result<Summary, easc_core::Error> {
    easc_mujoco::host_stack!(cfg, S => {
        easc_core::stack::system::<N, S>(cfg, cfg.rates.ratio())?.run_summary()
    })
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

/// `name` set to `x` in `cfg`, or the error naming a sweep key that does not apply to the
/// scenario (e.g. an arm's `plant_payload` on a point-mass plant: it would change nothing).
fn set_or_refuse<const N: usize>(
    cfg: &mut ScenarioConfig<N>,
    name: &str,
    x: f64,
) -> Result<(), easc_core::Error> {
    if set_scalar(cfg, name, x) {
        Ok(())
    } else {
        Err(easc_core::Error::InvalidParameter {
            name: name.to_string(),
            value: format!("{x}"),
            expected: "a parameter this scenario has (stiffness and rest_position are type: \
                       mass_spring_damper only, payload and friction type: mujoco only)",
            param: None,
        })
    }
}

fn worker<const N: usize>(
    job: &Job<'_>,
    base: &ScenarioConfig<N>,
) -> (Vec<(usize, Summary)>, Option<Failure>) {
    let mut out = Vec::new();
    let mut cfg = base.clone();
    loop {
        if job.stop.load(Ordering::Relaxed) {
            return (out, None);
        }
        let i = job.next.fetch_add(1, Ordering::Relaxed);
        if i >= job.rows {
            return (out, None);
        }
        let set =
            job.names.iter().enumerate().try_for_each(|(j, name)| {
                set_or_refuse(&mut cfg, name, job.values[i * job.width + j])
            });
        match set.and_then(|()| run_one(&cfg)) {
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

/// Scenarios per batch chunk: a unit of work and of progress (the kernel runs `LANES` at a time).
const CHUNK: usize = 2048;

/// Whether a sweep of `names` over `base` can run on the batch kernel (`easc_core::batch`):
/// one DOF, one segment, lockstep budget, no adaptation, no environment, exact ZOH, and no swept
/// parameter that changes the tick count or turns adaptation on.
pub fn batchable(base: &AnyScenario, names: &[String]) -> Result<(), &'static str> {
    let AnyScenario::D1(c) = base else {
        return Err("the batch kernel is 1-DOF only");
    };
    let (sc, est) = (&c.easc.setpoint_computing, &c.easc.energy_estimator);
    if est.budget != BudgetSource::Lockstep || sc.adaptation != Adaptation::None {
        return Err("the batch kernel needs a lockstep budget without adaptation");
    }
    if c.rates.sequence_period != c.rates.loop_period {
        return Err("the batch kernel runs the sequence layer at the loop rate");
    }
    if sc.waypoints.len() != 1 {
        return Err("the batch kernel needs exactly one segment");
    }
    let lc = &c.loop_controller;
    let optional = |n: &String| n.starts_with("passivity_") || n.starts_with("battery_");
    if lc.passivity.enabled || lc.battery.enabled || names.iter().any(optional) {
        return Err("the batch kernel has no passivity limiter or battery account");
    }
    if c.environment.is_some() || est.environment_model.is_some() {
        return Err("the batch kernel has no environment model");
    }
    if c.easc.detector.reaction != easc_core::layers::Reaction::None {
        return Err("the batch kernel has no reaction to a contact (easc.detector.reaction)");
    }
    let (PlantKind::MassDamper(plant), PlantKind::MassDamper(model)) = (&c.plant, &est.robot_model)
    else {
        return Err("the batch kernel needs mass_damper plants and robot models");
    };
    if plant.integrator != Integrator::ExactZoh || model.integrator != Integrator::ExactZoh {
        return Err("the batch kernel needs the exact-ZOH integrator");
    }
    if names
        .iter()
        .any(|n| n.starts_with("rates_") || n == "duration" || n.starts_with("adaptation_"))
    {
        return Err("the batch kernel needs the same tick count in every lane and no adaptation (do not sweep rates_*, duration or adaptation_*)");
    }
    Ok(())
}

fn batch_worker(
    job: &Job<'_>,
    base: &ScenarioConfig<1>,
    out: &[Mutex<Vec<LaneResult>>],
    kernel_ns: &AtomicU64,
) -> Option<Failure> {
    let chunks = job.rows.div_ceil(CHUNK);
    let mut cfgs: Vec<ScenarioConfig<1>> = Vec::with_capacity(CHUNK.min(job.rows));
    loop {
        if job.stop.load(Ordering::Relaxed) {
            return None;
        }
        let c = job.next.fetch_add(1, Ordering::Relaxed);
        if c >= chunks {
            return None;
        }
        let (from, to) = (c * CHUNK, ((c + 1) * CHUNK).min(job.rows));
        cfgs.clear();
        for i in from..to {
            let mut cfg = base.clone();
            for (j, name) in job.names.iter().enumerate() {
                if let Err(e) = set_or_refuse(&mut cfg, name, job.values[i * job.width + j]) {
                    job.stop.store(true, Ordering::Relaxed);
                    return Some((i, e));
                }
            }
            cfgs.push(cfg);
        }
        let mut batch = match Batch::new(&cfgs) {
            Ok(b) => b,
            Err(e) => {
                job.stop.store(true, Ordering::Relaxed);
                // Name the first invalid scenario exactly as the one-by-one path would.
                for (k, cfg) in cfgs.iter().enumerate() {
                    if let Err(e) = System::new(cfg) {
                        return Some((from + k, e));
                    }
                }
                return Some((from, e));
            }
        };
        let ticks = batch.ticks();
        let t0 = std::time::Instant::now();
        batch.run();
        kernel_ns.fetch_add(t0.elapsed().as_nanos() as u64, Ordering::Relaxed);
        if let Some((lane, e)) = batch.failure() {
            // a lane the system refuses to run (the batch re-ran it with System: same error)
            job.stop.store(true, Ordering::Relaxed);
            return Some((from + lane, e.clone()));
        }
        let res = batch.results();
        job.ticks
            .fetch_add(ticks * res.len() as u64, Ordering::Relaxed);
        if let Ok(mut slot) = out[c].lock() {
            slot.extend_from_slice(res);
        }
        job.done.fetch_add(to - from, Ordering::Relaxed);
    }
}

/// Wait for `handles` without the GIL, calling `progress(done, total)` every `interval`.
fn wait_with_progress<T: Send>(
    py: Python<'_>,
    job: &Job<'_>,
    handles: &[std::thread::ScopedJoinHandle<'_, T>],
    progress: Option<&Bound<'_, PyAny>>,
    interval: Duration,
) -> Option<PyErr> {
    let mut callback_err: Option<PyErr> = None;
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
            return callback_err;
        }
    }
}

type BatchOutcome = (Vec<LaneResult>, Option<Failure>, f64);

fn run_batch(
    py: Python<'_>,
    job: &Job<'_>,
    base: &ScenarioConfig<1>,
    threads: usize,
    progress: Option<&Bound<'_, PyAny>>,
    interval: Duration,
) -> PyResult<BatchOutcome> {
    let chunks = job.rows.div_ceil(CHUNK);
    let out: Vec<Mutex<Vec<LaneResult>>> = (0..chunks).map(|_| Mutex::new(Vec::new())).collect();
    let kernel_ns = AtomicU64::new(0);
    let mut failure: Option<Failure> = None;
    let mut err = None;
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads.min(chunks.max(1)))
            .map(|_| scope.spawn(|| batch_worker(job, base, &out, &kernel_ns)))
            .collect();
        err = wait_with_progress(py, job, &handles, progress, interval);
        for h in handles {
            match h.join() {
                Ok(Some((i, e))) => {
                    if failure.as_ref().is_none_or(|(j, _)| i < *j) {
                        failure = Some((i, e));
                    }
                }
                Ok(None) => {}
                Err(p) => std::panic::resume_unwind(p),
            }
        }
    });
    if let Some(e) = err {
        return Err(e);
    }
    let mut all = Vec::with_capacity(job.rows);
    for m in out {
        all.extend(m.into_inner().unwrap_or_default());
    }
    Ok((
        all,
        failure,
        kernel_ns.load(Ordering::Relaxed) as f64 * 1e-9,
    ))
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
        callback_err = wait_with_progress(py, job, &handles, progress, interval);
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
/// method : {"auto", "batch", "system"}, default "auto"
///     ``"batch"``: the vectorised lockstep kernel ``easc_core::batch`` (1 DOF, one segment,
///     lockstep budget, no adaptation; the system's arithmetic and integer ledger, so its
///     figures are those of ``System`` to the bit; fewer summary fields). ``"system"``: every scenario through the
///     full ``System`` (any scenario, every summary field). ``"auto"``: batch when possible.
///
/// Returns
/// -------
/// dict
///     One array per summary field (``goal_reached_s`` is NaN where the goal was never
///     reached; the batch kernel yields only the tank, energy and final-position fields), and
///     the scalars ``method``, ``ticks_total``, ``elapsed_s``, ``kernel_s`` (time spent
///     stepping, batch only), ``threads``.
#[pyfunction]
#[pyo3(signature = (base, names, values, threads = None, progress = None, interval = 0.1, method = "auto"))]
#[allow(clippy::too_many_arguments)]
pub fn sweep_raw<'py>(
    py: Python<'py>,
    base: PyRef<'py, PyScenarioConfig>,
    names: Vec<String>,
    values: PyReadonlyArray2<'py, f64>,
    threads: Option<usize>,
    progress: Option<Bound<'py, PyAny>>,
    interval: f64,
    method: &str,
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
        if !sweep_keys().contains(n) {
            return Err(PyValueError::new_err(format!(
                "invalid sweep parameter `{n}`: expected one of {}",
                sweep_keys().join(", ")
            )));
        }
    }
    let flat: Vec<f64> = arr.iter().copied().collect();
    for (k, x) in flat.iter().enumerate() {
        let infinite_ok = easc_core::config::scalar_by_keyword(&names[k % width])
            .and_then(|p| p.limit())
            .is_some_and(|l| l.infinite_ok);
        if !(x.is_finite() || (infinite_ok && *x == f64::INFINITY)) {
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
    let use_batch = match method {
        "system" => false,
        "auto" => rows > 0 && batchable(&base.inner, &names).is_ok(),
        "batch" => {
            batchable(&base.inner, &names).map_err(|why| {
                PyValueError::new_err(format!("invalid parameter `method` = \"batch\": {why}"))
            })?;
            true
        }
        o => {
            return Err(PyValueError::new_err(format!(
                "invalid parameter `method` = {o:?}: expected \"auto\", \"batch\" or \"system\""
            )))
        }
    };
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
    let fail_err = |i: usize, e: easc_core::Error| {
        let vals: Vec<String> = names
            .iter()
            .enumerate()
            .map(|(j, n)| format!("{n}={}", flat[i * width + j]))
            .collect();
        PyValueError::new_err(format!(
            "scenario {i} ({}): {e} ({})",
            vals.join(", "),
            e.kind()
        ))
    };
    let d = PyDict::new(py);
    if use_batch {
        let AnyScenario::D1(c) = &any else {
            unreachable!("batchable() checked the dimension")
        };
        let (res, failure, kernel_s) = guard("sweep", || {
            run_batch(py, &job, c, threads, progress.as_ref(), interval)
        })?;
        let elapsed = start.elapsed().as_secs_f64();
        if let Some((i, e)) = failure {
            return Err(fail_err(i, e));
        }
        if res.len() != rows {
            return Err(PyKeyboardInterrupt::new_err("sweep stopped before the end"));
        }
        let col = |f: fn(&LaneResult) -> f64| res.iter().map(f).collect::<Vec<f64>>();
        d.set_item("budget_sent_J", col(|r| r.budget_sent).into_pyarray(py))?;
        d.set_item(
            "energy_exchanged_J",
            col(|r| r.energy_exchanged).into_pyarray(py),
        )?;
        d.set_item(
            "e_tank_min_window_J",
            col(|r| r.e_tank_min_window).into_pyarray(py),
        )?;
        d.set_item(
            "e_tank_max_window_J",
            col(|r| r.e_tank_max_window).into_pyarray(py),
        )?;
        d.set_item(
            "e_tank_end_window_J",
            col(|r| r.e_tank_end_window).into_pyarray(py),
        )?;
        d.set_item("e_tank_final_J", col(|r| r.e_tank_final).into_pyarray(py))?;
        d.set_item(
            "energy_returned_after_window_J",
            col(|r| r.e_tank_final - r.e_tank_end_window).into_pyarray(py),
        )?;
        d.set_item(
            "final_position_m",
            col(|r| r.final_position).into_pyarray(py),
        )?;
        d.set_item(
            "final_position_error_m",
            col(|r| r.final_position_error).into_pyarray(py),
        )?;
        d.set_item(
            "tank_fault",
            col(|r| if r.tank_fault { 1.0 } else { 0.0 }).into_pyarray(py),
        )?;
        d.set_item(
            "tank_fault_at_s",
            col(|r| r.tank_fault_at.unwrap_or(f64::NAN)).into_pyarray(py),
        )?;
        d.set_item(
            "tank_fault_count",
            col(|r| r.tank_fault_count as f64).into_pyarray(py),
        )?;
        let ticks = if rows > 0 {
            job.ticks.load(Ordering::Relaxed) / rows as u64
        } else {
            0
        };
        d.set_item("ticks", vec![ticks; rows].into_pyarray(py))?;
        d.set_item("method", "batch")?;
        d.set_item("ticks_total", job.ticks.load(Ordering::Relaxed))?;
        d.set_item("elapsed_s", elapsed)?;
        d.set_item("kernel_s", kernel_s)?;
        d.set_item("threads", threads)?;
        return Ok(d);
    }
    let (results, failure) = guard(
        "sweep",
        || easc_core::with_scenario!(&any, c => run_all(py, &job, c, threads, progress.as_ref(), interval)),
    )?;
    let elapsed = start.elapsed().as_secs_f64();
    if let Some((i, e)) = failure {
        return Err(fail_err(i, e));
    }
    if results.iter().any(|r| r.is_none()) {
        return Err(PyKeyboardInterrupt::new_err("sweep stopped before the end"));
    }
    let results: Vec<Summary> = results.into_iter().map(|r| r.unwrap_or_default()).collect();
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
    d.set_item("method", "system")?;
    d.set_item("ticks_total", job.ticks.load(Ordering::Relaxed))?;
    d.set_item("elapsed_s", elapsed)?;
    d.set_item("kernel_s", f64::NAN)?;
    d.set_item("threads", threads)?;
    Ok(d)
}

/// Register this module's functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(sweep_raw, m)?)?;
    m.add("SWEEP_KEYS", sweep_keys().to_vec())?;
    Ok(())
}
