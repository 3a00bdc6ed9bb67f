//! The tunnel's inlet density. Inflow particles move at the imposed U(z);
//! their density is not imposed but follows continuity over their moving
//! neighbours (walls left out: a wall's state is extrapolated from gas
//! that the inflow region does not have), relaxed toward the reference:
//!
//! dρᵢ/dt = Σⱼ mⱼ (vᵢ − vⱼ)·∇ᵢWᵢⱼ (+ δ-SPH) − (ρᵢ − ρ₀(zᵢ)) / τ,
//! 1/τ = U_max / (2h).
//!
//! Why: a subsonic inlet imposes velocity, not also the density. With ρ
//! pinned, the gas a building slows packs up behind the inlet without a
//! pressure rise and the tunnel gains particles until its reserve is gone
//! (bench/results/cpu-cube-inflow.md). Continuity alone lets the domain's
//! pressure level drift (an aspirator's sink is never made up), so the
//! inlet forgets a deviation from ρ₀(z) within the time a particle takes
//! to cross one kernel support at the fastest inflow speed: the level is
//! held, and the packing of the support's crossing mostly seen (the
//! characteristic count of Poinsot & Lele 1992: a subsonic inlet imposes
//! the incoming waves, the density follows the outgoing one).

/// How far upstream of the inflow's end (in smoothing lengths) an inflow
/// particle can have a gas neighbour: two supports, room for a larger h
/// on the gas side. Farther up its neighbours are inflow particles moving
/// rigidly at U(z), whose continuity sum cancels pair by pair on the
/// lattice, so its rate is taken as 0 without the walk (the walk of every
/// inflow particle cost the stadium's step 5.8 %:
/// bench/results/gpu-2026-12-22-h100-cube-inlet).
pub const GAS_REACH_H: f32 = 4.0;

/// Whether an inflow particle at `x` (smoothing length `h`) can reach the
/// gas past `inflow_end_x`, so its continuity rate is summed.
#[inline]
pub fn reaches_gas(x: f32, h: f32, inflow_end_x: f32) -> bool {
    x >= inflow_end_x - GAS_REACH_H * h
}

/// 1/τ of the relaxation: the fastest inflow speed over one support (2h).
pub fn relax_rate(max_inflow_speed_m_s: f64, h_m: f64) -> f32 {
    if max_inflow_speed_m_s > 0.0 && h_m > 0.0 {
        (max_inflow_speed_m_s / (2.0 * h_m)) as f32
    } else {
        0.0
    }
}

/// An inflow particle's density after a step of `dt` at the continuity
/// rate `drho`, relaxed toward `rho0` at `rate` (1/τ).
#[inline]
pub fn density_step(rho: f32, drho: f32, rho0: f32, rate: f32, dt: f32) -> f32 {
    rho + dt * (drho - (rho - rho0) * rate)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_inflow_within_two_supports_of_the_gas_walks() {
        assert!(reaches_gas(9.0, 0.5, 10.0));
        assert!(reaches_gas(8.0, 0.5, 10.0));
        assert!(!reaches_gas(7.9, 0.5, 10.0));
    }

    #[test]
    fn the_inlet_density_follows_continuity_and_forgets_its_deviation() {
        // 10 m/s over a support of 2.6 m: τ = 0.26 s.
        let r = relax_rate(10.0, 1.3);
        assert!((1.0 / r - 0.26).abs() < 1e-6, "{r}");
        assert_eq!(relax_rate(0.0, 1.3), 0.0);
        // No deviation: continuity only.
        assert_eq!(density_step(1.2, 0.5, 1.2, r, 0.01), 1.2 + 0.005);
        // No compression: the deviation decays at 1/τ.
        let mut rho = 1.3f32;
        let dt = 1e-3;
        for _ in 0..260 {
            rho = density_step(rho, 0.0, 1.2, r, dt);
        }
        let left = (rho - 1.2) / 0.1;
        assert!((left - (-1.0f32).exp()).abs() < 0.01, "{left}");
    }
}
