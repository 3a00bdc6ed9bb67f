//! The two frames of a run: the solver works in the *wind frame* (+x
//! downwind, +z up), users think in the *model frame* (+x east, +y north,
//! +z up). The wind frame is the model frame rotated about +z by `yaw_rad`
//! and shifted by `origin_m` (the wind-frame origin in model coordinates).
//! Slices, probes and VTP files are all expressed in the model frame.

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameTransform {
    pub yaw_rad: f64,
    pub origin_m: [f64; 3],
}

impl Default for FrameTransform {
    fn default() -> Self {
        FrameTransform::IDENTITY
    }
}

impl FrameTransform {
    pub const IDENTITY: FrameTransform = FrameTransform {
        yaw_rad: 0.0,
        origin_m: [0.0; 3],
    };

    /// Wind-frame vector to model axes (rotation by +yaw).
    pub fn vector_to_model(&self, v: [f64; 3]) -> [f64; 3] {
        let (s, c) = self.yaw_rad.sin_cos();
        [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]]
    }

    /// Model-frame vector to wind axes (rotation by −yaw).
    pub fn vector_to_wind(&self, v: [f64; 3]) -> [f64; 3] {
        let (s, c) = self.yaw_rad.sin_cos();
        [c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2]]
    }

    pub fn point_to_model(&self, p: [f64; 3]) -> [f64; 3] {
        let r = self.vector_to_model(p);
        [
            r[0] + self.origin_m[0],
            r[1] + self.origin_m[1],
            r[2] + self.origin_m[2],
        ]
    }

    pub fn point_to_wind(&self, p: [f64; 3]) -> [f64; 3] {
        self.vector_to_wind([
            p[0] - self.origin_m[0],
            p[1] - self.origin_m[1],
            p[2] - self.origin_m[2],
        ])
    }

    /// Model-frame bounding box of a wind-frame box (its eight corners).
    pub fn bounds_to_model(&self, lo: [f64; 3], hi: [f64; 3]) -> ([f64; 3], [f64; 3]) {
        let mut a = [f64::INFINITY; 3];
        let mut b = [f64::NEG_INFINITY; 3];
        for k in 0..8 {
            let corner = [
                if k & 1 == 0 { lo[0] } else { hi[0] },
                if k & 2 == 0 { lo[1] } else { hi[1] },
                if k & 4 == 0 { lo[2] } else { hi[2] },
            ];
            let m = self.point_to_model(corner);
            for i in 0..3 {
                a[i] = a[i].min(m[i]);
                b[i] = b[i].max(m[i]);
            }
        }
        (a, b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_rotates_the_right_way() {
        let f = FrameTransform {
            yaw_rad: std::f64::consts::FRAC_PI_2,
            origin_m: [10.0, -5.0, 2.0],
        };
        // Wind-frame +x is model +y for a quarter-turn yaw.
        let v = f.vector_to_model([1.0, 0.0, 0.0]);
        assert!((v[0]).abs() < 1e-12 && (v[1] - 1.0).abs() < 1e-12);
        let p = [3.0, 4.0, 5.0];
        let back = f.point_to_wind(f.point_to_model(p));
        for i in 0..3 {
            assert!((back[i] - p[i]).abs() < 1e-12);
        }
        let (lo, hi) = f.bounds_to_model([0.0, 0.0, 0.0], [2.0, 1.0, 1.0]);
        assert!((lo[0] - 9.0).abs() < 1e-12 && (hi[0] - 10.0).abs() < 1e-12);
        assert!((lo[1] + 5.0).abs() < 1e-12 && (hi[1] + 3.0).abs() < 1e-12);
        assert!((lo[2] - 2.0).abs() < 1e-12);
    }
}
