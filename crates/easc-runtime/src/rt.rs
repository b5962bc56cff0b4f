//! Opt-in real-time settings: `SCHED_FIFO` priority, `mlockall`, CPU affinity.
//!
//! Each setting is tried when asked for; when the process may not use it (no `CAP_SYS_NICE`,
//! `RLIMIT_MEMLOCK`, a CPU outside the allowed set) the outcome says so and the run carries on
//! at normal priority. Nothing here is called per tick.

use std::fmt;

/// Real-time settings of a run (all off by default).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RtSettings {
    /// `SCHED_FIFO` priority of the loop thread (1–99); the sequence thread gets one less.
    pub fifo_priority: Option<i32>,
    /// Lock all current and future pages in memory (`mlockall(MCL_CURRENT | MCL_FUTURE)`).
    pub mlockall: bool,
    /// CPU the loop thread is pinned to.
    pub loop_cpu: Option<usize>,
    /// CPU the sequence thread is pinned to.
    pub sequence_cpu: Option<usize>,
}

/// What happened to one requested setting.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Applied {
    /// Not requested.
    NotRequested,
    /// Applied.
    Applied(String),
    /// Requested but refused by the OS; the run carried on without it.
    Refused(String),
}

impl Applied {
    /// `true` when applied.
    pub fn is_applied(&self) -> bool {
        matches!(self, Applied::Applied(_))
    }
}

impl fmt::Display for Applied {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Applied::NotRequested => f.write_str("not requested"),
            Applied::Applied(s) => write!(f, "applied ({s})"),
            Applied::Refused(s) => write!(f, "REFUSED ({s}); running without it"),
        }
    }
}

fn errno_text(code: i32) -> String {
    std::io::Error::from_raw_os_error(code).to_string()
}

/// Lock memory. Call once, before the threads start.
pub fn lock_memory() -> Applied {
    // SAFETY: plain syscall with constant flags.
    let r = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    if r == 0 {
        Applied::Applied("MCL_CURRENT|MCL_FUTURE".into())
    } else {
        Applied::Refused(format!(
            "mlockall: {}",
            errno_text(std::io::Error::last_os_error().raw_os_error().unwrap_or(0))
        ))
    }
}

/// The valid `SCHED_FIFO` priorities `(min, max)` (1, 99 on Linux).
pub fn fifo_range() -> (i32, i32) {
    // SAFETY: sched_get_priority_* are plain queries.
    unsafe {
        (
            libc::sched_get_priority_min(libc::SCHED_FIFO),
            libc::sched_get_priority_max(libc::SCHED_FIFO),
        )
    }
}

/// Check, on a short-lived thread, that this process may give a thread `SCHED_FIFO` at
/// `priority` (the loop) and `priority − 1` (the sequence); an error names the flag, the value
/// and the OS's answer otherwise.
pub fn probe_fifo(priority: i32) -> crate::error::Result<()> {
    let r = std::thread::Builder::new()
        .name("easc-rt-probe".into())
        .spawn(move || [set_fifo(priority), set_fifo(priority - 1)])
        .ok()
        .and_then(|h| h.join().ok());
    match r {
        Some([Applied::Applied(_), Applied::Applied(_)]) => Ok(()),
        Some([a, b]) => {
            let why = match if !a.is_applied() { a } else { b } {
                Applied::Refused(s) | Applied::Applied(s) => s,
                Applied::NotRequested => String::new(),
            };
            Err(crate::error::RuntimeError::InvalidSetting {
                name: "--fifo",
                value: format!("{priority} (refused: {why})"),
                expected: "a SCHED_FIFO priority this process may use (run as root, with CAP_SYS_NICE, or with RLIMIT_RTPRIO >= P); or leave out --fifo to run at normal priority",
            })
        }
        None => Err(crate::error::RuntimeError::Thread {
            thread: "easc-rt-probe",
            detail: "could not start or join".into(),
        }),
    }
}

/// Give the calling thread `SCHED_FIFO` at `priority`.
pub fn set_fifo(priority: i32) -> Applied {
    let (lo, hi) = fifo_range();
    if priority < lo || priority > hi {
        return Applied::Refused(format!(
            "SCHED_FIFO priority {priority} outside {lo}..={hi}"
        ));
    }
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: pthread_self is always valid for the calling thread; `param` is initialised.
    let r = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
    if r == 0 {
        Applied::Applied(format!("SCHED_FIFO {priority}"))
    } else {
        Applied::Refused(format!("SCHED_FIFO {priority}: {}", errno_text(r)))
    }
}

/// Pin the calling thread to `cpu`.
pub fn pin_to_cpu(cpu: usize) -> Applied {
    if cpu >= libc::CPU_SETSIZE as usize {
        return Applied::Refused(format!("CPU {cpu} >= CPU_SETSIZE"));
    }
    // SAFETY: a zeroed cpu_set_t is a valid empty set; CPU_SET stays in bounds (checked above);
    // pid 0 = the calling thread.
    let r = unsafe {
        let mut set: libc::cpu_set_t = core::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        libc::sched_setaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &set)
    };
    if r == 0 {
        Applied::Applied(format!("CPU {cpu}"))
    } else {
        Applied::Refused(format!(
            "affinity CPU {cpu}: {}",
            errno_text(std::io::Error::last_os_error().raw_os_error().unwrap_or(0))
        ))
    }
}

/// Outcome of the real-time settings of a run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RtOutcome {
    /// `mlockall`.
    pub mlockall: Applied,
    /// Loop thread priority.
    pub loop_priority: Applied,
    /// Sequence thread priority.
    pub sequence_priority: Applied,
    /// Loop thread affinity.
    pub loop_affinity: Applied,
    /// Sequence thread affinity.
    pub sequence_affinity: Applied,
}

impl Default for RtOutcome {
    fn default() -> Self {
        Self {
            mlockall: Applied::NotRequested,
            loop_priority: Applied::NotRequested,
            sequence_priority: Applied::NotRequested,
            loop_affinity: Applied::NotRequested,
            sequence_affinity: Applied::NotRequested,
        }
    }
}

impl RtOutcome {
    /// Lines `name: outcome`, for the end-of-run report.
    pub fn lines(&self) -> [(&'static str, &Applied); 5] {
        [
            ("mlockall", &self.mlockall),
            ("loop priority", &self.loop_priority),
            ("sequence priority", &self.sequence_priority),
            ("loop affinity", &self.loop_affinity),
            ("sequence affinity", &self.sequence_affinity),
        ]
    }
    /// As JSON.
    pub fn to_json(&self) -> serde_json::Value {
        let mut m = serde_json::Map::new();
        for (k, v) in self.lines() {
            m.insert(
                k.replace(' ', "_"),
                serde_json::Value::String(v.to_string()),
            );
        }
        serde_json::Value::Object(m)
    }
}

/// Apply the per-thread part of `settings` for the calling thread.
pub(crate) fn apply_thread(priority: Option<i32>, cpu: Option<usize>) -> (Applied, Applied) {
    // Timer slack 1 ns (default 50 µs for normal threads): wake-ups as close to the release as
    // the kernel can make them. Harmless when refused.
    // SAFETY: plain prctl with a constant option.
    unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong) };
    let p = priority.map(set_fifo).unwrap_or(Applied::NotRequested);
    let c = cpu.map(pin_to_cpu).unwrap_or(Applied::NotRequested);
    (p, c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn out_of_range_priority_is_refused_not_fatal() {
        let a = std::thread::spawn(|| set_fifo(1000)).join().unwrap();
        assert!(
            matches!(a, Applied::Refused(ref s) if s.contains("outside")),
            "{a}"
        );
        let b = std::thread::spawn(|| pin_to_cpu(100_000)).join().unwrap();
        assert!(matches!(b, Applied::Refused(_)));
        assert_eq!(Applied::NotRequested.to_string(), "not requested");
    }
}
