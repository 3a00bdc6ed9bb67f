//! The devices' stages on the CPU: the fans' acceleration (after HFC's
//! pair sums) and the aspirators' sink (before BC). CUDA: `devices.cu`.

use rayon::prelude::*;

use crate::devices::{Fan, Region, Removed};
use crate::physics::fan;
use crate::state::{DEAD, GAS, State};

/// Adds each fan's (U − v)/τ to the acceleration of the gas inside its
/// box, fans in order.
pub(super) fn apply_fans(s: &mut State, fans: &[Fan]) {
    if fans.is_empty() {
        return;
    }
    s.acc
        .par_iter_mut()
        .zip(s.pos.par_iter())
        .zip(s.vel.par_iter())
        .zip(s.kind.par_iter())
        .for_each(|(((a, p), v), k)| {
            if *k != GAS {
                return;
            }
            for f in fans {
                if f.region.contains(*p) {
                    let d = fan::acceleration(f.velocity, *v, f.inv_tau);
                    for c in 0..3 {
                        a[c] += d[c];
                    }
                }
            }
        });
}

/// Turns the first `count` gas particles (lowest indices) inside `region`
/// dead; what it took.
pub(super) fn sink(s: &mut State, region: &Region, count: u32) -> Removed {
    let mut out = Removed::default();
    if count == 0 {
        return out;
    }
    for i in 0..s.len() {
        if s.kind[i] == GAS && region.contains(s.pos[i]) {
            s.kind[i] = DEAD;
            out.count += 1;
            out.volume_m3 += s.mass[i] as f64 / s.rho[i] as f64;
            if out.count == count as u64 {
                break;
            }
        }
    }
    out
}
