//! The heap of a fusion (no thesis section: an engineering note): mimalloc, asked for
//! alignment only where the word's is not enough, without transparent huge pages.
//!
//! A fusion allocates and frees many small evaluations; mimalloc hands freed pages back to the
//! kernel after a short delay and faults them in again. Where its arenas are backed by
//! transparent huge pages (mimalloc asks for them with `madvise`, and some kernels give them
//! unasked), each such fault zeroes 2 MiB: on Cones at block 4 a fifth of the fusion's time was
//! the kernel clearing pages (0.55 s of system time, 1 900 faults), and the peak RSS was 93 MiB.
//! With them off, 0.05 s and 68 MiB (bench/README.md). Nothing the fusion computes depends on it.

/// Turns transparent huge pages off for this process, for the pages it faults in from now on
/// (Linux; elsewhere nothing). Call it first in `main` of a program that fuses.
pub fn without_huge_pages() {
    #[cfg(target_os = "linux")]
    // SAFETY: PR_SET_THP_DISABLE takes plain integer arguments and touches no memory of ours.
    unsafe {
        // A kernel without the option refuses it; the fusion is the same, only slower.
        let _ = libc::prctl(libc::PR_SET_THP_DISABLE, 1, 0, 0, 0);
    }
}

/// mimalloc as the global allocator, for the programs that fuse (`eyes`, and the benches and
/// examples that must measure what it measures).
///
/// Unlike the `mimalloc` crate's wrapper, which asks for every block aligned
/// (`mi_malloc_aligned`), it asks for plain blocks when the word's alignment is all the layout
/// needs, as the system allocator's wrapper in `std` does: every mimalloc block is word-aligned.
/// mimalloc's aligned path serves a block from the small pages only when the free one happens to
/// be aligned, and takes its generic path (about 180 instructions) for every block larger than
/// a small one: a fusion of Cones at block 4 made 2.25 M allocations, 636 k of them that way.
pub struct Allocator;

/// The alignment of every block mimalloc hands out.
const WORD: usize = std::mem::size_of::<usize>();

// SAFETY: every method hands the layout's size (and, above the word, its alignment) to
// mimalloc's matching function, which returns a block of at least that size and alignment or
// null, as `GlobalAlloc` requires; freeing and reallocating go to mimalloc, which owns every
// block this allocator handed out.
unsafe impl std::alloc::GlobalAlloc for Allocator {
    #[inline]
    unsafe fn alloc(&self, layout: std::alloc::Layout) -> *mut u8 {
        // SAFETY: plain calls into mimalloc with a size and a power-of-two alignment.
        unsafe {
            if layout.align() <= WORD {
                libmimalloc_sys::mi_malloc(layout.size()) as *mut u8
            } else {
                libmimalloc_sys::mi_malloc_aligned(layout.size(), layout.align()) as *mut u8
            }
        }
    }

    #[inline]
    unsafe fn alloc_zeroed(&self, layout: std::alloc::Layout) -> *mut u8 {
        // SAFETY: as `alloc`.
        unsafe {
            if layout.align() <= WORD {
                libmimalloc_sys::mi_zalloc(layout.size()) as *mut u8
            } else {
                libmimalloc_sys::mi_zalloc_aligned(layout.size(), layout.align()) as *mut u8
            }
        }
    }

    #[inline]
    unsafe fn dealloc(&self, ptr: *mut u8, _layout: std::alloc::Layout) {
        // SAFETY: `ptr` came from this allocator, that is from mimalloc.
        unsafe { libmimalloc_sys::mi_free(ptr as *mut std::ffi::c_void) }
    }

    #[inline]
    unsafe fn realloc(&self, ptr: *mut u8, layout: std::alloc::Layout, new_size: usize) -> *mut u8 {
        // SAFETY: `ptr` came from this allocator with `layout`'s alignment, which the new block
        // keeps.
        unsafe {
            let ptr = ptr as *mut std::ffi::c_void;
            if layout.align() <= WORD {
                libmimalloc_sys::mi_realloc(ptr, new_size) as *mut u8
            } else {
                libmimalloc_sys::mi_realloc_aligned(ptr, new_size, layout.align()) as *mut u8
            }
        }
    }
}
