//! The memory check made before a command allocates a batch whose size the user chose
//! (`bench --instances`, `conform --instances`): a count this machine cannot hold is refused
//! with the limit, instead of aborting on allocation or waking the out-of-memory killer.

use crate::error::{Error, Result};

/// What is assumed available where `/proc/meminfo` cannot be read: 4 GiB.
const FALLBACK_AVAILABLE: u64 = 4 << 30;

/// Bytes this machine can give now: `MemAvailable` of `/proc/meminfo`, else 4 GiB.
pub fn available_bytes() -> u64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|text| mem_available(&text))
        .unwrap_or(FALLBACK_AVAILABLE)
}

/// `MemAvailable` of a `/proc/meminfo` text, in bytes.
fn mem_available(meminfo: &str) -> Option<u64> {
    let line = meminfo.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

/// Refuses `count` instances of `per_instance` bytes each when they need more than half the
/// memory available (the rest is the system's and other programs'), naming `flag`, the need,
/// the limit and the most instances that fit.
pub fn refuse_beyond_memory(flag: &str, count: usize, per_instance: u64) -> Result<()> {
    let limit = available_bytes() / 2;
    let need = (count as u128) * (per_instance.max(1) as u128);
    if need <= limit as u128 {
        return Ok(());
    }
    let fits = limit / per_instance.max(1);
    Err(Error::Invalid(format!(
        "{flag} {count} needs ~{} of memory ({per_instance} bytes per instance), more than the limit of {} (half of the {} this machine has available): at most {fits} instances",
        gib(need as f64),
        gib(limit as f64),
        gib(available_bytes() as f64),
    )))
}

fn gib(bytes: f64) -> String {
    format!("{:.1} GiB", bytes / (1u64 << 30) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mem_available_is_read_in_bytes() {
        let text = "MemTotal:       24000000 kB\nMemAvailable:   1000 kB\n";
        assert_eq!(mem_available(text), Some(1_024_000));
        assert_eq!(mem_available("MemTotal: 5 kB\n"), None);
    }

    #[test]
    fn a_count_beyond_memory_is_refused_with_the_limit() {
        let e = refuse_beyond_memory("--instances", 100_000_000_000, 1000).unwrap_err();
        let m = e.to_string();
        assert!(m.starts_with("--instances 100000000000 needs ~"), "{m}");
        assert!(m.contains("at most "), "{m}");
        assert!(refuse_beyond_memory("--instances", 10, 1000).is_ok());
    }
}
