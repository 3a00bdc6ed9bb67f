//! Aspirator: a sink that removes a set volume flow Q of air inside a box.
//! The air leaves as whole particles: at a rate Q ρ / m particles per
//! second (ρ and m of the air there; for a lattice of spacing dx, m/ρ =
//! dx³), with the fraction of a particle that a step owes carried to the
//! next ([`Quota`]), so that the removed volume over a run matches Q t to
//! within one particle. The removed particles become dead: the tunnel's
//! reserve, which BC returns through the inflow, so the count never
//! changes.

use serde::{Deserialize, Serialize};

/// The particles an aspirator owes, carried across steps.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Quota {
    /// Particles owed and not yet removed (fractional), ≥ 0.
    pub owed: f64,
}

impl Quota {
    /// Adds a step's due (`rate` particles/s over `dt`) and returns the
    /// whole particles to remove now. What is not removed stays owed, but
    /// at most `carry_max` whole particles: a box with too little air to
    /// take does not build up a burst.
    pub fn due(&mut self, rate: f64, dt: f64) -> u32 {
        self.owed += rate * dt;
        self.owed.floor().clamp(0.0, u32::MAX as f64) as u32
    }

    /// `removed` of the particles [`due`](Self::due) returned were taken.
    pub fn took(&mut self, removed: u32, carry_max: f64) {
        self.owed = (self.owed - removed as f64).clamp(0.0, carry_max.max(1.0));
    }
}

/// Particles per second for a volume flow `flow_m3_s` of particles of
/// volume `particle_volume_m3` (m/ρ).
pub fn rate(flow_m3_s: f64, particle_volume_m3: f64) -> f64 {
    if particle_volume_m3 > 0.0 {
        flow_m3_s / particle_volume_m3
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fraction_is_carried_so_the_count_matches_the_rate() {
        let mut q = Quota::default();
        let mut total = 0u64;
        // 3.7 particles/s over 1000 steps of 0.01 s: 37 particles.
        for _ in 0..1000 {
            let n = q.due(3.7, 0.01);
            total += n as u64;
            q.took(n, 4.0);
        }
        assert!((36..=37).contains(&total), "{total}");
        assert!((rate(25.0, 0.125) - 200.0).abs() < 1e-12);
    }

    #[test]
    fn an_empty_box_does_not_build_up_a_burst() {
        let mut q = Quota::default();
        for _ in 0..100 {
            let _ = q.due(100.0, 0.1);
            q.took(0, 20.0);
        }
        assert!(q.owed <= 20.0);
    }
}
