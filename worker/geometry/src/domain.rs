//! The simulation domain: a box in the wind frame around the model.
//!
//! Defaults follow COST 732 practice (H = model height above ground):
//! 5H upstream of the model, 15H downstream, 5H to each side, 5H above
//! its top. The gas lattice fills the box with sites at cell centres
//! `min + (i+½, j+½, k+½)·dx`, so the lowest gas layer is dx/2 above the
//! ground; `ground_layers` layers of fixed particles continue the lattice
//! below the ground.

use crate::error::{GeometryError, positive};
use crate::lattice::Lattice;
use crate::mesh::{Aabb, Vec3};

/// Explicit domain sizes in metres; `None` means the COST 732 default.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DomainSpec {
    /// From the inflow boundary to the model's upwind face.
    pub upstream_m: Option<f64>,
    /// From the model's downwind face to the outflow boundary.
    pub downstream_m: Option<f64>,
    /// From each side of the model to the side boundary.
    pub lateral_m: Option<f64>,
    /// Domain height above the ground (default: model height + 5H).
    pub height_m: Option<f64>,
    /// Ground height in the model frame (default: the model's lowest z).
    pub ground_z_m: Option<f64>,
}

/// How the particle spacing is chosen.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub enum Resolution {
    SpacingM(f64),
    /// Total lattice sites (gas + fixed + ground) wanted; the spacing is
    /// chosen to come close.
    TargetParticles(u64),
}

/// Layers of fixed ground particles unless told otherwise: with h ≈ 1.3 dx
/// and a kernel support of 2h, three layers cover the support.
pub const DEFAULT_GROUND_LAYERS: usize = 3;

/// Lattice sites beyond which a domain is refused (indices stay in u32).
pub const MAX_SITES: f64 = 4.0e9;

/// The box, the lattice and the model's place in it, all in the wind frame.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Domain {
    /// Lower corner; `min[2]` is the ground.
    pub min: Vec3,
    pub max: Vec3,
    pub spacing: f64,
    /// Gas-lattice cells along x, y, z (above the ground).
    pub dims: [usize; 3],
    pub ground_z: f64,
    pub ground_layers: usize,
    /// The model's bounding box in the wind frame.
    pub model_bbox: Aabb,
    /// H: model top above the ground.
    pub model_height: f64,
}

impl Domain {
    /// Builds the domain around a model whose wind-frame bounding box is
    /// `bbox`. `ground_z` comes from [`crate::frame::ground_z`].
    pub fn new(
        bbox: &Aabb,
        ground_z: f64,
        spec: &DomainSpec,
        resolution: Resolution,
        ground_layers: usize,
    ) -> Result<Domain, GeometryError> {
        if !bbox.is_valid() {
            return Err(GeometryError::EmptyMesh);
        }
        let height = bbox.max[2] - ground_z;
        if height.is_nan() || height <= 0.0 {
            return Err(GeometryError::BelowGround {
                top_m: bbox.max[2],
                ground_m: ground_z,
            });
        }
        let opt = |what, v: Option<f64>, default: f64| match v {
            Some(x) if x.is_finite() && x >= 0.0 => Ok(x),
            Some(x) => Err(GeometryError::invalid(what, format!("{x} m (must be ≥ 0)"))),
            None => Ok(default),
        };
        let upstream = opt("upstream_m", spec.upstream_m, 5.0 * height)?;
        let downstream = opt("downstream_m", spec.downstream_m, 15.0 * height)?;
        let lateral = opt("lateral_m", spec.lateral_m, 5.0 * height)?;
        let top = opt("height_m", spec.height_m, 6.0 * height)?;
        if top < height {
            return Err(GeometryError::invalid(
                "height_m",
                format!("{top} m is below the model top ({height:.3} m above ground)"),
            ));
        }
        let min = [bbox.min[0] - upstream, bbox.min[1] - lateral, ground_z];
        let extent = [
            upstream + (bbox.max[0] - bbox.min[0]) + downstream,
            lateral * 2.0 + (bbox.max[1] - bbox.min[1]),
            top,
        ];
        let spacing = match resolution {
            Resolution::SpacingM(dx) => positive("particle_spacing_m", dx)?,
            Resolution::TargetParticles(n) => {
                if n == 0 {
                    return Err(GeometryError::invalid("target_particles", "0"));
                }
                spacing_for_target(extent, ground_layers, n as f64)
            }
        };
        let sites = sites_for(extent, ground_layers, spacing);
        if sites > MAX_SITES {
            return Err(GeometryError::TooManySites {
                what: "the domain",
                sites,
                max: MAX_SITES,
            });
        }
        let dims = extent.map(|e| cells(e, spacing));
        let max = [
            min[0] + dims[0] as f64 * spacing,
            min[1] + dims[1] as f64 * spacing,
            min[2] + dims[2] as f64 * spacing,
        ];
        Ok(Domain {
            min,
            max,
            spacing,
            dims,
            ground_z,
            ground_layers,
            model_bbox: *bbox,
            model_height: height,
        })
    }

    pub fn size(&self) -> Vec3 {
        [
            self.max[0] - self.min[0],
            self.max[1] - self.min[1],
            self.max[2] - self.min[2],
        ]
    }

    /// The gas lattice (cell centres above the ground).
    pub fn lattice(&self) -> Lattice {
        let h = 0.5 * self.spacing;
        Lattice {
            origin: [self.min[0] + h, self.min[1] + h, self.min[2] + h],
            spacing: self.spacing,
            dims: self.dims,
        }
    }

    /// The ground-particle lattice: `ground_layers` layers below the ground.
    pub fn ground_lattice(&self) -> Lattice {
        let h = 0.5 * self.spacing;
        Lattice {
            origin: [
                self.min[0] + h,
                self.min[1] + h,
                self.ground_z - h - (self.ground_layers as f64 - 1.0) * self.spacing,
            ],
            spacing: self.spacing,
            dims: [self.dims[0], self.dims[1], self.ground_layers],
        }
    }

    /// Sites above the ground plus ground particles.
    pub fn total_sites(&self) -> u64 {
        (self.dims[0] * self.dims[1]) as u64 * (self.dims[2] + self.ground_layers) as u64
    }
}

fn cells(extent: f64, dx: f64) -> usize {
    // The tolerance keeps an exact multiple from gaining a cell to rounding.
    ((extent / dx) * (1.0 - 1e-12)).ceil().max(1.0) as usize
}

fn sites_for(extent: Vec3, ground_layers: usize, dx: f64) -> f64 {
    let n = extent.map(|e| ((e / dx) * (1.0 - 1e-12)).ceil().max(1.0));
    n[0] * n[1] * (n[2] + ground_layers as f64)
}

/// Spacing whose site count is closest to `target`: start from the
/// volume estimate, then a few secant-free refinements on the real count.
fn spacing_for_target(extent: Vec3, ground_layers: usize, target: f64) -> f64 {
    let volume = extent[0] * extent[1] * extent[2];
    let mut dx = (volume / target).cbrt();
    for _ in 0..4 {
        let n = sites_for(extent, ground_layers, dx);
        dx *= (n / target).cbrt();
    }
    dx
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube_bbox() -> Aabb {
        Aabb {
            min: [-5.0, -5.0, 0.0],
            max: [5.0, 5.0, 10.0],
        }
    }

    #[test]
    fn cost732_defaults() {
        let d = Domain::new(
            &cube_bbox(),
            0.0,
            &DomainSpec::default(),
            Resolution::SpacingM(1.0),
            3,
        )
        .unwrap();
        assert_eq!(d.model_height, 10.0);
        assert_eq!(d.min, [-55.0, -55.0, 0.0]);
        assert_eq!(d.max, [155.0, 55.0, 60.0]);
        assert_eq!(d.dims, [210, 110, 60]);
        assert_eq!(d.total_sites(), 210 * 110 * 63);
        let l = d.lattice();
        assert_eq!(l.site(0, 0, 0), [-54.5, -54.5, 0.5]);
        let g = d.ground_lattice();
        assert_eq!(g.site(0, 0, 2)[2], -0.5);
        assert_eq!(g.site(0, 0, 0)[2], -2.5);
    }

    #[test]
    fn explicit_sizes_and_ground() {
        let spec = DomainSpec {
            upstream_m: Some(20.0),
            downstream_m: Some(40.0),
            lateral_m: Some(10.0),
            height_m: Some(30.0),
            ground_z_m: None,
        };
        let d = Domain::new(&cube_bbox(), -1.0, &spec, Resolution::SpacingM(0.5), 2).unwrap();
        assert_eq!(d.model_height, 11.0);
        assert_eq!(d.min, [-25.0, -15.0, -1.0]);
        assert_eq!(d.max, [45.0, 15.0, 29.0]);
        assert_eq!(d.dims, [140, 60, 60]);
    }

    #[test]
    fn spacing_from_target_particles() {
        let target = 2_000_000u64;
        let d = Domain::new(
            &cube_bbox(),
            0.0,
            &DomainSpec::default(),
            Resolution::TargetParticles(target),
            3,
        )
        .unwrap();
        let n = d.total_sites() as f64;
        assert!((n / target as f64 - 1.0).abs() < 0.02, "{n}");
    }

    #[test]
    fn bad_parameters_are_errors() {
        let b = cube_bbox();
        let spec = DomainSpec::default();
        for res in [
            Resolution::SpacingM(0.0),
            Resolution::SpacingM(f64::NAN),
            Resolution::TargetParticles(0),
        ] {
            assert!(Domain::new(&b, 0.0, &spec, res, 3).is_err());
        }
        assert!(matches!(
            Domain::new(&b, 10.0, &spec, Resolution::SpacingM(1.0), 3),
            Err(GeometryError::BelowGround { .. })
        ));
        assert!(matches!(
            Domain::new(&b, 0.0, &spec, Resolution::SpacingM(1e-3), 3),
            Err(GeometryError::TooManySites { .. })
        ));
        let neg = DomainSpec {
            lateral_m: Some(-1.0),
            ..spec
        };
        assert!(Domain::new(&b, 0.0, &neg, Resolution::SpacingM(1.0), 3).is_err());
        let low = DomainSpec {
            height_m: Some(5.0),
            ..spec
        };
        assert!(Domain::new(&b, 0.0, &low, Resolution::SpacingM(1.0), 3).is_err());
    }
}
