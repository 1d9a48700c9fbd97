//! The process's memory allocator: mimalloc, called by its plain entry
//! points whenever they give the alignment asked for.
//!
//! Why not `mimalloc::MiMalloc` as it comes: its `GlobalAlloc` passes every
//! request to `mi_malloc_aligned`, whose fast path only takes blocks up to
//! 1 KiB. Anything larger (a 15 × 15 matrix, a column of a summary part)
//! took mimalloc's generic aligned path and then its over-allocation, and
//! was freed by its slow path for blocks with interior pointers: together
//! ~3 % of a fresh single-girder scenario's instructions
//! (docs/dev/perf-log.md, "the allocator's aligned path"). Every block
//! mimalloc hands out is aligned to at least a machine word, so a request
//! whose alignment is at most that goes to `mi_malloc`, `mi_zalloc` and
//! `mi_realloc`; a larger alignment (faer's SIMD buffers) keeps the aligned
//! calls. As Rust's own `System` allocator chooses between `malloc` and
//! `posix_memalign`.
//!
//! The one `unsafe` of the crate: `GlobalAlloc` is an unsafe trait, and the
//! calls are into C. Each call keeps the contract of the function it calls
//! (a pointer freed or resized is one this allocator returned).

use core::alloc::{GlobalAlloc, Layout};
use core::ffi::c_void;
use libmimalloc_sys as mi;

/// Alignment (bytes) of every block mimalloc returns from `mi_malloc`:
/// its blocks are multiples of a word and start at word boundaries.
const WORD: usize = core::mem::size_of::<usize>();

/// mimalloc, by its plain entry points where the alignment allows (see the module doc).
pub struct Allocator;

// SAFETY: every method returns what mimalloc returns for a request of at
// least `layout.size()` bytes, aligned to `layout.align()` (by the plain
// calls only when that alignment is at most a word, which all mimalloc
// blocks have), or null on failure; `dealloc` and `realloc` receive only
// pointers these methods returned, which `mi_free` and `mi_realloc` /
// `mi_realloc_aligned` accept whichever entry point allocated them.
unsafe impl GlobalAlloc for Allocator {
    #[inline]
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if layout.align() <= WORD {
            unsafe { mi::mi_malloc(layout.size()) as *mut u8 }
        } else {
            unsafe { mi::mi_malloc_aligned(layout.size(), layout.align()) as *mut u8 }
        }
    }

    #[inline]
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if layout.align() <= WORD {
            unsafe { mi::mi_zalloc(layout.size()) as *mut u8 }
        } else {
            unsafe { mi::mi_zalloc_aligned(layout.size(), layout.align()) as *mut u8 }
        }
    }

    #[inline]
    unsafe fn dealloc(&self, ptr: *mut u8, _layout: Layout) {
        unsafe { mi::mi_free(ptr as *mut c_void) }
    }

    #[inline]
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if layout.align() <= WORD {
            unsafe { mi::mi_realloc(ptr as *mut c_void, new_size) as *mut u8 }
        } else {
            unsafe { mi::mi_realloc_aligned(ptr as *mut c_void, new_size, layout.align()) as *mut u8 }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every size from one byte to 64 KiB, at every alignment from 1 to
    /// 4 KiB: the block is aligned, writable over its whole size, keeps its
    /// bytes through a resize, and zeroed memory reads zero.
    #[test]
    fn blocks_are_aligned_writable_and_keep_their_bytes() {
        let a = Allocator;
        for align in (0..=12).map(|k| 1usize << k) {
            let mut size = 1;
            while size <= 1 << 16 {
                let layout = Layout::from_size_align(size, align).expect("a valid layout");
                unsafe {
                    let p = a.alloc(layout);
                    assert!(!p.is_null() && p as usize % align == 0, "size {size}, align {align}");
                    for i in 0..size {
                        *p.add(i) = (i % 251) as u8;
                    }
                    let q = a.realloc(p, layout, 2 * size + 3);
                    assert!(!q.is_null() && q as usize % align == 0, "realloc: size {size}, align {align}");
                    assert!((0..size).all(|i| *q.add(i) == (i % 251) as u8), "realloc kept the bytes");
                    a.dealloc(q, Layout::from_size_align(2 * size + 3, align).expect("a valid layout"));
                    let z = a.alloc_zeroed(layout);
                    assert!(!z.is_null() && z as usize % align == 0, "zeroed: size {size}, align {align}");
                    assert!((0..size).all(|i| *z.add(i) == 0), "zeroed memory reads zero");
                    a.dealloc(z, layout);
                }
                size = size * 3 / 2 + 1;
            }
        }
    }
}
