//! How the process's C heap treats the scene build's large arrays.
//!
//! glibc's allocator gives every block above its mmap threshold (at most
//! 32 MiB) a mapping of its own and unmaps it when it is freed, so each of
//! a large scene's big arrays (the subdivision's levels, the primitives,
//! their boxes, PLOC's buffers, the collapse's cost table, the BVH) comes
//! from fresh pages that the kernel faults in and zeroes one at a time,
//! although most of them could reuse the memory of one freed just before:
//! on Spot at level 6 (1.5 M triangles) that is 1 GB of pages for a peak
//! of 574 MB, about a fifth of the set-up's time (docs/performance.md,
//! "BVH build"). So, for the whole process, blocks come from glibc's heap,
//! whose freed memory is reused, and the heap is not trimmed as blocks
//! are freed; once the scene is built, its free memory goes back to the
//! system, once (the render allocates little after that). Elsewhere than
//! glibc, nothing changes.

/// Serve blocks from the heap and keep freed memory for reuse. Call before
/// any thread is started.
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt sets two of glibc's allocator parameters from plain
    // integers and reads or writes no memory of ours. glibc asks that it
    // not race with other allocations (it is "MT-Unsafe init"); main calls
    // this first, while the process has one thread. No allocation fails
    // for want of mmap: a block larger than a thread arena's heap (64 MiB)
    // is still mapped on its own (glibc's fallback when no heap can hold
    // it); the scene's big arrays are allocated on the main thread, whose
    // heap grows to hold them.
    unsafe {
        libc::mallopt(libc::M_MMAP_MAX, 0);
        libc::mallopt(libc::M_TRIM_THRESHOLD, libc::c_int::MAX);
    }
}

/// Give the heap's free memory back to the system (after the scene is
/// built: the render itself allocates little).
pub fn release_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: malloc_trim takes a plain integer, touches no memory of ours
    // and is thread-safe (it locks each arena; glibc: "MT-Safe").
    unsafe {
        libc::malloc_trim(0);
    }
}
