//! The turbulence statistics on the device (`kernels/stats.cu`): the
//! sample points and their running sums stay there for the whole run;
//! `stats_accumulate` adds one sample per point after HFC; the sums come
//! back only when the driver reads them (checkpoints, the end).

use std::sync::Arc;

use aerosph_sph::stats::StatsSums;
use cudarc::driver::{CudaSlice, CudaStream, PushKernelArg};

use crate::device::Gpu;
use crate::error::CudaError;
use crate::launch::cover;
use crate::params::StatePtrs;
use crate::params::{GridArg, PhysArg};

/// The points (x, y, z interleaved) and their words on the device; no
/// buffers for an empty set.
pub struct DeviceStats {
    n: usize,
    /// The points' host copy, for `read`.
    points: Vec<[f32; 3]>,
    bufs: Option<(CudaSlice<f32>, CudaSlice<f64>)>,
}

impl DeviceStats {
    pub fn load(s: &Arc<CudaStream>, sums: &StatsSums) -> Result<DeviceStats, CudaError> {
        sums.validate()
            .map_err(|e| CudaError::Invalid(e.to_string()))?;
        let n = sums.len();
        if n == 0 {
            return Ok(DeviceStats {
                n,
                points: Vec::new(),
                bufs: None,
            });
        }
        let points: Vec<f32> = sums.points.iter().flatten().copied().collect();
        let p = s
            .clone_htod(&points)
            .map_err(CudaError::driver("upload the statistics' points"))?;
        let w = s
            .clone_htod(&sums.sums)
            .map_err(CudaError::driver("upload the statistics' sums"))?;
        Ok(DeviceStats {
            n,
            points: sums.points.clone(),
            bufs: Some((p, w)),
        })
    }

    /// Device bytes held.
    pub fn bytes(&self) -> usize {
        self.bufs
            .as_ref()
            .map_or(0, |(p, w)| p.num_bytes() + w.num_bytes())
    }

    /// One sample at every point from the state `ptrs` over SP's grid.
    pub fn sample(
        &mut self,
        gpu: &Gpu,
        ptrs: &StatePtrs,
        grid: &GridArg,
        phys: &PhysArg,
        cell_start: &CudaSlice<u32>,
    ) -> Result<(), CudaError> {
        let Some((points, sums)) = &mut self.bufs else {
            return Ok(());
        };
        let n = self.n as i32;
        let s = &gpu.stream;
        // SAFETY: argument list matches stats_accumulate; `points` holds
        // 3 n floats and `sums` STATS_WORDS n doubles.
        unsafe {
            s.launch_builder(gpu.func("stats_accumulate")?)
                .arg(&n)
                .arg(ptrs)
                .arg(grid)
                .arg(phys)
                .arg(cell_start)
                .arg(&*points)
                .arg(sums)
                .launch(cover(self.n))
        }
        .map_err(CudaError::driver("launch stats_accumulate"))?;
        Ok(())
    }

    /// The points and sums as of the work queued so far (waits for it).
    pub fn read(&self, s: &Arc<CudaStream>, out: &mut StatsSums) -> Result<(), CudaError> {
        out.points.clone_from(&self.points);
        match &self.bufs {
            Some((_, sums)) => {
                out.sums = s
                    .clone_dtoh(sums)
                    .map_err(CudaError::driver("download the statistics' sums"))?;
            }
            None => out.sums.clear(),
        }
        Ok(())
    }
}
