//! Launch geometry and argument types shared by the stage wrappers.

use cudarc::driver::LaunchConfig;

/// Threads per block of the one-particle-per-thread kernels (matches
/// `BLOCK` in common.cuh).
pub const BLOCK: u32 = 256;

/// Threads per block of dc_walls (matches `WALL_BLOCK` in dc.cu).
pub const WALL_BLOCK: u32 = 128;

/// A 1-D launch covering `n` items.
pub fn cover(n: usize) -> LaunchConfig {
    let blocks = (n as u32).div_ceil(BLOCK).max(1);
    LaunchConfig {
        grid_dim: (blocks, 1, 1),
        block_dim: (BLOCK, 1, 1),
        shared_mem_bytes: 0,
    }
}
