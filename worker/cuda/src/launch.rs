//! Launch geometry and argument types shared by the stage wrappers.

use cudarc::driver::LaunchConfig;

/// Threads per block of the one-particle-per-thread kernels (which read
/// it as blockDim).
pub const BLOCK: u32 = 256;

/// Threads per block of dc_walls: `WALL_BLOCK` of dc.cu, which sizes its
/// shared memory by it (passed by crate::defines).
pub const WALL_BLOCK: u32 = 128;

/// Threads per block of hfc_rates: `HFC_BLOCK` of hfc.cu, which sizes its
/// shared memory by it (passed by crate::defines).
pub const HFC_BLOCK: u32 = 128;

/// Threads per block of tr_sample: `TR_BLOCK` of tracers.cu, which sizes
/// its shared memory by it (passed by crate::defines).
pub const TR_BLOCK: u32 = 128;

/// Entries of a tracer lane's list in tr_sample's row walk (`TR_LIST`):
/// a point has ~75 fluid neighbours; a fuller list runs its sums over it
/// and walks on.
pub const TR_LIST: u32 = 64;

/// A 1-D launch covering `n` items with blocks of `BLOCK` threads.
pub fn cover(n: usize) -> LaunchConfig {
    cover_by(n, BLOCK)
}

/// A 1-D launch covering `n` items with blocks of `threads` (for kernels
/// whose shared memory is sized by their own block).
pub fn cover_by(n: usize, threads: u32) -> LaunchConfig {
    let blocks = (n as u32).div_ceil(threads).max(1);
    LaunchConfig {
        grid_dim: (blocks, 1, 1),
        block_dim: (threads, 1, 1),
        shared_mem_bytes: 0,
    }
}
