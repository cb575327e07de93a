//! The test-only fault hook. With `ROADLABEL_FAULT=kill@K` the process dies (abort, as a kill
//! would leave it) in the middle of its K-th atomic write, after half of the bytes reached the
//! temporary file; with `ROADLABEL_FAULT=fail@K` the K-th write fails as on a full disk
//! (ENOSPC); with `ROADLABEL_FAULT=interrupt@K` an interrupt is requested at the K-th write,
//! as if SIGINT arrived then ([`crate::interrupt`]), and the write goes on. K counts the writes of this process from 1, in the order they start. Without the
//! variable (every normal run) the hook is one relaxed atomic increment per write.
//!
//! Tests use it to show, for every K of a small run, that the rerun after the fault gives the
//! uninterrupted run's files and leaves no temporary file.

use std::io::Write;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;

/// The environment variable that arms the hook.
pub const ENV: &str = "ROADLABEL_FAULT";

/// What the hook does at its write.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fault {
    /// Abort the process half-way through the write.
    Kill(u64),
    /// Fail the write with ENOSPC.
    Fail(u64),
    /// Request an interrupt, then write.
    Interrupt(u64),
}

impl Fault {
    /// Parses `kill@K`, `fail@K` or `interrupt@K` (K >= 1).
    pub fn parse(s: &str) -> Option<Fault> {
        let (what, k) = s.trim().split_once('@')?;
        let k: u64 = k.parse().ok().filter(|&k| k >= 1)?;
        match what {
            "kill" => Some(Fault::Kill(k)),
            "fail" => Some(Fault::Fail(k)),
            "interrupt" => Some(Fault::Interrupt(k)),
            _ => None,
        }
    }
}

static WRITES: AtomicU64 = AtomicU64::new(0);

fn armed() -> Option<Fault> {
    static ARMED: OnceLock<Option<Fault>> = OnceLock::new();
    *ARMED.get_or_init(|| std::env::var(ENV).ok().as_deref().and_then(Fault::parse))
}

/// Number of atomic writes this process has started.
pub fn writes_started() -> u64 {
    WRITES.load(Ordering::Relaxed)
}

/// Called by the writer with the open temporary file before it writes `bytes`.
pub(crate) fn before_write(f: &mut std::fs::File, bytes: &[u8]) -> std::io::Result<()> {
    let n = WRITES.fetch_add(1, Ordering::Relaxed) + 1;
    match armed() {
        Some(Fault::Kill(k)) if k == n => {
            let _ = f.write_all(&bytes[..bytes.len() / 2]);
            let _ = f.sync_all();
            std::process::abort();
        }
        Some(Fault::Fail(k)) if k == n => Err(std::io::Error::from_raw_os_error(28)),
        Some(Fault::Interrupt(k)) if k == n => {
            crate::interrupt::request();
            Ok(())
        }
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_two_faults_and_refuses_the_rest() {
        assert_eq!(Fault::parse("kill@3"), Some(Fault::Kill(3)));
        assert_eq!(Fault::parse("fail@12"), Some(Fault::Fail(12)));
        assert_eq!(Fault::parse("interrupt@2"), Some(Fault::Interrupt(2)));
        for bad in ["kill@0", "kill", "stop@2", "fail@x", ""] {
            assert_eq!(Fault::parse(bad), None, "{bad}");
        }
    }
}
