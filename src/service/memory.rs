//! The RSS target: a sampler reads the process's resident set every
//! [`MemoryGuard::SAMPLE_EVERY`]; while it is above the target, new batch bodies, streams and
//! batch messages are shed with 503 / RESOURCE_EXHAUSTED before they allocate. Single solves
//! are not shed by it: their memory is bounded by the caches.
//!
//! The target defaults to three quarters of the container's memory limit (cgroup v2
//! `memory.max`, or v1 `memory.limit_in_bytes`), the rest being headroom for the batches
//! already admitted; with no limit it is off unless set. Linux only: elsewhere the RSS is
//! unknown and the guard never sheds.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

/// Turns transparent huge pages off for this whole process (`prctl(PR_SET_THP_DISABLE)`; it
/// applies to every later page fault, of mappings made before as well). mimalloc `madvise`s
/// its arenas for huge pages, and a 2 MiB page is resident as a whole once one byte of it is
/// touched: under cache churn and batches that kept 40–60 MB more resident.
/// Returns whether the kernel took it (Linux only; elsewhere nothing is done).
pub fn disable_transparent_huge_pages() -> bool {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: PR_SET_THP_DISABLE takes integer arguments only and touches no memory of ours.
        unsafe { libc::prctl(libc::PR_SET_THP_DISABLE, 1, 0, 0, 0) == 0 }
    }
    #[cfg(not(target_os = "linux"))]
    {
        false
    }
}

/// mimalloc v3's option numbers (`mi_option_e` in its `mimalloc.h`; the Rust bindings name
/// only the v2 ones).
const MI_OPTION_PURGE_DELAY: libmimalloc_sys::mi_option_t = 15;
const MI_OPTION_ARENA_PURGE_MULT: libmimalloc_sys::mi_option_t = 24;

/// Lets freed memory go back to the OS about a second after it is freed (mimalloc's purge
/// delay, 1 s, without its tenfold multiplier for arenas): a terrain map frees hundreds of MB
/// at once, and the resident set is what the memory target and the container's limit count.
/// The purge happens when the allocator next runs on some thread; [`return_freed_memory`]
/// makes sure it does. Call once, first thing in `main`.
pub fn configure_allocator() {
    // SAFETY: mi_option_set takes an option number and a value; it only stores the value.
    unsafe {
        libmimalloc_sys::mi_option_set(MI_OPTION_PURGE_DELAY, 1000);
        libmimalloc_sys::mi_option_set(MI_OPTION_ARENA_PURGE_MULT, 1);
    }
}

/// Returns the memory whose purge delay has passed to the OS (`mi_collect(false)`: collects
/// the calling thread's heap and purges expired arena memory). Cheap; the memory sampler calls
/// it every [`MemoryGuard::COLLECT_EVERY`], so memory freed by threads that then go idle (the
/// solver pool after a map) does not stay resident.
pub fn return_freed_memory() {
    // SAFETY: mi_collect has no preconditions.
    unsafe { libmimalloc_sys::mi_collect(false) }
}

/// Whether transparent huge pages are off for this process (`PR_GET_THP_DISABLE`).
pub fn transparent_huge_pages_disabled() -> bool {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: as above; the call only reads the process's flag.
        unsafe { libc::prctl(libc::PR_GET_THP_DISABLE, 0, 0, 0, 0) == 1 }
    }
    #[cfg(not(target_os = "linux"))]
    {
        false
    }
}

/// Resident set size of this process, bytes (`VmRSS` of `/proc/self/status`).
pub fn rss_bytes() -> Option<u64> {
    proc_status_kib("VmRSS:").map(|k| k * 1024)
}

/// Peak resident set size of this process, bytes (`VmHWM`).
pub fn peak_rss_bytes() -> Option<u64> {
    proc_status_kib("VmHWM:").map(|k| k * 1024)
}

fn proc_status_kib(field: &str) -> Option<u64> {
    let text = std::fs::read_to_string("/proc/self/status").ok()?;
    parse_status_kib(&text, field)
}

/// A `kB` field of a `/proc/PID/status` text (`VmRSS:`, `VmHWM:`), KiB.
pub(crate) fn parse_status_kib(text: &str, field: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with(field))?;
    line[field.len()..]
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()
}

/// The container's memory limit, bytes, when there is one.
pub fn cgroup_limit_bytes() -> Option<u64> {
    let v2 = std::fs::read_to_string("/sys/fs/cgroup/memory.max").ok();
    let v1 = || std::fs::read_to_string("/sys/fs/cgroup/memory/memory.limit_in_bytes").ok();
    parse_limit(&v2.or_else(v1)?)
}

/// `max` and the v1 "unlimited" value (2^63 rounded down to a page) mean no limit.
fn parse_limit(text: &str) -> Option<u64> {
    let v: u64 = text.trim().parse().ok()?;
    (v < 1 << 60).then_some(v)
}

/// The effective target, bytes: `flag_mib` when given (0 turns it off), else ¾ of `limit`.
pub fn resolve_target(flag_mib: Option<u64>, limit: Option<u64>) -> Option<u64> {
    match flag_mib {
        Some(0) => None,
        Some(m) => Some(m.saturating_mul(1 << 20)),
        None => limit.map(|l| l / 4 * 3),
    }
}

/// The last RSS sample against the target.
#[derive(Debug)]
pub struct MemoryGuard {
    target: Option<u64>,
    rss: AtomicU64,
}

impl MemoryGuard {
    /// How often the sampler reads the RSS.
    pub const SAMPLE_EVERY: Duration = Duration::from_millis(100);

    /// How often the sampler hands freed memory back to the OS ([`return_freed_memory`]).
    pub const COLLECT_EVERY: Duration = Duration::from_secs(1);

    /// A guard for `target` bytes (`None`: never sheds).
    pub fn new(target: Option<u64>) -> Self {
        MemoryGuard {
            target,
            rss: AtomicU64::new(rss_bytes().unwrap_or(0)),
        }
    }

    /// The target, bytes.
    pub fn target(&self) -> Option<u64> {
        self.target
    }

    /// Reads the RSS now and keeps it; returns it.
    pub fn sample(&self) -> u64 {
        let r = rss_bytes().unwrap_or(0);
        self.rss.store(r, Ordering::Relaxed);
        r
    }

    /// The last sample, bytes.
    pub fn rss(&self) -> u64 {
        self.rss.load(Ordering::Relaxed)
    }

    /// True when the last sample is above the target.
    pub fn over(&self) -> bool {
        self.target.is_some_and(|t| self.rss() > t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(target_os = "linux")]
    #[test]
    fn huge_pages_turn_off_for_the_process() {
        assert!(disable_transparent_huge_pages(), "prctl refused");
        assert!(transparent_huge_pages_disabled());
        let status = std::fs::read_to_string("/proc/self/status").unwrap();
        assert_eq!(
            parse_status_kib(&status, "THP_enabled:"),
            Some(0),
            "{status}"
        );
    }

    #[test]
    fn status_and_limits_parse() {
        let status = "Name:\tx\nVmHWM:\t  123456 kB\nVmRSS:\t   2048 kB\n";
        assert_eq!(parse_status_kib(status, "VmRSS:"), Some(2048));
        assert_eq!(parse_status_kib(status, "VmHWM:"), Some(123_456));
        assert_eq!(parse_status_kib(status, "VmSwap:"), None);
        assert_eq!(parse_limit("max\n"), None);
        assert_eq!(parse_limit("9223372036854771712\n"), None);
        assert_eq!(parse_limit("536870912\n"), Some(512 << 20));
        assert_eq!(resolve_target(None, Some(512 << 20)), Some(384 << 20));
        assert_eq!(resolve_target(None, None), None);
        assert_eq!(resolve_target(Some(0), Some(512 << 20)), None);
        assert_eq!(resolve_target(Some(200), None), Some(200 << 20));
    }

    #[test]
    fn guard_reads_this_process() {
        let rss = rss_bytes().expect("Linux /proc");
        assert!(rss > 1 << 20, "{rss}");
        assert!(peak_rss_bytes().unwrap() >= rss / 2);
        let g = MemoryGuard::new(Some(1));
        assert!(g.sample() > 0 && g.over());
        assert!(!MemoryGuard::new(None).over());
        assert!(!MemoryGuard::new(Some(u64::MAX)).over());
    }
}
