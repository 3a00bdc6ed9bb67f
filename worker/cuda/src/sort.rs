//! SP on the device: counting sort of the particles by cell, the same
//! algorithm as aerosph_sph::grid::CellGrid::sort. Histogram per cell (with
//! each particle's rank from the atomics), exclusive prefix sum of the
//! counts (cell starts; a cell's end is the next start), the order array
//! (new position → old index), each cell's few entries sorted so the order
//! is the CPU's stable one, then every persistent field gathered through
//! the order into a scratch array that is swapped in.

use crate::device::Gpu;
use crate::error::CudaError;
use crate::launch::cover;
use crate::params::GridArg;
use crate::state::DeviceState;
use cudarc::driver::{CudaSlice, CudaViewMut, LaunchConfig, PushKernelArg};

/// Items one `scan_blocks` block handles (SCAN_ITEMS in sp.cu).
const SCAN_ITEMS: usize = 4096;
const SCAN_THREADS: u32 = 1024;

/// Block sums of each level of a scan of up to `len` items; the last level
/// has one entry.
pub struct ScanLevels(pub Vec<CudaSlice<u32>>);

impl ScanLevels {
    pub fn new(gpu: &Gpu, len: usize) -> Result<Self, CudaError> {
        let mut levels = Vec::new();
        let mut l = len.max(1);
        loop {
            l = l.div_ceil(SCAN_ITEMS);
            levels.push(
                gpu.stream
                    .alloc_zeros::<u32>(l)
                    .map_err(CudaError::driver("allocate scan block sums"))?,
            );
            if l == 1 {
                break;
            }
        }
        Ok(ScanLevels(levels))
    }

    pub fn bytes(&self) -> usize {
        self.0.iter().map(|l| l.num_bytes()).sum()
    }
}

pub struct CellSort {
    pub grid: GridArg,
    /// Counts per cell, n_cells + 2 entries (the dead cell, and a zero so
    /// that the scan's last entry is the total).
    count: CudaSlice<u32>,
    /// Exclusive prefix sum of `count`: cell c holds sorted positions
    /// cell_start[c] .. cell_start[c + 1]; cell_start[n_cells] is the
    /// number of live particles.
    pub cell_start: CudaSlice<u32>,
    cell_levels: ScanLevels,
    /// For scans over the particles (dead flags).
    pub particle_levels: ScanLevels,
    capacity_cells: usize,
}

impl CellSort {
    pub fn new(gpu: &Gpu, n: usize, grid: GridArg) -> Result<Self, CudaError> {
        let m = grid.n_cells as usize + 2;
        let alloc = |len: usize, what: &str| {
            gpu.stream
                .alloc_zeros::<u32>(len.max(1))
                .map_err(CudaError::driver(format!("allocate {what}")))
        };
        Ok(Self {
            grid,
            count: alloc(m, "cell counts")?,
            cell_start: alloc(m, "cell starts")?,
            cell_levels: ScanLevels::new(gpu, m)?,
            particle_levels: ScanLevels::new(gpu, n)?,
            capacity_cells: m,
        })
    }

    /// Takes a new grid; reallocates the cell arrays only when it has more
    /// cells than any before.
    pub fn set_grid(&mut self, gpu: &Gpu, grid: GridArg) -> Result<(), CudaError> {
        let m = grid.n_cells as usize + 2;
        if m > self.capacity_cells {
            let alloc = |len: usize, what: &str| {
                gpu.stream
                    .alloc_zeros::<u32>(len)
                    .map_err(CudaError::driver(format!("allocate {what}")))
            };
            self.count = alloc(m, "cell counts")?;
            self.cell_start = alloc(m, "cell starts")?;
            self.cell_levels = ScanLevels::new(gpu, m)?;
            self.capacity_cells = m;
        }
        self.grid = grid;
        Ok(())
    }

    pub fn bytes(&self) -> usize {
        self.count.num_bytes()
            + self.cell_start.num_bytes()
            + self.cell_levels.bytes()
            + self.particle_levels.bytes()
    }

    /// The whole SP stage on `st`.
    pub fn sort(&mut self, gpu: &Gpu, st: &mut DeviceState) -> Result<(), CudaError> {
        let s = &gpu.stream;
        let n = st.n;
        let ni = n as i32;
        let m = self.grid.n_cells as usize + 2;
        let n_cells = self.grid.n_cells;
        let ptrs = st.ptrs(s);
        s.memset_zeros(&mut self.count)
            .map_err(CudaError::driver("clear cell counts"))?;
        // Scratch (all dead between US and HFC), in the n-float quarters
        // of `rates`: order = R0, cell = R1, rank = R2, dead flags = R3.
        {
            let (mut order, mut r123) = st.rates.split_at_mut(n);
            let (mut cell, mut r23) = r123.split_at_mut(n);
            let (mut rank, mut r3) = r23.split_at_mut(n);
            let (mut dead, _) = r3.split_at_mut(n);
            // SAFETY: argument list matches sp_count; every array holds n items.
            unsafe {
                s.launch_builder(gpu.func("sp_count")?)
                    .arg(&ni)
                    .arg(&ptrs)
                    .arg(&self.grid)
                    .arg(&mut cell)
                    .arg(&mut rank)
                    .arg(&mut dead)
                    .arg(&mut self.count)
                    .launch(cover(n))
            }
            .map_err(CudaError::driver("launch sp_count"))?;
            scan(
                gpu,
                &self.count,
                &mut self.cell_start,
                m,
                &mut self.cell_levels.0,
            )?;
            scan_in_place(gpu, &mut dead, n, &mut self.particle_levels.0)?;
            // SAFETY: argument list matches sp_order.
            unsafe {
                s.launch_builder(gpu.func("sp_order")?)
                    .arg(&ni)
                    .arg(&mut cell)
                    .arg(&mut rank)
                    .arg(&mut dead)
                    .arg(&self.cell_start)
                    .arg(&n_cells)
                    .arg(&mut order)
                    .launch(cover(n))
            }
            .map_err(CudaError::driver("launch sp_order"))?;
            // SAFETY: argument list matches sp_stable_cells; one thread per live cell.
            unsafe {
                s.launch_builder(gpu.func("sp_stable_cells")?)
                    .arg(&n_cells)
                    .arg(&self.cell_start)
                    .arg(&mut order)
                    .launch(cover(n_cells as usize))
            }
            .map_err(CudaError::driver("launch sp_stable_cells"))?;
        }
        self.gather_all(gpu, st)
    }

    /// Every persistent field through the order (in R0 of `rates`): the
    /// singles, h and kind/flags with `du` as the gather buffer; then the
    /// order moves to `du` and the groups are gathered with `rates` as
    /// theirs, each swapped in.
    fn gather_all(&self, gpu: &Gpu, st: &mut DeviceState) -> Result<(), CudaError> {
        let s = &gpu.stream;
        let n = st.n;
        let ni = n as i32;
        let gather = gpu.func("gather_f32")?;
        {
            let order = st.rates.slice(0..n);
            macro_rules! g {
                ($field:expr) => {{
                    // SAFETY: argument list matches gather_f32; order, source and
                    // destination hold n items.
                    unsafe {
                        s.launch_builder(gather)
                            .arg(&ni)
                            .arg(&order)
                            .arg(&$field)
                            .arg(&mut st.du)
                            .launch(cover(n))
                    }
                    .map_err(CudaError::driver("launch gather_f32"))?;
                    std::mem::swap(&mut $field, &mut st.du);
                }};
            }
            g!(st.hx);
            g!(st.hy);
            g!(st.hz);
            g!(st.rho_half);
            g!(st.u_half);
            g!(st.div_v);
            g!(st.shear);
            g!(st.vort);
            if let Some(h) = st.h.as_mut() {
                g!(*h);
            }
            // SAFETY: argument lists match gather_kind_flags / unpack_kind_flags.
            unsafe {
                s.launch_builder(gpu.func("gather_kind_flags")?)
                    .arg(&ni)
                    .arg(&order)
                    .arg(&st.kind)
                    .arg(&st.flags)
                    .arg(&mut st.du)
                    .launch(cover(n))
            }
            .map_err(CudaError::driver("launch gather_kind_flags"))?;
            unsafe {
                s.launch_builder(gpu.func("unpack_kind_flags")?)
                    .arg(&ni)
                    .arg(&st.du)
                    .arg(&mut st.kind)
                    .arg(&mut st.flags)
                    .launch(cover(n))
            }
            .map_err(CudaError::driver("launch unpack_kind_flags"))?;
            s.memcpy_dtod(&order, &mut st.du)
                .map_err(CudaError::driver("move the sort order"))?;
        }
        // The groups (state.rs GROUPS). The whole of aux travels, id with
        // it; its fb, nu and rho_pert are rewritten by DC before anyone
        // reads them. What `rates` holds afterwards is garbage: the rates
        // are rewritten (DC for walls, HFC for the rest) before US.
        let gather4 = gpu.func("gather_group")?;
        for group in [&mut st.pos, &mut st.vel, &mut st.th, &mut st.aux] {
            // SAFETY: argument list matches gather_group; the group and the
            // scratch hold 4 n floats, the order n.
            unsafe {
                s.launch_builder(gather4)
                    .arg(&ni)
                    .arg(&st.du)
                    .arg(&*group)
                    .arg(&mut st.rates)
                    .launch(cover(n))
            }
            .map_err(CudaError::driver("launch gather_group"))?;
            std::mem::swap(group, &mut st.rates);
        }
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
    // SAFETY: argument list matches scan_blocks; `sums` holds one entry per block.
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
        scan_in_place_u32(gpu, sums, blocks, rest)?;
        add_offsets(gpu, out, sums, len)?;
    }
    Ok(())
}

/// In-place exclusive scan of u32 values stored in an f32 array (the
/// kernels see only bits).
pub fn scan_in_place(
    gpu: &Gpu,
    data: &mut CudaViewMut<'_, f32>,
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
        scan_in_place_u32(gpu, sums, blocks, rest)?;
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

fn scan_in_place_u32(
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
        scan_in_place_u32(gpu, sums, blocks, rest)?;
        add_offsets(gpu, data, sums, len)?;
    }
    Ok(())
}

fn add_offsets(
    gpu: &Gpu,
    data: &mut CudaSlice<u32>,
    sums: &CudaSlice<u32>,
    len: usize,
) -> Result<(), CudaError> {
    let li = len as i32;
    // SAFETY: argument list matches scan_add; `sums` has one entry per block.
    unsafe {
        gpu.stream
            .launch_builder(gpu.func("scan_add")?)
            .arg(&li)
            .arg(data)
            .arg(sums)
            .launch(cover(len))
    }
    .map_err(CudaError::driver("launch scan_add"))?;
    Ok(())
}

fn scan_cfg(len: usize) -> LaunchConfig {
    LaunchConfig {
        grid_dim: (len.div_ceil(SCAN_ITEMS).max(1) as u32, 1, 1),
        block_dim: (SCAN_THREADS, 1, 1),
        shared_mem_bytes: 0,
    }
}
