//! Inflow: the wind profile and the bookkeeping of inflow rows that decides
//! when BC must recycle dead particles into a new inflow layer.
//!
//! Inflow particles move at U(z), so each row of constant z (a line of
//! sites along y) advances on its own; when a row's upstream-most layer has
//! travelled one spacing from the insertion plane, a new layer of that row
//! is due, placed where it would be had it been inserted at the exact
//! moment (x_insert + travelled − spacing).

use serde::{Deserialize, Serialize};

use crate::backend::InflowInsert;
use crate::error::{SolverError, require_positive};

/// von Kármán constant.
pub const KAPPA: f64 = 0.41;

/// Vertical profile of the inflow speed (along +x).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum WindProfile {
    Uniform,
    /// U(z) = u*/κ ln((z + z₀)/z₀), u* = κ U_ref / ln((z_ref + z₀)/z₀).
    Log {
        z0_m: f64,
    },
    /// U(z) = U_ref (z/z_ref)^α.
    Power {
        alpha: f64,
    },
}

impl WindProfile {
    pub fn validate(&self) -> Result<(), SolverError> {
        match *self {
            WindProfile::Uniform => Ok(()),
            WindProfile::Log { z0_m } => require_positive("profile.z0_m", z0_m),
            WindProfile::Power { alpha } => {
                require_positive("profile.alpha", alpha)?;
                if alpha > 1.0 {
                    return Err(SolverError::invalid(
                        "profile.alpha",
                        format!("{alpha} > 1 is not a wind profile"),
                    ));
                }
                Ok(())
            }
        }
    }

    /// Speed at height z above ground for U_ref at z_ref.
    pub fn speed(&self, z: f64, u_ref: f64, z_ref: f64) -> f64 {
        let z = z.max(0.0);
        match *self {
            WindProfile::Uniform => u_ref,
            WindProfile::Log { z0_m } => {
                let ustar = KAPPA * u_ref / ((z_ref + z0_m) / z0_m).ln();
                ustar / KAPPA * ((z + z0_m) / z0_m).ln()
            }
            WindProfile::Power { alpha } => u_ref * (z / z_ref).powf(alpha),
        }
    }

    /// Friction velocity of the log law (None for other profiles).
    pub fn friction_velocity(&self, u_ref: f64, z_ref: f64) -> Option<f64> {
        match *self {
            WindProfile::Log { z0_m } => Some(KAPPA * u_ref / ((z_ref + z0_m) / z0_m).ln()),
            _ => None,
        }
    }
}

/// One row of inflow sites at height z.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InflowRow {
    pub z: f32,
    pub ys: Vec<f32>,
    /// The particle template of this row (x of `pos` is ignored).
    pub template: InflowInsert,
    /// Distance the upstream-most layer has moved from the insertion plane.
    pub travelled: f32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InflowBook {
    pub x_insert: f32,
    pub spacing: f32,
    pub rows: Vec<InflowRow>,
    /// Layers that were due but had to wait for dead particles.
    pub starved: u64,
}

impl InflowBook {
    /// Advances every row by its speed over dt.
    pub fn advance(&mut self, dt: f64) {
        for r in &mut self.rows {
            r.travelled += r.template.vel[0] * dt as f32;
        }
    }

    /// The inflow particles now due, using at most `available` dead ones.
    pub fn due(&mut self, mut available: usize) -> Vec<InflowInsert> {
        let mut out = Vec::new();
        for r in &mut self.rows {
            while r.travelled >= self.spacing {
                if available < r.ys.len() {
                    self.starved += 1;
                    break;
                }
                let x = self.x_insert + (r.travelled - self.spacing);
                for &y in &r.ys {
                    let mut q = r.template;
                    q.pos = [x, y, r.z];
                    out.push(q);
                }
                available -= r.ys.len();
                r.travelled -= self.spacing;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_profile_hits_reference_speed() {
        let p = WindProfile::Log { z0_m: 0.05 };
        assert!((p.speed(10.0, 10.0, 10.0) - 10.0).abs() < 1e-9);
        assert!(p.speed(1.0, 10.0, 10.0) < p.speed(20.0, 10.0, 10.0));
        let us = p.friction_velocity(10.0, 10.0).unwrap();
        assert!((us - 0.41 * 10.0 / (10.05f64 / 0.05).ln()).abs() < 1e-12);
        let pw = WindProfile::Power { alpha: 0.16 };
        assert!((pw.speed(10.0, 7.0, 10.0) - 7.0).abs() < 1e-9);
        assert!(WindProfile::Log { z0_m: -1.0 }.validate().is_err());
    }
}
