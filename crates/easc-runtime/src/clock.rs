//! The executor's clock: `CLOCK_MONOTONIC` in nanoseconds, and absolute-time sleeps with
//! `clock_nanosleep(TIMER_ABSTIME)`.

/// Nanoseconds on `CLOCK_MONOTONIC` (the executor's time base; never jumps).
#[inline]
pub fn monotonic_ns() -> u64 {
    read(libc::CLOCK_MONOTONIC)
}

/// Nanoseconds since the UNIX epoch on `CLOCK_REALTIME` (used once per run, to stamp MCAP
/// log times in wall-clock time).
pub fn realtime_ns() -> u64 {
    read(libc::CLOCK_REALTIME)
}

#[inline]
fn read(clock: libc::clockid_t) -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the clock ids used here always exist on Linux.
    unsafe { libc::clock_gettime(clock, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Sleep until the absolute `CLOCK_MONOTONIC` instant `deadline_ns` (returns at once if it has
/// passed). Restarts after signals (`EINTR`), so it never returns early.
#[inline]
pub fn sleep_until(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: `ts` is a valid timespec; a null remainder is allowed with TIMER_ABSTIME.
        let r = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                core::ptr::null_mut(),
            )
        };
        if r != libc::EINTR {
            return;
        }
    }
}

/// Busy-wait (no syscall) until `deadline_ns`; used only by fault injection to make a tick
/// overrun deterministically.
pub fn spin_until(deadline_ns: u64) {
    while monotonic_ns() < deadline_ns {
        core::hint::spin_loop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sleep_until_never_returns_early() {
        for d in [0u64, 50_000, 1_000_000] {
            let target = monotonic_ns() + d;
            sleep_until(target);
            assert!(monotonic_ns() >= target);
        }
        // a deadline in the past returns at once (does not hang)
        sleep_until(monotonic_ns().saturating_sub(1_000_000_000));
    }
}
