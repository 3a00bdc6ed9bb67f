//! The structs passed by value to the kernels, with the C layout of their
//! counterparts in `kernels/{grid,params,layout}.cuh` (`Grid`, `Phys`, `P`), and how they
//! are made from the solver's configuration.

use aerosph_sph::air::R_SPECIFIC;
use aerosph_sph::config::{DensityMode, SimConfig};
use aerosph_sph::grid::CellGrid;
use cudarc::driver::DeviceRepr;

/// `struct Grid`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GridArg {
    pub origin: [f32; 3],
    pub cell: [f32; 3],
    pub length: [f32; 3],
    pub dims: [i32; 3],
    pub periodic: [i32; 3],
    pub n_cells: i32,
}

// SAFETY: plain-old-data with the C layout of `struct Grid`.
unsafe impl DeviceRepr for GridArg {}

impl GridArg {
    /// The device grid of a configured CPU grid: the same cells, so both
    /// backends sort into the same order.
    pub fn from_cell_grid(g: &CellGrid) -> Self {
        GridArg {
            origin: g.origin,
            cell: g.cell,
            length: g.lengths,
            dims: [g.dims[0] as i32, g.dims[1] as i32, g.dims[2] as i32],
            periodic: [
                g.periodic[0] as i32,
                g.periodic[1] as i32,
                g.periodic[2] as i32,
            ],
            n_cells: g.n_cells() as i32,
        }
    }
}

/// `struct Phys`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PhysArg {
    pub ref_t0: f64,
    pub ref_p0: f64,
    pub ref_lapse: f64,
    pub ref_g: f64,
    pub ref_ground_z: f64,
    pub background_p: f64,
    pub r_specific: f64,
    pub dt_max: f64,
    pub with_ref: i32,
    pub summation: i32,
    pub continuity: i32,
    pub balsara: i32,
    pub adapt_h: i32,
    pub viscous: i32,
    pub tunnel: i32,
    pub periodic: [i32; 3],
    pub g: f32,
    pub delta: f32,
    pub alpha_min: f32,
    pub alpha_max: f32,
    pub beta_ratio: f32,
    pub decay: f32,
    pub alpha_u: f32,
    pub nu_lam: f32,
    pub cs_delta2: f32,
    pub h_factor: f32,
    pub h_const: f32,
    pub cfl: f32,
    pub force: f32,
    pub viscous_c: f32,
    pub inflow_end_x: f32,
    pub outflow_start_x: f32,
    pub dmin: [f32; 3],
    pub dmax: [f32; 3],
    pub inlet_relax_rate: f32,
    /// Explicit tail padding (the struct's size is a multiple of 8).
    pub pad: f32,
}

// SAFETY: plain-old-data with the C layout of `struct Phys`.
unsafe impl DeviceRepr for PhysArg {}

impl PhysArg {
    /// The same derived constants as the CPU stages compute (e.g. (C_s Δ)²
    /// in f32), so the kernels see bit-identical inputs.
    pub fn from_config(cfg: &SimConfig, h_const: f32) -> Self {
        let ph = &cfg.physics;
        let continuity = ph.density == DensityMode::Continuity;
        let cs_delta2 = (ph.smagorinsky * ph.filter_width_m).powi(2);
        let nu_lam = ph.kinematic_viscosity_m2_s;
        let (ref_t0, ref_p0, ref_lapse, ref_g, ref_ground_z) = match &ph.reference {
            Some(a) => (
                a.ground_temperature_k,
                a.ground_pressure_pa,
                a.lapse_rate_k_per_m,
                a.gravity_m_s2,
                a.ground_z_m,
            ),
            None => (1.0, 0.0, 0.0, 0.0, 0.0),
        };
        let (tunnel, inflow_end_x, outflow_start_x, inlet_relax_rate) = match cfg.tunnel {
            Some(t) => (1, t.inflow_end_x, t.outflow_start_x, t.inlet_relax_rate),
            None => (0, 0.0, 0.0, 0.0),
        };
        PhysArg {
            ref_t0,
            ref_p0,
            ref_lapse,
            ref_g,
            ref_ground_z,
            background_p: ph.background_pressure_pa as f64,
            r_specific: R_SPECIFIC,
            dt_max: cfg.time.dt_max_s,
            with_ref: ph.reference.is_some() as i32,
            summation: (ph.density == DensityMode::Summation) as i32,
            continuity: continuity as i32,
            balsara: ph.viscosity.balsara as i32,
            adapt_h: ph.adapt_h as i32,
            viscous: (nu_lam > 0.0 || cs_delta2 > 0.0) as i32,
            tunnel,
            periodic: [
                cfg.domain.periodic[0] as i32,
                cfg.domain.periodic[1] as i32,
                cfg.domain.periodic[2] as i32,
            ],
            g: ph.gravity_m_s2,
            delta: if continuity { ph.delta_sph } else { 0.0 },
            alpha_min: ph.viscosity.alpha_min,
            alpha_max: ph.viscosity.alpha_max,
            beta_ratio: ph.viscosity.beta_ratio,
            decay: ph.viscosity.decay,
            alpha_u: ph.conductivity,
            nu_lam,
            cs_delta2,
            h_factor: ph.h_factor,
            h_const,
            cfl: cfg.time.cfl,
            force: cfg.time.force,
            viscous_c: cfg.time.viscous,
            inflow_end_x,
            outflow_start_x,
            dmin: cfg.domain.min,
            dmax: cfg.domain.max,
            inlet_relax_rate,
            pad: 0.0,
        }
    }
}

/// `struct P`: the device address of every state array (0 for an absent
/// one: `h` when uniform).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StatePtrs {
    pub x: u64,
    pub y: u64,
    pub z: u64,
    pub vx: u64,
    pub vy: u64,
    pub vz: u64,
    pub hx: u64,
    pub hy: u64,
    pub hz: u64,
    pub rho: u64,
    pub rho_half: u64,
    pub u: u64,
    pub u_half: u64,
    pub mass: u64,
    pub h: u64,
    pub kind: u64,
    pub flags: u64,
    pub id: u64,
    pub alpha: u64,
    pub div_v: u64,
    pub shear: u64,
    pub vort: u64,
    pub p_pert: u64,
    pub rho_pert: u64,
    pub sound: u64,
    pub fb: u64,
    pub nu: u64,
    pub ax: u64,
    pub ay: u64,
    pub az: u64,
    pub drho: u64,
    pub du: u64,
}

// SAFETY: 32 device addresses, the C layout of `struct P`.
unsafe impl DeviceRepr for StatePtrs {}

/// One `struct Insert` of bc.cu.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct InsertArg {
    pub pos: [f32; 3],
    pub vel: [f32; 3],
    pub rho: f32,
    pub u: f32,
    pub mass: f32,
    pub h: f32,
}

// SAFETY: ten f32, the C layout of `struct Insert`; all-zero bits are a
// valid value.
unsafe impl DeviceRepr for InsertArg {}
unsafe impl cudarc::driver::ValidAsZeroBits for InsertArg {}

/// Words of `struct DiagResult` (176 bytes).
pub const DIAG_WORDS: usize = 22;
/// The word of `DiagResult.dt` (the step taken; the next closing kick's).
pub const DIAG_DT_WORD: usize = 18;
/// Words of `struct Partial` (144 bytes).
pub const PARTIAL_WORDS: usize = 18;
/// The US reduction's blocks and threads a block: RED_BLOCKS / RED_THREADS
/// of reductions.cuh (passed by crate::defines).
pub const RED_BLOCKS: usize = 1024;
pub const RED_THREADS: u32 = 256;

/// `struct DiagResult` read back as words.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiagWords(pub [u64; DIAG_WORDS]);

impl DiagWords {
    fn f(&self, k: usize) -> f64 {
        f64::from_bits(self.0[k])
    }
    pub fn sums(&self) -> [f64; 8] {
        std::array::from_fn(|k| self.f(k))
    }
    pub fn max_speed(&self) -> f64 {
        self.f(8)
    }
    pub fn max_mach(&self) -> f64 {
        self.f(9)
    }
    pub fn max_index(&self) -> u64 {
        self.0[11]
    }
    pub fn dt_index(&self) -> u64 {
        self.0[12]
    }
    pub fn counts(&self) -> [u64; 5] {
        std::array::from_fn(|k| self.0[13 + k])
    }
    pub fn dt(&self) -> f64 {
        self.f(DIAG_DT_WORD)
    }
    pub fn non_finite(&self) -> u32 {
        self.0[20] as u32
    }
    pub fn created(&self) -> u32 {
        (self.0[20] >> 32) as u32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_match_the_c_structs() {
        // Sizes of the kernels' structs (doubles first, no padding gaps).
        assert_eq!(std::mem::size_of::<GridArg>(), 64);
        assert_eq!(std::mem::size_of::<PhysArg>(), 200);
        assert_eq!(std::mem::size_of::<StatePtrs>(), 32 * 8);
        assert_eq!(std::mem::size_of::<InsertArg>(), 40);
        assert_eq!(DIAG_WORDS * 8, 176);
        assert_eq!(PARTIAL_WORDS * 8, 144);
    }
}
