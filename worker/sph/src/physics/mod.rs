//! The physics of the solver, one term a module, with the same module names
//! as the CUDA backend's `worker/cuda/kernels/physics/*.cuh`. The constants
//! here are the only place a number of the physics is written: the CUDA
//! kernels get them as NVRTC defines (`worker/cuda/src/defines.rs`), so a
//! kernel cannot disagree with the CPU.
//!
//! Each term is a set of small functions on scalars that do exactly the
//! arithmetic of the stage loops (`cpu/dc.rs`, `cpu/hfc.rs`, `cpu/us.rs`),
//! in the same order, so that naming them changed no bit of the results.

pub mod aspirator;
pub mod conductivity;
pub mod delta_sph;
pub mod eos;
pub mod fan;
pub mod gravity;
pub mod inlet;
pub mod pressure;
pub mod sps;
pub mod switch;
pub mod timestep;
pub mod velocity_gradient;
pub mod viscosity;
pub mod wall;

use crate::wendland;

/// Ratio of specific heats of dry air (ideal gas), γ.
pub use crate::air::GAMMA;

/// Signal speed of the time-step limit, v_sig = c (1 + SIGNAL_SPEED_ALPHA α) + |v|
/// (Monaghan 1997, with β = 2 α of the artificial viscosity: 1.2 = 0.6 · 2).
pub const SIGNAL_SPEED_ALPHA: f64 = 1.2;

/// Balsara (1995) switch regulariser: f = |∇·v| / (|∇·v| + |∇×v| + ε c / h).
pub const BALSARA_EPS: f32 = 1e-4;

/// Pair singularity regulariser: 1 / (r² + η² h²) with η² = PAIR_H2_REG
/// (Monaghan 1992, η = 0.1).
pub const PAIR_H2_REG: f32 = 0.01;

/// Components of a free-slip wall's unit normal below this are dropped
/// (lattice noise ~1e-3–1e-2; a 45° edge has 0.71).
pub const SLIP_NORMAL_SNAP: f32 = 0.2;

/// Smallest density a wall's extrapolated state may take, kg/m³.
pub const WALL_RHO_FLOOR: f64 = 1e-12;

/// Lapse rates of the reference atmosphere below this (K/m) are treated as
/// isothermal (the exponential profile instead of the power law).
pub const ISOTHERMAL_LAPSE: f64 = 1e-12;

/// Smallest sound speed of the α switch's decay time τ = h/(ℓ c), m/s (a
/// particle with c = 0 would otherwise get τ = ∞ and a NaN α).
pub const SWITCH_SOUND_FLOOR: f32 = 1e-30;

/// The kernel quantities of one neighbour pair i–j that the terms share,
/// at the pair's mean smoothing length h_ij = (h_i + h_j)/2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairKernel {
    /// |r_ij|.
    pub r: f32,
    /// |r_ij|².
    pub r2: f32,
    /// h_ij.
    pub h: f32,
    /// (dW/dr)/r of the Wendland C2 kernel: ∇ᵢW = r_ij · fw.
    pub fw: f32,
    /// 1 / (r² + η² h²), η² = [`PAIR_H2_REG`].
    pub inv_r2e: f32,
}

impl PairKernel {
    /// The pair at distance² r2 (inside the support, r2 > 0) and h_ij.
    #[inline]
    pub fn new(r2: f32, h: f32) -> PairKernel {
        let r = r2.sqrt();
        let (_, fw) = wendland::w_and_grad(r, 1.0 / h);
        PairKernel {
            r,
            r2,
            h,
            fw,
            inv_r2e: 1.0 / (r2 + PAIR_H2_REG * h * h),
        }
    }
}

/// The mean (a + b)/2 of a pair's two values.
#[inline]
pub fn mean(a: f32, b: f32) -> f32 {
    0.5 * (a + b)
}

/// 1/ρ̄ᵢⱼ = 1/((ρᵢ + ρⱼ)/2).
#[inline]
pub fn inv_mean(a: f32, b: f32) -> f32 {
    1.0 / mean(a, b)
}
