//! Memory limits: size estimates checked against what this process can still get, before
//! anything is allocated, and fallible reservation instead of an abort.
//!
//! The memory available to the process is the smaller of three quarters of the system's
//! `MemAvailable` (`/proc/meminfo`; the last quarter is left to the rest of the machine, so an
//! accepted run cannot push it into swapping or the OOM killer) and the room left under the address-space limit (`RLIMIT_AS`, read from
//! `/proc/self/limits` and `/proc/self/status`). Where `/proc` cannot be read (not Linux) only
//! the fallible reservation protects the process.

use crate::error::{Error, Result};

/// Memory available to this process [bytes] and where that figure comes from, if known.
pub fn available() -> Option<(u64, &'static str)> {
    let system = meminfo_available().map(|b| {
        (
            b / 4 * 3,
            "3/4 of the memory available on this machine (MemAvailable)",
        )
    });
    let rlimit = address_space_left().map(|b| {
        (
            b,
            "room left under this process's address-space limit (RLIMIT_AS)",
        )
    });
    match (system, rlimit) {
        (Some(a), Some(b)) => Some(if b.0 < a.0 { b } else { a }),
        (a, b) => a.or(b),
    }
}

fn meminfo_available() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    kib_field(&text, "MemAvailable:")
}

fn kib_field(text: &str, key: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with(key))?;
    let kib: u64 = line[key.len()..].split_whitespace().next()?.parse().ok()?;
    Some(kib.saturating_mul(1024))
}

fn address_space_left() -> Option<u64> {
    let limits = std::fs::read_to_string("/proc/self/limits").ok()?;
    let line = limits
        .lines()
        .find(|l| l.starts_with("Max address space"))?;
    let soft = line["Max address space".len()..]
        .split_whitespace()
        .next()?;
    if soft == "unlimited" {
        return None;
    }
    let soft: u64 = soft.parse().ok()?;
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let used = kib_field(&status, "VmSize:")?;
    Some(soft.saturating_sub(used))
}

/// Refuse `estimate` bytes if they exceed the memory available to this process.
pub fn check_fits(what: impl FnOnce() -> String, estimate: u64) -> Result<()> {
    match available() {
        Some((limit, limit_source)) if estimate > limit => Err(Error::TooLarge {
            what: what(),
            estimate,
            limit,
            limit_source,
        }),
        _ => Ok(()),
    }
}

/// `n · size` in bytes, saturating (an estimate never wraps to a small number).
pub fn bytes_for(n: u64, size: usize) -> u64 {
    n.saturating_mul(size as u64)
}

/// An empty vector with room for exactly `n` elements, or [`Error::TooLarge`] naming `what`,
/// the estimate and the limit: checked against the available memory first, then reserved
/// fallibly (never an allocation abort).
pub fn try_vec<T>(n: u64, what: impl Fn() -> String) -> Result<Vec<T>> {
    let estimate = bytes_for(n, std::mem::size_of::<T>());
    check_fits(&what, estimate)?;
    let refused = || Error::TooLarge {
        what: what(),
        estimate,
        limit: available().map_or(0, |a| a.0),
        limit_source: "the allocator refused the reservation",
    };
    let n = usize::try_from(n).map_err(|_| refused())?;
    let mut v = Vec::new();
    v.try_reserve_exact(n).map_err(|_| refused())?;
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_proc_fields() {
        assert_eq!(
            kib_field(
                "MemTotal: 10 kB\nMemAvailable:    2048 kB\n",
                "MemAvailable:"
            ),
            Some(2 << 20)
        );
        assert_eq!(kib_field("MemTotal: 10 kB\n", "MemAvailable:"), None);
    }

    #[test]
    fn refuses_what_cannot_fit_and_names_it() {
        // 2^62 bytes exceed any machine: refused up front, with the estimate and the limit.
        let e = try_vec::<u64>(1 << 59, || "a test buffer".into()).unwrap_err();
        match &e {
            Error::TooLarge {
                what,
                estimate,
                limit,
                ..
            } => {
                assert_eq!(what, "a test buffer");
                assert_eq!(*estimate, 1 << 62);
                assert!(*limit < *estimate);
            }
            other => panic!("{other:?}"),
        }
        assert!(
            e.to_string().contains(&format!("{} bytes", 1u64 << 62)),
            "{e}"
        );
        // an estimate that saturates stays refused
        assert!(try_vec::<[u8; 64]>(u64::MAX, || "x".into()).is_err());
        let v = try_vec::<u64>(1000, || "small".into()).unwrap();
        assert_eq!((v.len(), v.capacity()), (0, 1000));
    }
}
