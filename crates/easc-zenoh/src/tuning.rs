//! Operating-system settings for low latency, each opt-in (`--cpu-latency-us`, `--realtime`):
//! what a robot's computer is usually configured with, here set by the node for its own
//! lifetime.

use crate::error::{NetError, Result};
use std::io::Write;

/// Linux PM QoS device: while a process holds it open with a value written, no CPU enters an
/// idle state whose exit latency exceeds that value.
pub const CPU_LATENCY_DEVICE: &str = "/dev/cpu_dma_latency";

/// Keeps the CPU-latency request alive; dropping it (or the process ending) withdraws it.
#[derive(Debug)]
pub struct CpuLatencyGuard {
    _device: std::fs::File,
}

/// Ask the kernel to keep every CPU's wake-up latency at most `us` microseconds (0: the CPUs
/// poll when idle instead of halting), as real-time tools such as `cyclictest` do. On a virtual
/// machine a halted virtual CPU takes tens of microseconds to wake for each message; a
/// polling one reacts at once, at the price of idle CPUs that stay busy. Needs write access to
/// [`CPU_LATENCY_DEVICE`] (root).
pub fn hold_cpu_latency(us: u32) -> Result<CpuLatencyGuard> {
    let value = i32::try_from(us).map_err(|_| NetError::InvalidOption {
        name: "cpu-latency-us",
        value: us.to_string(),
        expected: "at most 2147483647 µs",
    })?;
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .open(CPU_LATENCY_DEVICE)
        .map_err(|e| NetError::io(CPU_LATENCY_DEVICE, e))?;
    f.write_all(&value.to_ne_bytes())
        .map_err(|e| NetError::io(CPU_LATENCY_DEVICE, e))?;
    Ok(CpuLatencyGuard { _device: f })
}

/// Run the calling thread, and every thread it starts afterwards (Zenoh's included, when this
/// is called before the first session opens), under `SCHED_FIFO` at `priority` (1..=99).
/// Needs `CAP_SYS_NICE` (root). Linux's real-time throttling (by default 95 % of each second)
/// still leaves the rest of the machine some time.
pub fn set_realtime(priority: i32) -> Result<()> {
    if !(1..=99).contains(&priority) {
        return Err(NetError::InvalidOption {
            name: "realtime",
            value: priority.to_string(),
            expected: "a SCHED_FIFO priority in 1..=99",
        });
    }
    #[cfg(target_os = "linux")]
    {
        let p = libc::sched_param {
            sched_priority: priority,
        };
        // SAFETY: sched_setscheduler reads the parameter struct it is given and changes only
        // the scheduling policy of the calling thread (pid 0).
        let r = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &p) };
        if r != 0 {
            return Err(NetError::io(
                "sched_setscheduler(SCHED_FIFO)",
                std::io::Error::last_os_error(),
            ));
        }
        Ok(())
    }
    #[cfg(not(target_os = "linux"))]
    Err(NetError::InvalidOption {
        name: "realtime",
        value: priority.to_string(),
        expected: "Linux (SCHED_FIFO)",
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn realtime_priorities_outside_the_fifo_range_are_rejected() {
        for p in [0, -1, 100] {
            assert_eq!(set_realtime(p).unwrap_err().kind(), "invalid_option");
        }
    }
}
