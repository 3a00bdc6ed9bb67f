//! The passive tracers on the device (`kernels/tracers.cu`): their arrays
//! stay there from `tracers_upload` to the end of the run; `tr_sample`
//! runs between HFC and US, `tr_predict` after US, and only
//! `tracers_download` copies them back (snapshots, checkpoints, the end).
//! The argument structs here have the C layout of `TrRelease`, `TrState`
//! and `TrStep` (sizes checked by tests/host/tracers.cpp and below).

use std::sync::Arc;

use aerosph_sph::config::SimConfig;
use aerosph_sph::tracers::advance::{Bounds, offsets};
use aerosph_sph::tracers::{TracerConfig, TracerSet, TracerState, status};
use cudarc::driver::{CudaSlice, CudaStream, DevicePtr, DeviceRepr, PushKernelArg};
use rayon::slice::ParallelSliceMut;

use crate::device::Gpu;
use crate::error::CudaError;
use crate::launch::{TR_BLOCK, cover, cover_by};
use crate::params::{GridArg, PhysArg, StatePtrs};

/// `struct TrRelease`: one release as both stages read it.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrReleaseArg {
    pub start_s: f64,
    pub end_s: f64,
    pub min: [f32; 3],
    pub max: [f32; 3],
    pub to_wind: [f32; 2],
    pub settling: f32,
    pub active: f32,
    pub count: u32,
    /// The release's first global tracer id (`advance::offsets`).
    pub offset: u32,
    pub diffusion: i32,
    pub pad: i32,
}

// SAFETY: f64, f32, u32 and i32 in the C layout of `struct TrRelease`, no
// padding (72 bytes).
unsafe impl DeviceRepr for TrReleaseArg {}

/// `struct TrState`: the device address of every tracer array.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrStateArg {
    pub x: u64,
    pub y: u64,
    pub z: u64,
    pub sx: u64,
    pub sy: u64,
    pub sz: u64,
    pub kx: u64,
    pub ky: u64,
    pub kz: u64,
    pub age: u64,
    pub release: u64,
    pub status: u64,
}

// SAFETY: twelve device addresses, the C layout of `struct TrState`.
unsafe impl DeviceRepr for TrStateArg {}

/// `struct TrStep`: what every tracer of one sample stage shares.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrStepArg {
    pub time: f64,
    /// The pending predictor's dt (0: nothing to correct).
    pub dt: f64,
    pub step: u64,
    pub seed: u32,
    pub deposit_radius: f32,
}

// SAFETY: f64, u64, u32 and f32 in the C layout of `struct TrStep`, no
// padding (32 bytes).
unsafe impl DeviceRepr for TrStepArg {}

/// The f32 arrays in `TrState` order: x y z, start, slope, age.
pub const TRACER_FLOATS: usize = 10;

/// The releases of `config` as the kernels take them.
pub fn release_args(config: &TracerConfig) -> Vec<TrReleaseArg> {
    config
        .releases
        .iter()
        .zip(offsets(config))
        .map(|(r, offset)| TrReleaseArg {
            start_s: r.start_s,
            end_s: r.end_s,
            min: r.min,
            max: r.max,
            to_wind: r.to_wind,
            settling: r.settling_speed_m_s,
            active: r.active_speed_m_s,
            count: r.count,
            offset,
            diffusion: r.turbulent_diffusion as i32,
            pad: 0,
        })
        .collect()
}

/// The f32 arrays of `s` in `TrState` order (component-split).
pub fn float_arrays(s: &TracerState) -> [Vec<f32>; TRACER_FLOATS] {
    let comp = |v: &[[f32; 3]], a: usize| v.iter().map(|p| p[a]).collect::<Vec<f32>>();
    [
        comp(&s.pos, 0),
        comp(&s.pos, 1),
        comp(&s.pos, 2),
        comp(&s.start, 0),
        comp(&s.start, 1),
        comp(&s.start, 2),
        comp(&s.slope, 0),
        comp(&s.slope, 1),
        comp(&s.slope, 2),
        s.age.clone(),
    ]
}

/// Writes `TrState`-ordered f32 arrays back into `out`'s vectors.
pub fn set_floats(f: &[Vec<f32>; TRACER_FLOATS], out: &mut TracerState) {
    let n = f[0].len();
    let join = |a: usize| {
        (0..n)
            .map(|i| [f[a][i], f[a + 1][i], f[a + 2][i]])
            .collect()
    };
    out.pos = join(0);
    out.start = join(3);
    out.slope = join(6);
    out.age.clone_from(&f[9]);
}

/// Whether `set` is one the kernels can index: every array of one length,
/// releases in range, known statuses.
pub fn check(set: &TracerSet) -> Result<(), CudaError> {
    set.config
        .validate()
        .map_err(|e| CudaError::Invalid(e.to_string()))?;
    let s = &set.state;
    let n = s.pos.len();
    let total = set.config.total();
    let lens = [
        s.start.len(),
        s.slope.len(),
        s.release.len(),
        s.age.len(),
        s.status.len(),
    ];
    if n as u64 != total || lens.iter().any(|&l| l != n) {
        return Err(CudaError::Invalid(format!(
            "tracer arrays of lengths {n} and {lens:?} for {total} tracers"
        )));
    }
    let releases = set.config.releases.len();
    if let Some(i) = s.release.iter().position(|&r| r as usize >= releases) {
        return Err(CudaError::Invalid(format!(
            "tracer {i} names release {} of {releases}",
            s.release[i]
        )));
    }
    if let Some(i) = s.status.iter().position(|&c| c > status::LEFT) {
        return Err(CudaError::Invalid(format!(
            "tracer {i} has the unknown status {}",
            s.status[i]
        )));
    }
    Ok(())
}

/// The arrays on the device; none for an empty set.
struct Buffers {
    f: Vec<CudaSlice<f32>>,
    release: CudaSlice<u16>,
    status: CudaSlice<u8>,
    releases: CudaSlice<TrReleaseArg>,
    /// The order tr_sample's threads take the tracers in (`sample_order`).
    order: CudaSlice<u32>,
}

/// The tracers by the air's cell they sit in (cells of edge `cell` from
/// `origin`, in the air's row order: x fastest, then y, then z):
/// tr_sample's thread k takes tracer `order[k]`, so the lanes of a warp
/// walk the same cells of the air (the same candidates, coalesced reads)
/// however the tracers' ids lie in space. Only the launch order changes:
/// every tracer's arithmetic is its own, so the results do not depend on
/// it (the host test launches in reverse).
pub fn sample_order(pos: &[[f32; 3]], origin: [f32; 3], cell: f32) -> Vec<u32> {
    let index = |x: f32, a: usize| -> u64 {
        let k = ((x - origin[a]) / cell).floor();
        if k.is_finite() && k > 0.0 {
            (k as u64).min(u64::from(u16::MAX))
        } else {
            0
        }
    };
    let mut keyed: Vec<(u64, u32)> = pos
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let key = (index(p[2], 2) << 32) | (index(p[1], 1) << 16) | index(p[0], 0);
            (key, i as u32)
        })
        .collect();
    keyed.par_sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// A run's tracers on the device, with what the host keeps of them: the
/// configuration, the deposition radius and the pending predictor's dt
/// (the driver hands dt to `predict`, so it needs no device read).
pub struct DeviceTracers {
    n: usize,
    config: TracerConfig,
    deposit_radius: f32,
    pending_dt: f64,
    /// The origin and edge of the cells `sample_order` sorts by: the
    /// domain's corner and the air's support (2 h).
    order_cells: ([f32; 3], f32),
    bufs: Option<Buffers>,
}

impl DeviceTracers {
    pub fn load(
        s: &Arc<CudaStream>,
        set: &TracerSet,
        config: &SimConfig,
    ) -> Result<DeviceTracers, CudaError> {
        check(set)?;
        let n = set.state.len();
        let ph = &config.physics;
        let order_cells = (config.domain.min, 2.0 * ph.h_factor * ph.filter_width_m);
        let bufs = if n == 0 {
            None
        } else {
            Some(upload(s, set, order_cells)?)
        };
        Ok(DeviceTracers {
            n,
            config: set.config.clone(),
            deposit_radius: Bounds::of(config).deposit_radius,
            pending_dt: set.state.pending_dt,
            order_cells,
            bufs,
        })
    }

    /// Device bytes held.
    pub fn bytes(&self) -> usize {
        self.bufs.as_ref().map_or(0, |b| {
            b.f.iter().map(|f| f.num_bytes()).sum::<usize>()
                + b.release.num_bytes()
                + b.status.num_bytes()
                + b.releases.num_bytes()
                + b.order.num_bytes()
        })
    }

    fn ptrs(b: &Buffers, s: &Arc<CudaStream>) -> TrStateArg {
        let f: Vec<u64> = b.f.iter().map(|a| a.device_ptr(s).0).collect();
        TrStateArg {
            x: f[0],
            y: f[1],
            z: f[2],
            sx: f[3],
            sy: f[4],
            sz: f[5],
            kx: f[6],
            ky: f[7],
            kz: f[8],
            age: f[9],
            release: b.release.device_ptr(s).0,
            status: b.status.device_ptr(s).0,
        }
    }

    /// The sample stage at the air's `time` and `step` over SP's grid
    /// (reads the air only, so a pending snapshot copy needs no fence).
    pub fn sample(
        &mut self,
        gpu: &Gpu,
        air: (&StatePtrs, &GridArg, &PhysArg, &CudaSlice<u32>),
        time: f64,
        step: u64,
    ) -> Result<(), CudaError> {
        let dt = std::mem::take(&mut self.pending_dt);
        let Some(b) = &self.bufs else {
            return Ok(());
        };
        let (ptrs, grid, phys, cell_start) = air;
        let s = &gpu.stream;
        let t = Self::ptrs(b, s);
        let arg = TrStepArg {
            time,
            dt,
            step,
            seed: self.config.seed,
            deposit_radius: self.deposit_radius,
        };
        let n = self.n as i32;
        // SAFETY: argument list matches tracers.cu tr_sample; every tracer
        // array holds n items and `releases` one per release, which every
        // tracer's release index is below (`check`); `order` is a
        // permutation of 0..n (`sample_order`).
        unsafe {
            s.launch_builder(gpu.func("tr_sample")?)
                .arg(&n)
                .arg(&t)
                .arg(&b.releases)
                .arg(&arg)
                .arg(ptrs)
                .arg(grid)
                .arg(phys)
                .arg(cell_start)
                .arg(&b.order)
                .launch(cover_by(self.n, TR_BLOCK))
        }
        .map_err(CudaError::driver("launch tr_sample"))?;
        Ok(())
    }

    /// The predictor for the step of `dt` US just took, spanning every
    /// step since the last sample stage.
    pub fn predict(&mut self, gpu: &Gpu, dt: f64) -> Result<(), CudaError> {
        self.pending_dt += dt;
        let Some(b) = &self.bufs else {
            return Ok(());
        };
        let s = &gpu.stream;
        let t = Self::ptrs(b, s);
        let n = self.n as i32;
        // The CPU's predictor steps in f32 over the whole pending step
        // (`advance::predict`).
        let dtf = self.pending_dt as f32;
        // SAFETY: argument list matches tracers.cu tr_predict (as sample).
        unsafe {
            s.launch_builder(gpu.func("tr_predict")?)
                .arg(&n)
                .arg(&t)
                .arg(&b.releases)
                .arg(&self.config.seed)
                .arg(&dtf)
                .launch(cover(self.n))
        }
        .map_err(CudaError::driver("launch tr_predict"))?;
        Ok(())
    }

    /// The tracers as of the work queued so far (waits for it); the sample
    /// order follows them to where they are now.
    pub fn read(&mut self, s: &Arc<CudaStream>, out: &mut TracerState) -> Result<(), CudaError> {
        out.pending_dt = self.pending_dt;
        let Some(b) = &self.bufs else {
            *out = TracerState {
                pending_dt: self.pending_dt,
                ..TracerState::default()
            };
            return Ok(());
        };
        let mut f: [Vec<f32>; TRACER_FLOATS] = Default::default();
        for (dst, src) in f.iter_mut().zip(&b.f) {
            *dst = s
                .clone_dtoh(src)
                .map_err(CudaError::driver("download the tracers' positions"))?;
        }
        set_floats(&f, out);
        out.release = s
            .clone_dtoh(&b.release)
            .map_err(CudaError::driver("download the tracers' releases"))?;
        out.status = s
            .clone_dtoh(&b.status)
            .map_err(CudaError::driver("download the tracers' statuses"))?;
        if let Some(b) = &mut self.bufs {
            let (origin, cell) = self.order_cells;
            s.memcpy_htod(&sample_order(&out.pos, origin, cell), &mut b.order)
                .map_err(CudaError::driver("upload the tracers' sample order"))?;
        }
        Ok(())
    }
}

fn upload(
    s: &Arc<CudaStream>,
    set: &TracerSet,
    (origin, cell): ([f32; 3], f32),
) -> Result<Buffers, CudaError> {
    let mut f = Vec::with_capacity(TRACER_FLOATS);
    for a in float_arrays(&set.state) {
        f.push(
            s.clone_htod(&a)
                .map_err(CudaError::driver("upload the tracers' positions"))?,
        );
    }
    let release = s
        .clone_htod(&set.state.release)
        .map_err(CudaError::driver("upload the tracers' releases"))?;
    let status = s
        .clone_htod(&set.state.status)
        .map_err(CudaError::driver("upload the tracers' statuses"))?;
    let releases = s
        .clone_htod(&release_args(&set.config))
        .map_err(CudaError::driver("upload the tracer releases"))?;
    let order = s
        .clone_htod(&sample_order(&set.state.pos, origin, cell))
        .map_err(CudaError::driver("upload the tracers' sample order"))?;
    Ok(Buffers {
        f,
        release,
        status,
        releases,
        order,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use aerosph_sph::tracers::Release;

    fn config() -> TracerConfig {
        let r = |count, diffusion| Release {
            min: [0.0, 1.0, 2.0],
            max: [1.0, 2.0, 3.0],
            to_wind: [0.6, 0.8],
            count,
            start_s: 0.5,
            end_s: 1.5,
            settling_speed_m_s: 0.25,
            active_speed_m_s: 0.0,
            turbulent_diffusion: diffusion,
        };
        TracerConfig {
            releases: vec![r(3, true), r(5, false)],
            seed: 9,
        }
    }

    #[test]
    fn the_sample_order_is_a_permutation_by_cell_in_row_order() {
        // A 16³ lattice of unit spacing listed in a scrambled order, cells
        // of edge 4: 64 tracers a cell.
        let mut pos = Vec::new();
        for i in 0..4096u32 {
            let j = i.wrapping_mul(2_654_435_761) % 4096;
            pos.push([(j % 16) as f32, ((j / 16) % 16) as f32, (j / 256) as f32]);
        }
        pos.push([f32::NAN, 0.0, 0.0]);
        let order = sample_order(&pos, [0.0; 3], 4.0);
        let mut seen = order.clone();
        seen.sort_unstable();
        assert!(seen.iter().enumerate().all(|(k, &i)| k == i as usize));
        let cell = |i: u32| {
            let p = pos[i as usize];
            let c = |a: usize| (p[a].max(0.0) / 4.0).floor() as u32;
            (c(2) * 4 + c(1)) * 4 + c(0)
        };
        let lattice: Vec<u32> = order.iter().copied().filter(|&i| i < 4096).collect();
        // Each run of 64 is one cell, the cells in row order.
        for (k, run) in lattice.chunks(64).enumerate() {
            assert!(run.iter().all(|&i| cell(i) == k as u32), "run {k}");
        }
    }

    #[test]
    fn the_args_have_the_sizes_of_the_c_structs() {
        // tests/host/tracers.cpp asserts the same sizes of tracers.cu's.
        assert_eq!(std::mem::size_of::<TrReleaseArg>(), 72);
        assert_eq!(std::mem::size_of::<TrStateArg>(), 96);
        assert_eq!(std::mem::size_of::<TrStepArg>(), 32);
    }

    #[test]
    fn releases_carry_their_first_id_and_switches() {
        let a = release_args(&config());
        assert_eq!(a.iter().map(|r| r.offset).collect::<Vec<_>>(), [0, 3]);
        assert_eq!(a.iter().map(|r| r.diffusion).collect::<Vec<_>>(), [1, 0]);
        assert_eq!(a[1].count, 5);
        assert_eq!(a[0].to_wind, [0.6, 0.8]);
    }

    #[test]
    fn float_arrays_round_trip_the_state() {
        let mut set = TracerSet::new(config()).unwrap();
        for (i, p) in set.state.slope.iter_mut().enumerate() {
            *p = [i as f32, -(i as f32), 0.5];
        }
        set.state.age[2] = 4.0;
        let f = float_arrays(&set.state);
        assert_eq!(f[6][3], 3.0);
        assert_eq!(f[7][3], -3.0);
        let mut back = set.state.clone();
        back.pos.clear();
        back.start.clear();
        back.slope.clear();
        back.age.clear();
        set_floats(&f, &mut back);
        assert_eq!(back, set.state);
    }

    #[test]
    fn inconsistent_sets_are_refused() {
        let good = TracerSet::new(config()).unwrap();
        assert!(check(&good).is_ok());
        let mut short = good.clone();
        short.state.age.pop();
        assert!(check(&short).is_err());
        let mut far = good.clone();
        far.state.release[1] = 2;
        let e = check(&far).unwrap_err().to_string();
        assert!(e.contains("tracer 1 names release 2"), "{e}");
        let mut odd = good;
        odd.state.status[0] = 7;
        assert!(check(&odd).is_err());
    }
}
