//! Operating-system settings for low latency, each opt-in (`--cpu-latency-us`, `--realtime`,
//! `--cpu`):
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

/// Restrict the calling thread, and every thread it starts afterwards (Zenoh's included, when
/// this is called before the first session opens), to the given CPUs. With both nodes of a
/// machine on one CPU, a message wakes its receiver on the CPU that sent it: no inter-processor
/// interrupt, which on a virtual machine is the expensive part of a wake-up.
pub fn pin_to_cpus(cpus: &[usize]) -> Result<()> {
    let bad = |value: String| NetError::InvalidOption {
        name: "cpu",
        value,
        expected: "CPU numbers of this machine (0-based)",
    };
    if cpus.is_empty() {
        return Err(bad("(none)".into()));
    }
    #[cfg(target_os = "linux")]
    {
        // SAFETY: cpu_set_t is plain data, zero is a valid (empty) set; CPU_SET is only called
        // with indices below CPU_SETSIZE; sched_setaffinity with pid 0 reads the set and changes
        // only the calling thread.
        unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            for &c in cpus {
                if c >= libc::CPU_SETSIZE as usize {
                    return Err(bad(c.to_string()));
                }
                libc::CPU_SET(c, &mut set);
            }
            if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) != 0 {
                return Err(NetError::io(
                    format!("sched_setaffinity({cpus:?})"),
                    std::io::Error::last_os_error(),
                ));
            }
        }
        Ok(())
    }
    #[cfg(not(target_os = "linux"))]
    Err(bad(format!("{cpus:?} (Linux only)")))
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

    #[test]
    fn cpu_sets_that_cannot_exist_are_rejected() {
        assert_eq!(pin_to_cpus(&[]).unwrap_err().kind(), "invalid_option");
        assert_eq!(
            pin_to_cpus(&[1 << 20]).unwrap_err().kind(),
            "invalid_option"
        );
    }
}
