//! The wind frame. Model axes: +x east, +y north, +z up. The wind
//! direction is meteorological: where the wind blows FROM, in degrees
//! clockwise from north. The solver works in a frame turned about the
//! vertical axis through the model origin so that the wind blows along +x
//! (seed paper §2.3); z is unchanged.

use crate::error::GeometryError;
use crate::mesh::{Aabb, Mesh, Vec3};

/// Rotation between the model frame and the wind frame.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct WindFrame {
    pub direction_deg: f64,
    /// cos φ, sin φ of the angle φ from +x to the direction the wind blows
    /// toward, in the model frame.
    cos: f64,
    sin: f64,
}

impl WindFrame {
    pub fn from_direction(direction_deg: f64) -> Result<Self, GeometryError> {
        if !direction_deg.is_finite() {
            return Err(GeometryError::invalid(
                "wind direction",
                format!("{direction_deg}"),
            ));
        }
        let (s, c) = sin_cos_deg(direction_deg);
        // Blowing toward (−sin θ, −cos θ).
        Ok(WindFrame {
            direction_deg,
            cos: -s,
            sin: -c,
        })
    }

    /// The unit vector the wind blows toward, in the model frame.
    pub fn downwind_model(&self) -> Vec3 {
        [self.cos, self.sin, 0.0]
    }

    /// Model frame → wind frame (wind along +x).
    pub fn to_wind(&self, p: Vec3) -> Vec3 {
        [
            self.cos * p[0] + self.sin * p[1],
            -self.sin * p[0] + self.cos * p[1],
            p[2],
        ]
    }

    /// Wind frame → model frame.
    pub fn to_model(&self, p: Vec3) -> Vec3 {
        [
            self.cos * p[0] - self.sin * p[1],
            self.sin * p[0] + self.cos * p[1],
            p[2],
        ]
    }

    /// The mesh in the wind frame. Rotation keeps vertex order, hence
    /// orientation and watertightness.
    pub fn rotate_mesh(&self, mesh: &Mesh) -> Mesh {
        mesh.map_vertices(|v| self.to_wind(v))
    }
}

/// Ground height: the scenario's value, else the model's lowest z.
pub fn ground_z(bbox: &Aabb, explicit: Option<f64>) -> Result<f64, GeometryError> {
    match explicit {
        Some(z) if !z.is_finite() => Err(GeometryError::invalid("ground z", format!("{z}"))),
        Some(z) => Ok(z),
        None => Ok(bbox.min[2]),
    }
}

/// sin and cos of an angle in degrees, exact at multiples of 90°, so that
/// the cardinal wind directions give exact axis permutations.
fn sin_cos_deg(deg: f64) -> (f64, f64) {
    let r = deg.rem_euclid(360.0);
    let q = (r / 90.0).round();
    let (s, c) = (r - 90.0 * q).to_radians().sin_cos();
    match (q as i64).rem_euclid(4) {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Vec3, b: Vec3) -> bool {
        (0..3).all(|k| (a[k] - b[k]).abs() < 1e-12)
    }

    #[test]
    fn west_wind_is_identity() {
        let f = WindFrame::from_direction(270.0).unwrap();
        let p = [3.0, -7.0, 2.0];
        assert_eq!(f.to_wind(p), p);
        assert_eq!(f.downwind_model(), [1.0, 0.0, 0.0]);
    }

    #[test]
    fn cardinal_directions_map_downwind_to_plus_x() {
        // (from, the model direction it blows toward)
        for (from, toward) in [
            (0.0, [0.0, -1.0, 0.0]),
            (90.0, [-1.0, 0.0, 0.0]),
            (180.0, [0.0, 1.0, 0.0]),
            (270.0, [1.0, 0.0, 0.0]),
            (360.0, [0.0, -1.0, 0.0]),
            (-90.0, [1.0, 0.0, 0.0]),
        ] {
            let f = WindFrame::from_direction(from).unwrap();
            assert_eq!(f.downwind_model(), toward, "from {from}");
            assert_eq!(f.to_wind(toward), [1.0, 0.0, 0.0], "from {from}");
        }
    }

    #[test]
    fn south_west_wind_blows_north_east() {
        let f = WindFrame::from_direction(225.0).unwrap();
        let ne = [0.5f64.sqrt(), 0.5f64.sqrt(), 0.0];
        assert!(close(f.downwind_model(), ne));
        assert!(close(f.to_wind(ne), [1.0, 0.0, 0.0]));
        // +y in the wind frame is to the left of the wind: north-west.
        assert!(close(f.to_model([0.0, 1.0, 0.0]), [-ne[0], ne[1], 0.0]));
    }

    #[test]
    fn to_model_inverts_to_wind() {
        for d in [0.0, 13.0, 101.5, 225.0, 359.9] {
            let f = WindFrame::from_direction(d).unwrap();
            let p = [12.5, -3.25, 8.0];
            assert!(close(f.to_model(f.to_wind(p)), p));
        }
        assert!(WindFrame::from_direction(f64::NAN).is_err());
    }

    #[test]
    fn ground_defaults_to_lowest_z() {
        let b = Aabb {
            min: [0.0, 0.0, -2.0],
            max: [1.0, 1.0, 5.0],
        };
        assert_eq!(ground_z(&b, None).unwrap(), -2.0);
        assert_eq!(ground_z(&b, Some(0.0)).unwrap(), 0.0);
        assert!(ground_z(&b, Some(f64::INFINITY)).is_err());
    }
}
