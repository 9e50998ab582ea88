//! Handing freed heap memory back to the operating system.

/// Returns the heap memory freed so far to the operating system where the allocator keeps
/// it: glibc's `malloc_trim(0)`, which also releases free pages inside its arenas;
/// nothing on other platforms. Why: glibc keeps what a thread freed in that thread's
/// arena, and a large mesh's next big allocations (a factor, a Lanczos basis) then come
/// on top of it instead of into it. Measured at 1.77M vertices, spectral `segment`: after
/// the fill-reducing ordering (peak RSS 1,839,064 -> 1,693,228 KiB) and after the
/// eigensolver's factorisation (1,489,564 -> 1,409,040 KiB). Costs a walk over the
/// allocator's free lists: call it after large frees, not on a hot path.
pub fn release_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: malloc_trim only returns free pages of the allocator's arenas to the
    // system; it is thread-safe and touches no live allocation.
    unsafe {
        libc::malloc_trim(0);
    }
}
