//! The heap of a fusion (no thesis section: an engineering note): mimalloc, without
//! transparent huge pages.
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
