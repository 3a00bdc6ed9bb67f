//! The particle layout of a run: every site of the domain lattice is a
//! gas site, a fixed particle, or nothing (deep inside the solid, or too
//! close to a surface particle); plus fixed particles on thin surfaces and
//! the fixed ground layers. The solver initialises the gas sites (the
//! hydrostatic atmosphere, the inflow profile) from this.

use rayon::prelude::*;

use crate::domain::Domain;
use crate::error::{GeometryError, positive};
use crate::fill::{self, DEFAULT_DEPTH_FACTOR, SiteClass};
use crate::lattice::Lattice;
use crate::mesh::{Mesh, Vec3};

/// Site class of a gas site dropped for being within the clearance of a
/// surface particle (extends [`SiteClass`] within this module).
const CLEARED: u8 = 3;

/// Most particles [`build`] will materialise (12 bytes each per list).
pub const MAX_LAYOUT_PARTICLES: f64 = 1.0e9;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LayoutParams {
    pub domain: Domain,
    /// Fill depth below the model surface; `None` = 3 × spacing.
    pub depth_m: Option<f64>,
    /// Gas sites closer than this fraction of the spacing to a surface
    /// particle are dropped.
    pub surface_clearance: f64,
}

impl LayoutParams {
    pub fn new(domain: Domain) -> Self {
        LayoutParams {
            domain,
            depth_m: None,
            surface_clearance: 0.5,
        }
    }

    pub fn depth(&self) -> f64 {
        self.depth_m
            .unwrap_or(DEFAULT_DEPTH_FACTOR * self.domain.spacing)
    }
}

/// Particle counts by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct LayoutCounts {
    pub gas: u64,
    /// Lattice sites inside the model within the fill depth.
    pub fixed_solid: u64,
    /// Particles on surfaces thinner than the lattice resolves.
    pub fixed_surface: u64,
    pub fixed_ground: u64,
    /// Lattice sites inside the model deeper than the fill depth (no particle).
    pub interior_void: u64,
    /// Lattice sites outside the model dropped next to surface particles.
    pub cleared: u64,
}

impl LayoutCounts {
    pub fn fixed(&self) -> u64 {
        self.fixed_solid + self.fixed_surface + self.fixed_ground
    }

    pub fn particles(&self) -> u64 {
        self.gas + self.fixed()
    }
}

/// The particles of a run, in the wind frame (metres).
#[derive(Clone, Debug)]
pub struct Layout {
    pub spacing: f64,
    pub domain: Domain,
    pub ground_z: f64,
    /// Fixed particles: `counts.fixed_solid` lattice sites, then
    /// `counts.fixed_surface` surface particles, then `counts.fixed_ground`
    /// ground particles.
    pub fixed: Vec<[f32; 3]>,
    /// Gas sites, z-major (x fastest).
    pub gas: Vec<[f32; 3]>,
    pub counts: LayoutCounts,
}

/// Builds the layout of `mesh` (already in the wind frame).
pub fn build(mesh: &Mesh, params: &LayoutParams) -> Result<Layout, GeometryError> {
    let p = Prepared::new(mesh, params)?;
    let counts = p.counts();
    if counts.particles() as f64 > MAX_LAYOUT_PARTICLES {
        return Err(GeometryError::TooManySites {
            what: "the particle layout",
            sites: counts.particles() as f64,
            max: MAX_LAYOUT_PARTICLES,
        });
    }
    let d = &params.domain;
    let f32s = |v: Vec3| [v[0] as f32, v[1] as f32, v[2] as f32];
    let mut fixed = Vec::with_capacity(counts.fixed() as usize);
    let sub = p.sub;
    for (n, c) in p.class.iter().enumerate() {
        if *c == SiteClass::Fixed as u8 {
            let [i, j, k] = sub.ijk(n);
            fixed.push(f32s(sub.site(i, j, k)));
        }
    }
    fixed.extend(p.surface.iter().map(|s| f32s(*s)));
    let g = d.ground_lattice();
    for k in 0..g.dims[2] {
        for j in 0..g.dims[1] {
            for i in 0..g.dims[0] {
                fixed.push(f32s(g.site(i, j, k)));
            }
        }
    }
    let lat = d.lattice();
    let gas: Vec<[f32; 3]> = (0..lat.dims[2])
        .into_par_iter()
        .flat_map_iter(|k| {
            let p = &p;
            (0..lat.dims[1]).flat_map(move |j| {
                (0..lat.dims[0])
                    .filter(move |&i| p.is_gas(i, j, k))
                    .map(move |i| f32s(lat.site(i, j, k)))
            })
        })
        .collect();
    debug_assert_eq!(gas.len() as u64, counts.gas);
    Ok(Layout {
        spacing: d.spacing,
        domain: *d,
        ground_z: d.ground_z,
        fixed,
        gas,
        counts,
    })
}

/// The counts [`build`] would give, without materialising the gas sites.
pub fn count(mesh: &Mesh, params: &LayoutParams) -> Result<LayoutCounts, GeometryError> {
    Ok(Prepared::new(mesh, params)?.counts())
}

/// The fill of the part of the domain lattice around the model.
struct Prepared {
    domain: Domain,
    /// Offset of the sub-lattice in the domain lattice.
    offset: [usize; 3],
    sub: Lattice,
    class: Vec<u8>,
    surface: Vec<Vec3>,
}

impl Prepared {
    fn new(mesh: &Mesh, params: &LayoutParams) -> Result<Prepared, GeometryError> {
        let d = params.domain;
        let depth = positive("fill depth", params.depth())?;
        let clearance = params.surface_clearance;
        if !(0.0..1.0).contains(&clearance) {
            return Err(GeometryError::invalid(
                "surface clearance",
                format!("{clearance} (must be in [0, 1) spacings)"),
            ));
        }
        let bbox = mesh.bbox().ok_or(GeometryError::EmptyMesh)?;
        let lat = d.lattice();
        let dx = d.spacing;
        let mut offset = [0usize; 3];
        let mut dims = [0usize; 3];
        for k in 0..3 {
            let n = lat.dims[k] as i64;
            let lo = ((bbox.min[k] - lat.origin[k]) / dx).floor() as i64 - 1;
            let hi = ((bbox.max[k] - lat.origin[k]) / dx).ceil() as i64 + 1;
            let (lo, hi) = (lo.clamp(0, n), hi.clamp(-1, n - 1));
            offset[k] = lo as usize;
            dims[k] = (hi - lo + 1).max(0) as usize;
        }
        let sub = Lattice {
            origin: lat.site(offset[0], offset[1], offset[2]),
            spacing: dx,
            dims,
        };
        let (mut class, surface) = if sub.is_empty() {
            (Vec::new(), Vec::new())
        } else {
            let f = fill::fill_lattice(mesh, &sub, depth)?;
            (f.class, f.surface)
        };
        // Surfaces on the ground (floors, footings) are the ground layers' job.
        let floor = d.ground_z + 0.25 * dx;
        let surface: Vec<Vec3> = surface
            .into_iter()
            .filter(|s| s[2] >= floor && (0..3).all(|k| s[k] >= d.min[k] && s[k] <= d.max[k]))
            .collect();
        let r2 = clearance * clearance;
        for s in &surface {
            let u = sub.to_units(*s);
            let f = u.map(|c| c.floor() as i64);
            for m in 0..8 {
                let ijk = [f[0] + (m & 1), f[1] + ((m >> 1) & 1), f[2] + ((m >> 2) & 1)];
                if (0..3).any(|k| ijk[k] < 0 || ijk[k] >= dims[k] as i64) {
                    continue;
                }
                let d2: f64 = (0..3).map(|k| (u[k] - ijk[k] as f64).powi(2)).sum();
                let n = sub.index(ijk[0] as usize, ijk[1] as usize, ijk[2] as usize);
                if d2 < r2 && class[n] == SiteClass::Outside as u8 {
                    class[n] = CLEARED;
                }
            }
        }
        Ok(Prepared {
            domain: d,
            offset,
            sub,
            class,
            surface,
        })
    }

    fn is_gas(&self, i: usize, j: usize, k: usize) -> bool {
        let o = self.offset;
        let [nx, ny, nz] = self.sub.dims;
        if i < o[0] || j < o[1] || k < o[2] || i >= o[0] + nx || j >= o[1] + ny || k >= o[2] + nz {
            return true;
        }
        self.class[self.sub.index(i - o[0], j - o[1], k - o[2])] == SiteClass::Outside as u8
    }

    fn counts(&self) -> LayoutCounts {
        let mut by = [0u64; 4];
        for c in &self.class {
            by[*c as usize] += 1;
        }
        let d = &self.domain;
        let sites = (d.dims[0] * d.dims[1]) as u64 * d.dims[2] as u64;
        LayoutCounts {
            gas: sites - by[1] - by[2] - by[3],
            fixed_solid: by[1],
            fixed_surface: self.surface.len() as u64,
            fixed_ground: (d.dims[0] * d.dims[1] * d.ground_layers) as u64,
            interior_void: by[2],
            cleared: by[3],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::{DomainSpec, Resolution};
    use crate::samples::{cube, plate};

    fn domain_for(mesh: &Mesh, dx: f64) -> Domain {
        Domain::new(
            &mesh.bbox().unwrap(),
            0.0,
            &DomainSpec::default(),
            Resolution::SpacingM(dx),
            3,
        )
        .unwrap()
    }

    #[test]
    fn cube_on_the_ground() {
        let mesh = cube(10.0);
        let d = domain_for(&mesh, 1.0);
        let params = LayoutParams {
            depth_m: Some(2.0),
            ..LayoutParams::new(d)
        };
        let l = build(&mesh, &params).unwrap();
        let c = l.counts;
        // 10³ sites inside; those more than 2 m from every face are void.
        assert_eq!(c.fixed_solid + c.interior_void, 1000);
        assert_eq!(c.interior_void, 6 * 6 * 6);
        assert_eq!(c.fixed_surface, 0);
        assert_eq!(c.fixed_ground, 210 * 110 * 3);
        assert_eq!(c.gas, 210 * 110 * 60 - 1000);
        assert_eq!(l.gas.len() as u64, c.gas);
        assert_eq!(l.fixed.len() as u64, c.fixed());
        assert_eq!(count(&mesh, &params).unwrap(), c);
        // No gas inside the cube, none below the ground, ground layers below it.
        for g in &l.gas {
            let inside = g[0].abs() < 5.0 && g[1].abs() < 5.0 && g[2] < 10.0;
            assert!(!inside && g[2] > 0.0, "{g:?}");
        }
        let ground = &l.fixed[(c.fixed_solid + c.fixed_surface) as usize..];
        assert!(ground.iter().all(|p| p[2] < 0.0 && p[2] > -3.0));
        assert!(l.fixed[..c.fixed_solid as usize].iter().all(|p| p[2] > 0.0));
    }

    #[test]
    fn gas_keeps_clear_of_a_roof_plate() {
        // An open plate 5.2 m above the ground, between two lattice layers.
        let roof = plate([-5.0, -5.0, 5.2], [10.0, 0.0, 0.0], [0.0, 10.0, 0.0], 2);
        let d = Domain::new(
            &roof.bbox().unwrap(),
            0.0,
            &DomainSpec {
                height_m: Some(20.0),
                ..DomainSpec::default()
            },
            Resolution::SpacingM(1.0),
            2,
        )
        .unwrap();
        let l = build(&roof, &LayoutParams::new(d)).unwrap();
        assert!(l.counts.fixed_surface >= 100);
        assert_eq!(l.counts.fixed_solid, 0);
        // Sites at z = 5.5 are 0.3 from the plate: dropped; 4.5 (0.7) stay.
        assert!(l.counts.cleared >= 100);
        for g in &l.gas {
            let over = g[0].abs() < 5.0 && g[1].abs() < 5.0;
            assert!(!(over && (g[2] - 5.2).abs() < 0.5), "{g:?}");
        }
    }
}
