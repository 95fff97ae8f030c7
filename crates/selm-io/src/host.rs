//! The machine a run is on: its name, and what it lets a process use, read where Linux says it: the cgroup's memory
//! limit (v2 `memory.max` less `memory.current`, or v1 `memory.limit_in_bytes`), the
//! available memory (`MemAvailable` of /proc/meminfo), and the address-space limit
//! (RLIMIT_AS, from /proc/self/limits, less what the process has mapped and what each
//! worker thread's malloc arena and stack reserve). The smallest is the budget a case is
//! checked against before anything large is allocated; elsewhere (no /proc) there is none.

use selm_core::model::Budget;

/// Address space each worker thread reserves beyond the run's own data (glibc's 64 MiB
/// arena and the stack).
const PER_THREAD_RESERVE: u64 = 72 << 20;

fn read(path: &str) -> Option<String> {
    std::fs::read_to_string(path).ok()
}

/// A number of bytes from a `memory.max`-style value ("max": none).
fn limit_value(s: &str) -> Option<u64> {
    let t = s.trim();
    if t == "max" {
        return None;
    }
    t.parse::<u64>().ok().filter(|&v| v < (1u64 << 60))
}

/// The cgroup v2 limit of this process's group less its usage, or the v1 limit.
fn cgroup() -> Option<u64> {
    let rel = read("/proc/self/cgroup").and_then(|s| {
        s.lines()
            .find_map(|l| l.strip_prefix("0::").map(|p| p.trim().to_string()))
    });
    let base = match rel.as_deref() {
        Some(p) if p != "/" => format!("/sys/fs/cgroup{p}"),
        _ => "/sys/fs/cgroup".to_string(),
    };
    if let Some(max) = read(&format!("{base}/memory.max")).and_then(|s| limit_value(&s)) {
        let used = read(&format!("{base}/memory.current"))
            .and_then(|s| s.trim().parse::<u64>().ok())
            .unwrap_or(0);
        return Some(max.saturating_sub(used));
    }
    read("/sys/fs/cgroup/memory/memory.limit_in_bytes").and_then(|s| limit_value(&s))
}

/// `MemAvailable` in bytes.
fn available() -> Option<u64> {
    let m = read("/proc/meminfo")?;
    let kb: u64 = m
        .lines()
        .find_map(|l| l.strip_prefix("MemAvailable:"))?
        .split_whitespace()
        .next()?
        .parse()
        .ok()?;
    Some(kb * 1024)
}

/// The soft RLIMIT_AS less the address space already mapped and the threads' reserves.
fn address_space(threads: usize) -> Option<u64> {
    let limits = read("/proc/self/limits")?;
    let line = limits
        .lines()
        .find(|l| l.starts_with("Max address space"))?;
    let soft = line
        .trim_start_matches("Max address space")
        .split_whitespace()
        .next()?;
    let soft: u64 = soft.parse().ok()?;
    let mapped_kb: u64 = read("/proc/self/status")?
        .lines()
        .find_map(|l| l.strip_prefix("VmSize:"))?
        .split_whitespace()
        .next()?
        .parse()
        .ok()?;
    Some(
        soft.saturating_sub(mapped_kb * 1024)
            .saturating_sub(threads as u64 * PER_THREAD_RESERVE),
    )
}

/// The memory budget of a run on `threads` threads: the smallest of the limits found,
/// named by what sets it.
pub fn memory_budget(threads: usize) -> Option<Budget> {
    [
        (cgroup(), "the cgroup's memory limit"),
        (available(), "the machine's available memory (MemAvailable)"),
        (
            address_space(threads),
            "the address-space limit RLIMIT_AS (ulimit -v)",
        ),
    ]
    .into_iter()
    .filter_map(|(b, source)| {
        b.map(|bytes| Budget {
            bytes,
            source: source.to_string(),
        })
    })
    .min_by_key(|b| b.bytes)
}

/// This boot's id (/proc/sys/kernel/random/boot_id): tells a pid of this boot from one of
/// before a reboot; empty where Linux does not say it.
pub fn boot_id() -> String {
    std::fs::read_to_string("/proc/sys/kernel/random/boot_id")
        .map(|s| s.trim().to_string())
        .unwrap_or_default()
}

/// Whether process `pid` of this host and boot is known to be gone: /proc lists the
/// processes (Linux) and has no such entry. `false` where that cannot be told.
pub fn process_gone(pid: u32) -> bool {
    std::path::Path::new("/proc/self").exists()
        && !std::path::Path::new(&format!("/proc/{pid}")).exists()
}

/// The machine's name, for the record (Linux; "unknown" elsewhere).
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::fs::read_to_string("/etc/hostname"))
        .map(|s| s.trim().to_string())
        .or_else(|_| std::env::var("HOSTNAME"))
        .unwrap_or_else(|_| "unknown".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_are_read_as_bytes_or_none() {
        assert_eq!(limit_value("max\n"), None);
        assert_eq!(limit_value("1073741824\n"), Some(1 << 30));
        // cgroup v1's "unlimited"
        assert_eq!(limit_value("9223372036854771712"), None);
        // on Linux the machine's available memory is always found
        if std::path::Path::new("/proc/meminfo").exists() {
            let b = memory_budget(2).expect("a budget");
            assert!(b.bytes > 0, "{b:?}");
        }
    }
}
