//! The CPU time and peak memory of this process (what a cluster user sizes an array with).

use serde::{Deserialize, Serialize};

/// Resource use of the process so far.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Usage {
    /// User plus system CPU time of the process and its finished threads, seconds.
    pub cpu_s: f64,
    /// Peak resident memory of the process, MiB.
    pub peak_rss_mib: f64,
}

impl Usage {
    /// The process's usage so far (`getrusage(RUSAGE_SELF)`); `None` where the call fails.
    pub fn now() -> Option<Usage> {
        // SAFETY: getrusage writes one plain C struct, which we zero-initialise first.
        let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
        if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut ru) } != 0 {
            return None;
        }
        let secs = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
        // Linux reports ru_maxrss in KiB, macOS in bytes.
        let kib = if cfg!(target_os = "macos") {
            ru.ru_maxrss as f64 / 1024.0
        } else {
            ru.ru_maxrss as f64
        };
        Some(Usage {
            cpu_s: secs(ru.ru_utime) + secs(ru.ru_stime),
            peak_rss_mib: kib / 1024.0,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_time_grows_with_work_and_memory_is_positive() {
        let a = Usage::now().unwrap();
        // About 0.05 s of arithmetic the optimiser cannot drop.
        let mut x = 0u64;
        let t = std::time::Instant::now();
        while t.elapsed().as_secs_f64() < 0.05 {
            x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
        }
        let b = Usage::now().unwrap();
        assert!(b.cpu_s > a.cpu_s, "{a:?} {b:?}");
        assert!(b.peak_rss_mib > 0.5, "{b:?}");
    }
}
