//! Slope-limited linear reconstruction of the dissipative terms' pair
//! differences to the pair midpoint (Rosswog 2015, MNRAS 448, 3628, §2.3;
//! Rosswog 2020, MNRAS 498, 4230 (MAGMA2), eqs. 23–25; Frontiere, Raskin &
//! Owen 2017, J. Comput. Phys. 332, 160, §2.4): the artificial viscosity
//! and conductivity see the difference of the two particles' values
//! extrapolated linearly to the midpoint, which vanishes to first order in
//! smooth flow, so the dissipation stays where the field is not linear
//! (shocks, contacts, kinks).
//!
//! With rᵢⱼ = rᵢ − rⱼ, q̂ᵢ = qᵢ − ½ ∇qᵢ·rᵢⱼ and q̂ⱼ = qⱼ + ½ ∇qⱼ·rᵢⱼ:
//!
//! - velocity, of which Π uses only vᵢⱼ·rᵢⱼ:
//!   v̂ᵢⱼ·rᵢⱼ = vᵢⱼ·rᵢⱼ − ½ (rᵢⱼᵀSᵢrᵢⱼ + rᵢⱼᵀSⱼrᵢⱼ), with S = ½(∇v + ∇vᵀ)
//!   (the antisymmetric part drops out of the projection, so six numbers
//!   a particle suffice instead of nine);
//! - internal energy, for the conductivity: ûᵢ − ûⱼ = uᵢ − uⱼ − ½ (∇uᵢ + ∇uⱼ)·rᵢⱼ.
//!
//! The two slopes sᵢ = rᵀSᵢr (or ∇uᵢ·r), sⱼ are limited by van Leer's
//! (1974) limiter as in MAGMA2, Φ = 4A/(1+A)² with A = sᵢ/sⱼ (0 unless
//! sᵢ sⱼ > 0), whose limited mean ½Φ(sᵢ + sⱼ) is the harmonic mean
//! 2sᵢsⱼ/(sᵢ + sⱼ); and, in the spirit of MUSCL's monotonicity, the
//! reconstructed difference δ̂ = δ − s keeps the sign of the raw difference δ
//! and never exceeds it (δ̂ = 0 where |s| ≥ |δ|, δ̂ = δ where s and δ
//! differ in sign), so the reconstruction only ever removes dissipation
//! and never reverses it.
//!
//! The gradients are formed in DC from the state of the step (positions,
//! velocities and energies after the drift, the density just summed):
//! ∇qᵢ = (1/ρᵢ) Σⱼ mⱼ (qⱼ − qᵢ) ∇ᵢWᵢⱼ over the moving neighbours (walls
//! do not take part, and pairs with a wall are not reconstructed). They
//! cost nine floats a particle, kept only where `Physics::reconstruction`
//! is on (the gas-dynamics preset); the low-Mach tunnel does not carry them.

/// The slopes of one particle: the symmetric velocity gradient S (xx, yy,
/// zz, xy, xz, yz) and ∇u (x, y, z).
pub const SLOPES: usize = super::RECONSTRUCTION_SLOPES;

/// One particle's slopes, as DC stores them for HFC.
pub type Slopes = [f32; SLOPES];

/// Adds neighbour j's mⱼ (qⱼ − qᵢ) ∇ᵢW to the sum: `dv` = vⱼ − vᵢ,
/// `du` = uⱼ − uᵢ, `gw` = ∇ᵢWᵢⱼ.
#[inline]
pub fn add(sum: &mut Slopes, mj: f32, dv: &[f32; 3], du: f32, gw: &[f32; 3]) {
    sum[0] += mj * dv[0] * gw[0];
    sum[1] += mj * dv[1] * gw[1];
    sum[2] += mj * dv[2] * gw[2];
    sum[3] += mj * 0.5 * (dv[0] * gw[1] + dv[1] * gw[0]);
    sum[4] += mj * 0.5 * (dv[0] * gw[2] + dv[2] * gw[0]);
    sum[5] += mj * 0.5 * (dv[1] * gw[2] + dv[2] * gw[1]);
    sum[6] += mj * du * gw[0];
    sum[7] += mj * du * gw[1];
    sum[8] += mj * du * gw[2];
}

/// The slopes from their sum and 1/ρᵢ.
#[inline]
pub fn finish(sum: &Slopes, inv_rho: f32) -> Slopes {
    let mut s = *sum;
    for x in s.iter_mut() {
        *x *= inv_rho;
    }
    s
}

/// rᵀ S r of a particle's velocity slopes along the pair vector r.
#[inline]
pub fn velocity_slope(s: &Slopes, d: &[f32; 3]) -> f32 {
    s[0] * d[0] * d[0]
        + s[1] * d[1] * d[1]
        + s[2] * d[2] * d[2]
        + 2.0 * (s[3] * d[0] * d[1] + s[4] * d[0] * d[2] + s[5] * d[1] * d[2])
}

/// ∇u·r of a particle's energy slope along the pair vector r.
#[inline]
pub fn energy_slope(s: &Slopes, d: &[f32; 3]) -> f32 {
    s[6] * d[0] + s[7] * d[1] + s[8] * d[2]
}

/// The reconstructed pair difference δ̂ from the raw difference δ and the
/// two slopes along the pair (see the module doc).
#[inline]
pub fn limited(delta: f32, s_i: f32, s_j: f32) -> f32 {
    let ss = s_i * s_j;
    if ss <= 0.0 {
        return delta;
    }
    let slope = 2.0 * ss / (s_i + s_j);
    if slope * delta <= 0.0 {
        return delta;
    }
    if slope.abs() >= delta.abs() {
        0.0
    } else {
        delta - slope
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_linear_field_reconstructs_to_no_difference() {
        // v = G x with a symmetric G, u = a·x: the pair differences are
        // exactly the slopes, and nothing is left to dissipate.
        let s: Slopes = [1.0, -2.0, 0.5, 0.3, -0.1, 0.2, 4.0, -1.0, 2.0];
        let d = [0.01f32, -0.02, 0.005];
        let gd = [
            s[0] * d[0] + s[3] * d[1] + s[4] * d[2],
            s[3] * d[0] + s[1] * d[1] + s[5] * d[2],
            s[4] * d[0] + s[5] * d[1] + s[2] * d[2],
        ];
        let vdotr = gd[0] * d[0] + gd[1] * d[1] + gd[2] * d[2];
        let sv = velocity_slope(&s, &d);
        assert!((sv - vdotr).abs() < 1e-9, "{sv} vs {vdotr}");
        assert_eq!(limited(vdotr, sv, sv), 0.0);
        let du = 4.0 * d[0] - d[1] + 2.0 * d[2];
        assert_eq!(limited(du, energy_slope(&s, &d), energy_slope(&s, &d)), 0.0);
    }

    #[test]
    fn the_limiter_keeps_jumps_and_never_reverses_a_difference() {
        // Opposite slopes (an extremum) or one flat side (a jump's edge):
        // the raw difference.
        assert_eq!(limited(-0.3, 0.1, -0.1), -0.3);
        assert_eq!(limited(-0.3, -0.2, 0.0), -0.3);
        // Slopes against the difference: never more dissipation.
        assert_eq!(limited(-0.3, 0.1, 0.1), -0.3);
        // Equal slopes smaller than the jump: their harmonic mean removed.
        assert!((limited(-0.3, -0.1, -0.1) - (-0.2)).abs() < 1e-7);
        // Unequal slopes: the harmonic mean 2ab/(a+b) = −0.04/−0.3.
        let l = limited(-0.3, -0.1, -0.2);
        assert!((l - (-0.3 + 0.4 / 3.0)).abs() < 1e-6, "{l}");
        // Slopes larger than the difference: none left, never a reversal.
        assert_eq!(limited(-0.05, -0.1, -0.2), 0.0);
        // Symmetric in i and j (so the pair terms stay antisymmetric).
        assert_eq!(limited(0.3, 0.1, 0.2), limited(0.3, 0.2, 0.1));
    }

    #[test]
    fn the_sum_recovers_a_linear_gradient() {
        // A 1-D pair sum: the slopes' sum is linear in its inputs, and
        // finish scales by 1/ρ.
        let mut sum = Slopes::default();
        add(&mut sum, 2.0, &[1.0, 0.0, 0.0], 3.0, &[0.5, 0.0, 0.0]);
        let s = finish(&sum, 0.5);
        assert_eq!(s[0], 0.5);
        assert_eq!(s[3], 0.0);
        assert_eq!(s[6], 1.5);
    }
}
