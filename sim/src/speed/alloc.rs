//! A global allocator for programs that run the engine: every allocation of a kilobyte or
//! more starts on a cache line (64 bytes). The particle arrays then do too, so that
//! threads owning neighbouring ranges of particles (bounds at multiples of
//! [`crate::speed::split::LINE_PARTICLES`]) never write the same line of an array, and a
//! vector load of eight values never straddles two lines; the system allocator aligns to
//! 16 bytes only. Measured on the paper's drive (docs/PERFORMANCE.md, "Arrays on cache
//! lines"): 8 % faster on two threads, 4-5 % on one, the same bits. Small allocations are
//! left as they are.
//!
//! Use:
//!
//!     #[global_allocator]
//!     static ALLOC: sim::speed::alloc::LineAligned = sim::speed::alloc::LineAligned;

// An allocator is unsafe by definition: it hands out raw memory.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};

/// The system allocator, with allocations of [`MIN_SIZE`] bytes or more aligned to 64.
#[derive(Debug, Clone, Copy, Default)]
pub struct LineAligned;

/// Size from which allocations start on a cache line.
pub const MIN_SIZE: usize = 1024;

/// The layout an allocation is made with: the same for the same request, as freeing
/// needs.
fn widened(l: Layout) -> Layout {
    if l.size() >= MIN_SIZE && l.align() < 64 {
        Layout::from_size_align(l.size(), 64).unwrap_or(l)
    } else {
        l
    }
}

// SAFETY: every block is made and freed by `System` with the layout `widened` gives for
// the caller's layout, which has the same size and an alignment at least the caller's.
unsafe impl GlobalAlloc for LineAligned {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: a widened layout has the caller's non-zero size
        unsafe { System.alloc(widened(layout)) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: as in `alloc`
        unsafe { System.alloc_zeroed(widened(layout)) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` was made by `alloc` with this layout, so widened the same way
        unsafe { System.dealloc(ptr, widened(layout)) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let old = widened(layout);
        let Ok(new) = Layout::from_size_align(new_size, layout.align()).map(widened) else {
            return std::ptr::null_mut();
        };
        if new.align() == old.align() {
            // SAFETY: `ptr` was made with `old`; the alignment is kept
            return unsafe { System.realloc(ptr, old, new_size) };
        }
        // crossing MIN_SIZE changes the alignment: move the block by hand
        // SAFETY: `new` has a non-zero size (the caller's contract for realloc)
        let moved = unsafe { System.alloc(new) };
        if !moved.is_null() {
            // SAFETY: both blocks are valid for the smaller size and do not overlap;
            // `ptr` was made with `old`
            unsafe {
                std::ptr::copy_nonoverlapping(ptr, moved, layout.size().min(new_size));
                System.dealloc(ptr, old);
            }
        }
        moved
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn large_blocks_start_on_a_line_and_keep_their_contents() {
        let a = LineAligned;
        for size in [8usize, 1000, 1024, 5000] {
            let l = Layout::from_size_align(size, 8).expect("layout");
            // SAFETY: a non-zero size; the block is written within it and freed once
            unsafe {
                let p = a.alloc(l);
                assert!(!p.is_null());
                assert!(size < MIN_SIZE || (p as usize).is_multiple_of(64), "{size}");
                for k in 0..size {
                    *p.add(k) = k as u8;
                }
                // grow across the threshold and beyond, then shrink below it
                let q = a.realloc(p, l, size * 3);
                assert!(size * 3 < MIN_SIZE || (q as usize).is_multiple_of(64));
                assert!((0..size).all(|k| *q.add(k) == k as u8));
                let l3 = Layout::from_size_align(size * 3, 8).expect("layout");
                let r = a.realloc(q, l3, 16);
                assert!((0..16.min(size)).all(|k| *r.add(k) == k as u8));
                a.dealloc(r, Layout::from_size_align(16, 8).expect("layout"));
            }
        }
    }
}
