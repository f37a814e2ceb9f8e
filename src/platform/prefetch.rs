//! Cache prefetch hints: loads the processor may start early, for code that knows which
//! memory it reads soon (the range search's stages, the camera pass's next light
//! sub-path). A hint never faults and never changes a result, whatever the address; off
//! x86_64 it compiles to nothing.

/// Size of a cache line, in bytes.
const LINE: usize = 64;

/// Hints the processor to load the cache line holding `p` (never faults, whatever `p`).
#[inline(always)]
pub fn prefetch<T>(p: *const T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch is only a hint; it never faults, whatever the address.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(p.cast::<i8>());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

/// Prefetches the first `max_lines` cache lines of `items`.
#[inline(always)]
pub fn prefetch_slice<T>(items: &[T], max_lines: usize) {
    prefetch_lines(items.as_ptr(), items.len(), max_lines);
}

/// Prefetches the first `max_lines` cache lines holding `count` items from `p`, counting
/// the partial lines at both ends (an item may straddle two lines).
#[inline(always)]
fn prefetch_lines<T>(p: *const T, count: usize, max_lines: usize) {
    let start = p as usize;
    let bytes = count * std::mem::size_of::<T>();
    if bytes == 0 {
        return;
    }
    let first = start & !(LINE - 1);
    let lines = (((start + bytes - 1) & !(LINE - 1)) - first) / LINE + 1;
    for line in 0..lines.min(max_lines) {
        prefetch(p.cast::<u8>().wrapping_add(first + line * LINE - start));
    }
}
