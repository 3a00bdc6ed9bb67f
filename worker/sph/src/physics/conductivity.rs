//! Artificial conductivity (Price 2008, J. Comput. Phys. 227, 10040), on
//! the perturbation pressure:
//!
//! duᵢ/dt += Σⱼ mⱼ α_u v_sig,u (uᵢ − uⱼ) / ρ̄ᵢⱼ · r̂ᵢⱼ·∇ᵢWᵢⱼ,
//! v_sig,u = √(|p'ᵢ − p'ⱼ| / ρ̄ᵢⱼ),
//!
//! with r̂ᵢⱼ·∇ᵢW = fw r. Using p' = p − p₀(z) instead of p means a
//! hydrostatic column, whose pressure differences are all p₀'s, does not
//! conduct. Parameter: α_u (`Physics::conductivity`); between moving
//! particles only.

/// The pair's conduction rate of uᵢ.
#[inline]
pub fn rate(
    alpha_u: f32,
    mj: f32,
    p_pert: [f32; 2],
    u: [f32; 2],
    inv_mean_rho: f32,
    k: &super::PairKernel,
) -> f32 {
    let vsig = ((p_pert[0] - p_pert[1]).abs() * inv_mean_rho).sqrt();
    mj * alpha_u * vsig * (u[0] - u[1]) * inv_mean_rho * k.fw * k.r
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::PairKernel;

    #[test]
    fn heat_flows_down_the_energy_gradient_only_across_a_pressure_jump() {
        let k = PairKernel::new(0.04 * 0.04, 0.05);
        let inv_rho = 1.0 / 1.2;
        // Equal (perturbation) pressures: no conduction whatever the energies.
        assert_eq!(
            rate(1.0, 1e-3, [50.0, 50.0], [2.1e5, 2.0e5], inv_rho, &k),
            0.0
        );
        // Across a jump the hotter side i loses energy, j gains as much.
        let di = rate(1.0, 1e-3, [80.0, 50.0], [2.1e5, 2.0e5], inv_rho, &k);
        let dj = rate(1.0, 1e-3, [50.0, 80.0], [2.0e5, 2.1e5], inv_rho, &k);
        assert!(di < 0.0, "{di}");
        assert_eq!(di, -dj);
        assert_eq!(
            rate(0.0, 1e-3, [80.0, 50.0], [2.1e5, 2.0e5], inv_rho, &k),
            0.0
        );
    }
}
