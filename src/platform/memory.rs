//! Large buffers on transparent huge pages.
//!
//! The renderer's per-iteration buffers (light vertices, the range search's arrays) run to
//! tens of megabytes. Backed by 4 KB pages, a render's first iteration takes one page
//! fault per 4 KB (most of its cost kernel overhead, not zeroing), and reads at random
//! miss the TLB on nearly every access. Offering such a
//! buffer to the kernel for 2 MB pages before it is first touched removes both. A hint
//! only: where the kernel declines, or off Linux, nothing changes but speed.

/// Makes room for `additional` more items in `v` (no-op when there is room). A new
/// buffer is advised for huge pages before it is touched, and the items are moved over.
/// It holds a quarter more than asked for, and at least twice the old capacity (so that
/// growth stays amortised): the buffers are refilled every iteration with about as many
/// items as the last, and one sized exactly would be replaced (a fresh buffer, every page
/// of it faulted in again) whenever an iteration stores a few more than any before it.
/// Room never touched costs address space only.
pub fn reserve_huge<T>(v: &mut Vec<T>, additional: usize) {
    if v.capacity() - v.len() >= additional {
        return;
    }
    let needed = v.len() + additional;
    let want = (needed + needed / 4).max(2 * v.capacity());
    let mut fresh: Vec<T> = Vec::with_capacity(want);
    advise_huge_pages(
        fresh.as_mut_ptr().cast::<u8>(),
        want * std::mem::size_of::<T>(),
    );
    fresh.append(v);
    *v = fresh;
}

/// `madvise(MADV_HUGEPAGE)` on the 2 MB-aligned part of `[p, p + bytes)`.
fn advise_huge_pages(p: *mut u8, bytes: usize) {
    const HUGE: usize = 2 << 20;
    #[cfg(target_os = "linux")]
    {
        let start = (p as usize).next_multiple_of(HUGE);
        let end = (p as usize).saturating_add(bytes) / HUGE * HUGE;
        if end > start {
            // SAFETY: the range lies inside one live allocation of ours; MADV_HUGEPAGE
            // only changes how the kernel backs it, never its contents or validity.
            unsafe {
                libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (p, bytes, HUGE);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reserve_huge_keeps_items_and_makes_room() {
        let mut v: Vec<u64> = (0..1000).collect();
        reserve_huge(&mut v, 1 << 20);
        assert!(v.capacity() - v.len() >= 1 << 20);
        assert_eq!(v, (0..1000).collect::<Vec<u64>>());
        let cap = v.capacity();
        reserve_huge(&mut v, 10);
        assert_eq!(v.capacity(), cap, "room enough: no new buffer");
        v.extend(1000..2000);
        assert_eq!(v, (0..2000).collect::<Vec<u64>>());
        let mut empty: Vec<u8> = Vec::new();
        reserve_huge(&mut empty, 0);
        reserve_huge(&mut empty, 3);
        assert!(empty.capacity() >= 3 && empty.is_empty());
    }
}
