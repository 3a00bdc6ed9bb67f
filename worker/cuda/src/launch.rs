//! Launch geometry and argument types shared by the stage wrappers.

use cudarc::driver::{DeviceRepr, LaunchConfig};

/// Threads per block of the one-particle-per-thread kernels (matches
/// `BLOCK` in common.cuh).
pub const BLOCK: u32 = 256;

/// A 1-D launch covering `n` items.
pub fn cover(n: usize) -> LaunchConfig {
    let blocks = (n as u32).div_ceil(BLOCK).max(1);
    LaunchConfig {
        grid_dim: (blocks, 1, 1),
        block_dim: (BLOCK, 1, 1),
        shared_mem_bytes: 0,
    }
}

/// The neighbour grid as the kernels see it (`struct Grid` in common.cuh).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridArg {
    pub ox: f32,
    pub oy: f32,
    pub oz: f32,
    pub inv_cell: f32,
    pub nx: i32,
    pub ny: i32,
    pub nz: i32,
    pub n_cells: i32,
}

// SAFETY: plain-old-data with the C layout of `struct Grid`.
unsafe impl DeviceRepr for GridArg {}
