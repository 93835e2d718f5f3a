//! Allocator settings for the numeric hot paths.
//!
//! A forward pass of the Q-network allocates and frees a few hundred kilobytes of tensors. With
//! glibc's defaults, freed memory at the top of the heap beyond 128 KiB is handed back to the
//! OS at once, so the next pass grows the heap again and page-faults every page of it: measured
//! on this project's machine, a batch-1 forward at F = 8 takes 1.16 ms that way and 0.83 ms when
//! the memory is kept (16 `brk` calls per pass, against none), and a 64-window training step
//! 446 ms against 374 ms. [`keep_freed_memory`] raises the two thresholds once at start.

/// Makes glibc's malloc keep up to 64 MiB of freed memory for reuse (instead of trimming the
/// heap at 128 KiB) and serve blocks below 32 MiB from the heap (instead of a fresh `mmap` per
/// block above a dynamic threshold). Call once at start, before the hot loops; a no-op on other
/// C libraries and systems, whose allocators keep their own counsel. The cost is resident
/// memory: up to 64 MiB more may stay mapped after a burst (the console stays far below it).
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes two malloc tunables; it is safe to call at any time from any
    // thread (glibc takes its arena lock), and both values are in range.
    unsafe {
        libc::mallopt(libc::M_TRIM_THRESHOLD, 64 << 20);
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
    }
}
