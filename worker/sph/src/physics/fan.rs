//! Fan: a momentum source that relaxes the air inside a box toward a set
//! velocity (the ventilation devices of the seed paper, modelled as an
//! actuator region rather than resolved blades):
//!
//! dv/dt += (U_set − v) / τ   for gas particles inside the box,
//!
//! with τ the relaxation time ([`relaxation_time`]). The term is explicit
//! (it reads v, the velocity HFC's pair terms see) and is stable for the
//! kick-drift-kick integrator while dt/τ < 2; τ is bounded below by
//! [`TAU_MIN_STEPS`] steps so that dt/τ ≤ 0.1 and the relaxation is
//! resolved in time.

/// τ as a fraction of the box's through-flow time L/|U| (L the box's
/// extent along U): the air entering the box is within 5 % of U (three
/// e-foldings) after 6 % of the box's length, so the box's mean velocity
/// is within a few per cent of U even where the pressure of a
/// recirculating flow pushes back (the closed-box test: 8 % short at a
/// fraction of 0.05, hence 0.02).
pub const TAU_THROUGH_FRACTION: f64 = 0.02;

/// τ is at least this many time steps (dt/τ ≤ 0.1: explicit relaxation
/// well inside its stability limit of 2).
pub const TAU_MIN_STEPS: f64 = 10.0;

/// The relaxation time of a fan: `TAU_THROUGH_FRACTION` of the time the
/// air takes through the box at the set speed, never under
/// `TAU_MIN_STEPS` steps of `dt`. `extent_along` is the box's length
/// along U, m; a zero U gives the through-flow bound infinite, so τ is the
/// step bound (a fan set to stop the air brakes it as fast as is stable).
pub fn relaxation_time(extent_along: f64, speed: f64, dt: f64) -> f64 {
    let through = if speed > 0.0 {
        TAU_THROUGH_FRACTION * extent_along / speed
    } else {
        0.0
    };
    through.max(TAU_MIN_STEPS * dt)
}

/// The fan's acceleration on a particle of velocity `v`: (U − v)/τ, with
/// `inv_tau` = 1/τ; add it to the particle's acceleration.
#[inline]
pub fn acceleration(u_set: [f32; 3], v: [f32; 3], inv_tau: f32) -> [f32; 3] {
    [
        (u_set[0] - v[0]) * inv_tau,
        (u_set[1] - v[1]) * inv_tau,
        (u_set[2] - v[2]) * inv_tau,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relaxes_toward_the_set_velocity_and_is_bounded_by_the_step() {
        let a = acceleration([4.0, 0.0, -1.0], [1.0, 2.0, -1.0], 0.5);
        assert_eq!(a, [1.5, -1.0, 0.0]);
        // 10 m box at 4 m/s: 2.5 s through, τ = 0.05 s.
        assert!((relaxation_time(10.0, 4.0, 1e-3) - 0.05).abs() < 1e-12);
        // A coarse step raises it to 10 steps.
        assert!((relaxation_time(10.0, 4.0, 0.05) - 0.5).abs() < 1e-12);
        assert!((relaxation_time(10.0, 0.0, 0.01) - 0.1).abs() < 1e-12);
    }
}
