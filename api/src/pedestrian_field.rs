//! The pedestrian-level field of one job, as numbers: the artifact
//! [`PEDESTRIAN_FIELD_ARTIFACT`] that every job writes at its end and that a
//! comfort study's aggregation reads (API.md v1.1, comfort studies).
//!
//! The plane is the job's `pedestrian` slice (time-averaged over the
//! averaging window), in the model frame (+x east, +y north, +z up), so
//! every direction of a study describes the same ground.

use serde::{Deserialize, Serialize};

/// Artifact name of a job's [`PedestrianField`].
pub const PEDESTRIAN_FIELD_ARTIFACT: &str = "fields/pedestrian.json";
/// The version this crate writes and reads.
pub const PEDESTRIAN_FIELD_VERSION: u32 = 1;

/// One job's time-averaged speed on the pedestrian-level plane.
///
/// Cell `(col, row)` has its centre at
/// `origin_m + (col + ½)·cell_m·u_axis + (row + ½)·cell_m·v_axis`; values are
/// row-major (`row * columns + col`), `None` (JSON `null`) where the cell is
/// solid or held no fluid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PedestrianField {
    /// [`PEDESTRIAN_FIELD_VERSION`].
    pub version: u32,
    /// The job's `wind.direction_deg` (meteorological: where the wind comes from).
    pub wind_direction_deg: f64,
    /// The job's `wind.speed_m_s`, the inflow speed at `reference_height_m`.
    pub reference_speed_m_s: f64,
    /// The job's `wind.reference_height_m`.
    pub reference_height_m: f64,
    /// Height of the plane above the ground, m.
    pub height_m: f64,
    /// Corner of cell (0, 0), model frame, m.
    pub origin_m: [f64; 3],
    /// Unit vector along columns, model frame.
    pub u_axis: [f64; 3],
    /// Unit vector along rows, model frame.
    pub v_axis: [f64; 3],
    pub cell_m: f64,
    pub columns: u32,
    pub rows: u32,
    /// Mean speed |U| per cell, m/s.
    pub mean_speed_m_s: Vec<Option<f32>>,
    /// Gust-equivalent mean speed per cell, m/s (`(mean + 3·σ)/1.85`,
    /// API.md's `gem`), when the job measured turbulence statistics.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gem_m_s: Option<Vec<Option<f32>>>,
    /// Snapshots (or samples) the mean was taken over.
    pub samples: u32,
}

/// What is wrong with a [`PedestrianField`] read from an artifact.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PedestrianFieldError {
    #[error("pedestrian field version {0}; this build reads version {PEDESTRIAN_FIELD_VERSION}")]
    Version(u32),
    #[error("pedestrian field: {what} holds {found} values, columns × rows is {expected}")]
    Length {
        what: &'static str,
        found: usize,
        expected: usize,
    },
    #[error("pedestrian field: {0}")]
    Invalid(&'static str),
}

impl PedestrianField {
    /// Checks the version and that every array matches the grid's shape.
    pub fn check(&self) -> Result<(), PedestrianFieldError> {
        if self.version != PEDESTRIAN_FIELD_VERSION {
            return Err(PedestrianFieldError::Version(self.version));
        }
        if !(self.cell_m.is_finite() && self.cell_m > 0.0) {
            return Err(PedestrianFieldError::Invalid("cell_m must be positive"));
        }
        if !(self.reference_speed_m_s.is_finite() && self.reference_speed_m_s > 0.0) {
            return Err(PedestrianFieldError::Invalid(
                "reference_speed_m_s must be positive",
            ));
        }
        let expected = self.columns as usize * self.rows as usize;
        let check = |what, found: usize| {
            if found == expected {
                Ok(())
            } else {
                Err(PedestrianFieldError::Length {
                    what,
                    found,
                    expected,
                })
            }
        };
        check("mean_speed_m_s", self.mean_speed_m_s.len())?;
        if let Some(g) = &self.gem_m_s {
            check("gem_m_s", g.len())?;
        }
        Ok(())
    }

    /// Centre of cell `(col, row)` in the model frame, m.
    pub fn cell_centre(&self, col: u32, row: u32) -> [f64; 3] {
        let a = (col as f64 + 0.5) * self.cell_m;
        let b = (row as f64 + 0.5) * self.cell_m;
        std::array::from_fn(|i| self.origin_m[i] + a * self.u_axis[i] + b * self.v_axis[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field() -> PedestrianField {
        PedestrianField {
            version: PEDESTRIAN_FIELD_VERSION,
            wind_direction_deg: 270.0,
            reference_speed_m_s: 10.0,
            reference_height_m: 10.0,
            height_m: 1.75,
            origin_m: [-10.0, -5.0, 1.75],
            u_axis: [1.0, 0.0, 0.0],
            v_axis: [0.0, 1.0, 0.0],
            cell_m: 2.0,
            columns: 3,
            rows: 2,
            mean_speed_m_s: vec![Some(1.0), None, Some(3.0), Some(4.0), Some(5.0), Some(6.0)],
            gem_m_s: None,
            samples: 4,
        }
    }

    #[test]
    fn round_trips_with_nulls_and_checks_shapes() {
        let f = field();
        let json = serde_json::to_string(&f).unwrap();
        assert!(json.contains("null"), "{json}");
        assert!(!json.contains("gem_m_s"), "{json}");
        let back: PedestrianField = serde_json::from_str(&json).unwrap();
        assert_eq!(back, f);
        back.check().unwrap();
        assert_eq!(f.cell_centre(2, 1), [-5.0, -2.0, 1.75]);

        let mut short = f.clone();
        short.gem_m_s = Some(vec![Some(1.0)]);
        assert!(matches!(
            short.check(),
            Err(PedestrianFieldError::Length {
                what: "gem_m_s",
                found: 1,
                expected: 6
            })
        ));
        let mut old = f;
        old.version = 0;
        assert_eq!(old.check(), Err(PedestrianFieldError::Version(0)));
    }
}
