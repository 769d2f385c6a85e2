//! How the process's C heap treats the scene build's large arrays.
//!
//! glibc's allocator gives every block above its mmap threshold (at most
//! 32 MiB) a mapping of its own and unmaps it when it is freed, so each of
//! a large scene's big arrays (the subdivision's levels, the primitives,
//! their boxes, PLOC's buffers, the collapse's cost table, the BVH) comes
//! from fresh pages that the kernel faults in and zeroes one at a time,
//! although most of them could reuse the memory of one freed just before:
//! on Spot at level 6 (1.5 M triangles) that is 1 GB of pages for a peak
//! of 560 MB, about a third of the set-up's time (docs/performance.md,
//! "BVH build"). So every block comes from glibc's heap, whose freed
//! memory is reused, and nothing is given back while the scene is built;
//! afterwards the free memory goes back to the system. Elsewhere than
//! glibc, nothing changes.

/// Serve every block from the heap and keep freed memory for reuse. Call
/// before any thread is started.
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt sets two of glibc's allocator parameters from plain
    // integers and reads or writes no memory of ours. glibc asks that it
    // not race with other allocations (it is "MT-Unsafe init"); main calls
    // this first, while the process has one thread. Blocks too large for
    // a thread's arena without mmap are served by the main arena (glibc
    // retries there), so no allocation fails for want of mmap.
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
