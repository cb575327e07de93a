//! Allocator tuning for training on the CPU.
//!
//! A training step allocates and frees hundreds of multi-megabyte tensors. glibc serves large
//! blocks with `mmap` and gives freed heap tops back to the kernel, so every step pays page
//! faults for memory it just released (about 15% of the step's cycles, measured with `perf`
//! on the PSPNet step). Keeping freed memory in the heap removes most of them.

/// Keeps freed memory inside the process (glibc: serve blocks up to 32 MiB from the heap, the
/// largest `mallopt` allows, and never trim the heap top). Call once at start-up of a training
/// or benchmark process. Costs resident memory (the heap keeps its high-water mark) in exchange
/// for fewer page faults. Returns whether the settings were applied (false on other platforms).
pub fn tune_allocator() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        extern "C" {
            fn mallopt(param: i32, value: i32) -> i32;
        }
        const M_TRIM_THRESHOLD: i32 = -1;
        const M_TOP_PAD: i32 = -2;
        const M_MMAP_THRESHOLD: i32 = -3;
        // SAFETY: mallopt only changes allocator parameters; valid from any thread.
        unsafe {
            let a = mallopt(M_MMAP_THRESHOLD, 32 << 20);
            let b = mallopt(M_TRIM_THRESHOLD, i32::MAX);
            let c = mallopt(M_TOP_PAD, 64 << 20);
            a == 1 && b == 1 && c == 1
        }
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        false
    }
}
