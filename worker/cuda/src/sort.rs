//! SP on the device: counting sort of the particles by cell. Count per
//! cell (with each particle's rank inside its cell), exclusive prefix sum
//! of the counts (cell starts; cell ends are the next start), the order
//! array (new position → old index), then each field is gathered through
//! it into one scratch buffer that is swapped in.

use crate::device::Gpu;
use crate::error::CudaError;
use crate::launch::{GridArg, cover};
use cudarc::driver::{CudaSlice, LaunchConfig, PushKernelArg};

/// Items one `scan_blocks` block handles (SCAN_ITEMS in sp.cu).
const SCAN_ITEMS: usize = 4096;
const SCAN_THREADS: u32 = 1024;

pub struct CellSort {
    pub grid: GridArg,
    /// Cell of each particle (before the reorder).
    pub cell: CudaSlice<u32>,
    pub rank: CudaSlice<u32>,
    /// order[new] = old.
    pub order: CudaSlice<u32>,
    /// Counts per cell, n_cells + 2 entries (the dead cell, and a zero so
    /// that the scan's last entry is the total).
    count: CudaSlice<u32>,
    /// Exclusive prefix sum of `count`: cell c holds sorted positions
    /// cell_start[c] .. cell_start[c + 1].
    pub cell_start: CudaSlice<u32>,
    /// Block sums of each scan level; the last has one entry.
    levels: Vec<CudaSlice<u32>>,
}

impl CellSort {
    pub fn new(gpu: &Gpu, n: usize, grid: GridArg) -> Result<Self, CudaError> {
        let s = &gpu.stream;
        let alloc = |len: usize, what: &str| {
            s.alloc_zeros::<u32>(len.max(1))
                .map_err(CudaError::driver(format!("allocate {what}")))
        };
        let m = grid.n_cells as usize + 2;
        // One buffer of block sums per scan level, down to a single sum.
        let mut levels = Vec::new();
        let mut len = m;
        loop {
            len = len.div_ceil(SCAN_ITEMS);
            levels.push(alloc(len, "scan block sums")?);
            if len == 1 {
                break;
            }
        }
        Ok(Self {
            grid,
            cell: alloc(n, "cell index")?,
            rank: alloc(n, "cell rank")?,
            order: alloc(n, "sort order")?,
            count: alloc(m, "cell counts")?,
            cell_start: alloc(m, "cell starts")?,
            levels,
        })
    }

    /// Device bytes held, for the memory report.
    pub fn bytes(&self) -> usize {
        self.cell.num_bytes()
            + self.rank.num_bytes()
            + self.order.num_bytes()
            + self.count.num_bytes()
            + self.cell_start.num_bytes()
            + self.levels.iter().map(|l| l.num_bytes()).sum::<usize>()
    }

    /// Count, scan and order: after this `order` and `cell_start` describe
    /// the sorted state (the fields themselves are gathered by the caller).
    pub fn build(
        &mut self,
        gpu: &Gpu,
        n: usize,
        x: &CudaSlice<f32>,
        y: &CudaSlice<f32>,
        z: &CudaSlice<f32>,
        kind: &CudaSlice<u8>,
    ) -> Result<(), CudaError> {
        let s = &gpu.stream;
        s.memset_zeros(&mut self.count)
            .map_err(CudaError::driver("clear cell counts"))?;
        let ni = n as i32;
        // SAFETY: argument list matches sp_count's signature; buffers hold n items.
        unsafe {
            s.launch_builder(gpu.func("sp_count")?)
                .arg(&ni)
                .arg(x)
                .arg(y)
                .arg(z)
                .arg(kind)
                .arg(&self.grid)
                .arg(&mut self.cell)
                .arg(&mut self.rank)
                .arg(&mut self.count)
                .launch(cover(n))
        }
        .map_err(CudaError::driver("launch sp_count"))?;
        let m = self.grid.n_cells as usize + 2;
        scan(gpu, &self.count, &mut self.cell_start, m, &mut self.levels)?;
        // SAFETY: argument list matches sp_order.
        unsafe {
            s.launch_builder(gpu.func("sp_order")?)
                .arg(&ni)
                .arg(&self.cell)
                .arg(&self.rank)
                .arg(&self.cell_start)
                .arg(&mut self.order)
                .launch(cover(n))
        }
        .map_err(CudaError::driver("launch sp_order"))?;
        Ok(())
    }
}

/// Exclusive prefix sum of `input[..len]` into `out`, by levels of
/// `SCAN_ITEMS`: scan blocks, scan the block sums (in place, recursively),
/// add them back.
fn scan(
    gpu: &Gpu,
    input: &CudaSlice<u32>,
    out: &mut CudaSlice<u32>,
    len: usize,
    levels: &mut [CudaSlice<u32>],
) -> Result<(), CudaError> {
    let s = &gpu.stream;
    let li = len as i32;
    let (sums, rest) = levels
        .split_first_mut()
        .ok_or_else(|| CudaError::Invalid("scan levels exhausted".into()))?;
    // SAFETY: argument list matches scan_blocks; `sums` holds one entry
    // per block.
    unsafe {
        s.launch_builder(gpu.func("scan_blocks")?)
            .arg(&li)
            .arg(input)
            .arg(&mut *out)
            .arg(&mut *sums)
            .launch(scan_cfg(len))
    }
    .map_err(CudaError::driver("launch scan_blocks"))?;
    let blocks = len.div_ceil(SCAN_ITEMS);
    if blocks > 1 {
        scan_in_place(gpu, sums, blocks, rest)?;
        // SAFETY: argument list matches scan_add; `sums` has one entry per block.
        unsafe {
            s.launch_builder(gpu.func("scan_add")?)
                .arg(&li)
                .arg(out)
                .arg(&*sums)
                .launch(cover(len))
        }
        .map_err(CudaError::driver("launch scan_add"))?;
    }
    Ok(())
}

fn scan_in_place(
    gpu: &Gpu,
    data: &mut CudaSlice<u32>,
    len: usize,
    levels: &mut [CudaSlice<u32>],
) -> Result<(), CudaError> {
    let s = &gpu.stream;
    let li = len as i32;
    let (sums, rest) = levels
        .split_first_mut()
        .ok_or_else(|| CudaError::Invalid("scan levels exhausted".into()))?;
    // SAFETY: argument list matches scan_blocks_inplace.
    unsafe {
        s.launch_builder(gpu.func("scan_blocks_inplace")?)
            .arg(&li)
            .arg(&mut *data)
            .arg(&mut *sums)
            .launch(scan_cfg(len))
    }
    .map_err(CudaError::driver("launch scan_blocks_inplace"))?;
    let blocks = len.div_ceil(SCAN_ITEMS);
    if blocks > 1 {
        scan_in_place(gpu, sums, blocks, rest)?;
        // SAFETY: argument list matches scan_add.
        unsafe {
            s.launch_builder(gpu.func("scan_add")?)
                .arg(&li)
                .arg(data)
                .arg(&*sums)
                .launch(cover(len))
        }
        .map_err(CudaError::driver("launch scan_add"))?;
    }
    Ok(())
}

fn scan_cfg(len: usize) -> LaunchConfig {
    LaunchConfig {
        grid_dim: (len.div_ceil(SCAN_ITEMS) as u32, 1, 1),
        block_dim: (SCAN_THREADS, 1, 1),
        shared_mem_bytes: 0,
    }
}
