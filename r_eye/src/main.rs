//! R_EYE (thesis I D, chapter II): the right image's spatial network of regions.

/// The allocator of every stage process: mimalloc keeps freed pages for the next frame (the
/// system allocator hands large blocks back to the kernel and faults them in again, about a
/// tenth of an extraction) and is quicker on EYES's many small allocations. No output depends
/// on it.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;
fn main() -> std::process::ExitCode {
    l_eye::main(protocol::Side::Right)
}
