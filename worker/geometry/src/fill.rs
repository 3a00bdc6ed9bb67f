//! Fixed particles (seed paper §2.3, Fig. 2): the lattice sites inside
//! the solid, by ray parity, down to a depth below the surface; and, where
//! the solid is thinner than the lattice can resolve (or the surface is
//! open), particles on the surface itself.
//!
//! Inside test. Columns of sites along each of the three axes are rays
//! (module `raster`). A column crossed an even number of times is
//! closed along that ray and votes inside/outside by the parity of the
//! crossings below the site; a column crossed an odd number of times
//! passes through a hole and abstains. A site is inside when more axes
//! vote inside than outside. On a watertight mesh all three agree; on a
//! mesh with holes or missing faces the rays that avoid the holes decide.
//!
//! Depth. An inside site is kept when a surface lies within `depth` of it
//! (the distance along the nearest axis crossing bounds the true distance
//! from above; where that is inconclusive the triangles near the site are
//! measured exactly). Deeper sites are left out: they are never within a
//! kernel support of the gas. The default depth is 3·dx, which covers a
//! kernel support of 2h for smoothing lengths up to h = 1.5·dx.
//!
//! Thin and open surfaces. Every triangle is sampled at spacing ≤ dx/2;
//! a sample with no inside site among the 8 lattice sites around it lies
//! on a surface the lattice does not resolve, and becomes a particle —
//! one per lattice cell (the sample nearest the cell's site).

use std::collections::HashMap;

use rayon::prelude::*;

use crate::distance::TriangleGrid;
use crate::domain::MAX_SITES;
use crate::error::{GeometryError, positive};
use crate::lattice::Lattice;
use crate::mesh::{Mesh, Vec3};
use crate::raster::{self, Columns};

/// Default fill depth in units of the spacing.
pub const DEFAULT_DEPTH_FACTOR: f64 = 3.0;

/// What each lattice site of a fill is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum SiteClass {
    Outside = 0,
    /// Inside, within the depth: a fixed particle.
    Fixed = 1,
    /// Inside, deeper than the depth: no particle.
    Deep = 2,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FillParams {
    pub spacing: f64,
    /// Fill depth in metres; `None` = [`DEFAULT_DEPTH_FACTOR`] × spacing.
    pub depth: Option<f64>,
}

impl FillParams {
    pub fn new(spacing: f64) -> Self {
        FillParams {
            spacing,
            depth: None,
        }
    }

    pub fn depth_m(&self) -> f64 {
        self.depth.unwrap_or(DEFAULT_DEPTH_FACTOR * self.spacing)
    }
}

/// The fixed particles of one mesh on one lattice.
#[derive(Clone, Debug)]
pub struct Fill {
    pub lattice: Lattice,
    /// One [`SiteClass`] per lattice site (as u8), indexed like the lattice.
    pub class: Vec<u8>,
    /// Particles on thin or open surfaces, in metres.
    pub surface: Vec<Vec3>,
    pub depth: f64,
}

impl Fill {
    pub fn class_of(&self, i: usize, j: usize, k: usize) -> SiteClass {
        match self.class[self.lattice.index(i, j, k)] {
            1 => SiteClass::Fixed,
            2 => SiteClass::Deep,
            _ => SiteClass::Outside,
        }
    }

    /// Lattice sites that are fixed particles, in metres.
    pub fn fixed_sites(&self) -> Vec<Vec3> {
        let l = self.lattice;
        self.class
            .iter()
            .enumerate()
            .filter(|(_, c)| **c == SiteClass::Fixed as u8)
            .map(|(n, _)| {
                let [i, j, k] = l.ijk(n);
                l.site(i, j, k)
            })
            .collect()
    }

    pub fn fixed_site_count(&self) -> usize {
        self.class
            .iter()
            .filter(|c| **c == SiteClass::Fixed as u8)
            .count()
    }

    /// All fixed particles: lattice sites, then surface particles.
    pub fn positions(&self) -> Vec<Vec3> {
        let mut p = self.fixed_sites();
        p.extend_from_slice(&self.surface);
        p
    }
}

/// Fills a mesh on a lattice of its own: sites at `bbox.min + (i+½)·dx`,
/// so the lowest layer is dx/2 above the model's lowest point.
pub fn fill_mesh(mesh: &Mesh, params: &FillParams) -> Result<Fill, GeometryError> {
    let dx = positive("spacing", params.spacing)?;
    let bbox = mesh.bbox().ok_or(GeometryError::EmptyMesh)?;
    let size = bbox.size();
    let dims_f = size.map(|s| (s / dx).ceil().max(1.0));
    let sites = dims_f[0] * dims_f[1] * dims_f[2];
    if sites > MAX_SITES {
        return Err(GeometryError::TooManySites {
            what: "filling the model",
            sites,
            max: MAX_SITES,
        });
    }
    let lattice = Lattice {
        origin: bbox.min.map(|m| m + 0.5 * dx),
        spacing: dx,
        dims: dims_f.map(|d| d as usize),
    };
    fill_lattice(mesh, &lattice, params.depth_m())
}

/// Classifies every site of `lattice` against `mesh` and samples the
/// surfaces the lattice does not resolve. Parts of the mesh outside the
/// lattice still count for parity.
pub fn fill_lattice(mesh: &Mesh, lattice: &Lattice, depth: f64) -> Result<Fill, GeometryError> {
    if mesh.is_empty() {
        return Err(GeometryError::EmptyMesh);
    }
    positive("spacing", lattice.spacing)?;
    let depth = positive("fill depth", depth)?;
    if lattice.len() as f64 > MAX_SITES {
        return Err(GeometryError::TooManySites {
            what: "the fill lattice",
            sites: lattice.len() as f64,
            max: MAX_SITES,
        });
    }
    let tris: Vec<[Vec3; 3]> = mesh
        .triangles
        .par_iter()
        .map(|t| t.vertices.map(|v| lattice.to_units(v)))
        .collect();
    let depth_u = depth / lattice.spacing;
    let class = classify(&tris, lattice.dims, depth_u);
    let surface = surface_particles(&tris, lattice, &class)
        .into_iter()
        .map(|u| lattice.from_units(u))
        .collect();
    Ok(Fill {
        lattice: *lattice,
        class,
        surface,
        depth,
    })
}

fn classify(tris: &[[Vec3; 3]], dims: [usize; 3], depth_u: f64) -> Vec<u8> {
    let cols: Vec<Columns> = (0..3usize)
        .into_par_iter()
        .map(|axis| raster::crossings(tris, dims, axis))
        .collect();
    let lo = [-depth_u - 1.0; 3];
    let hi = dims.map(|d| d as f64 + depth_u + 1.0);
    let grid = TriangleGrid::new(tris, lo, hi, depth_u.max(1.0));
    let [nx, ny, _] = dims;
    let mut class = vec![SiteClass::Outside as u8; dims[0] * dims[1] * dims[2]];
    if class.is_empty() {
        return class;
    }
    class
        .par_chunks_mut(nx * ny)
        .enumerate()
        .for_each(|(k, plane)| {
            for j in 0..ny {
                for i in 0..nx {
                    let p = [i, j, k];
                    let mut vote = 0i32;
                    let mut near = f64::INFINITY;
                    for c in &cols {
                        let axis = 3 - c.u - c.v;
                        let col = c.column(p[c.u], p[c.v]);
                        let s = p[axis] as f64;
                        let below = col.partition_point(|&t| t < s);
                        if col.len() % 2 == 0 {
                            vote += if below % 2 == 1 { 1 } else { -1 };
                        }
                        if below < col.len() {
                            near = near.min(col[below] - s);
                        }
                        if below > 0 {
                            near = near.min(s - col[below - 1]);
                        }
                    }
                    if vote <= 0 {
                        continue;
                    }
                    let pf = [i as f64, j as f64, k as f64];
                    plane[j * nx + i] = if near <= depth_u || grid.any_within(pf, depth_u) {
                        SiteClass::Fixed as u8
                    } else {
                        SiteClass::Deep as u8
                    };
                }
            }
        });
    class
}

fn surface_particles(tris: &[[Vec3; 3]], lattice: &Lattice, class: &[u8]) -> Vec<Vec3> {
    let [nx, ny, nz] = lattice.dims;
    let inside = |i: i64, j: i64, k: i64| -> bool {
        if i < 0 || j < 0 || k < 0 || i >= nx as i64 || j >= ny as i64 || k >= nz as i64 {
            return false;
        }
        class[lattice.index(i as usize, j as usize, k as usize)] != SiteClass::Outside as u8
    };
    let covered = |s: Vec3| -> bool {
        let f = s.map(|c| c.floor() as i64);
        (0..8).any(|m| inside(f[0] + (m & 1), f[1] + ((m >> 1) & 1), f[2] + ((m >> 2) & 1)))
    };
    // Key of the site nearest to s, on a lattice padded by one site all round.
    let key = |s: Vec3| -> u64 {
        let r = s.map(|c| (c.round() as i64 + 1).max(0) as u64);
        (r[2] * (ny as u64 + 3) + r[1]) * (nx as u64 + 3) + r[0]
    };
    let mut samples: Vec<(u64, f64, Vec3)> = tris
        .par_iter()
        .flat_map_iter(|t| {
            let [a, b, c] = *t;
            let longest = [(a, b), (b, c), (c, a)]
                .iter()
                .map(|(p, q)| {
                    let d = [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
                    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
                })
                .fold(0.0f64, f64::max);
            let n = ((longest / 0.5).ceil() as usize).max(1);
            (0..=n).flat_map(move |ii| {
                (0..=n - ii).map(move |jj| {
                    let (s, r) = (ii as f64 / n as f64, jj as f64 / n as f64);
                    [0, 1, 2].map(|k| a[k] + s * (b[k] - a[k]) + r * (c[k] - a[k]))
                })
            })
        })
        .filter(|p| !covered(*p))
        .filter(|p| {
            // Samples beyond the lattice belong to some other fill.
            (0..3).all(|k| p[k] >= -0.5 && p[k] < lattice.dims[k] as f64 - 0.5)
        })
        .map(|p| {
            let r = p.map(f64::round);
            let d2 = (0..3).map(|k| (p[k] - r[k]).powi(2)).sum::<f64>();
            (key(p), d2, p)
        })
        .collect();
    samples.par_sort_unstable_by(|x, y| {
        x.0.cmp(&y.0)
            .then(x.1.total_cmp(&y.1))
            .then(x.2[0].total_cmp(&y.2[0]))
            .then(x.2[1].total_cmp(&y.2[1]))
            .then(x.2[2].total_cmp(&y.2[2]))
    });
    samples.dedup_by_key(|s| s.0);
    thin_out(samples.into_iter().map(|s| s.2), MIN_SURFACE_GAP)
}

/// Surface particles closer than this (lattice units) to an earlier one
/// are dropped: the two faces of a slab thinner than dx/2 get one layer.
const MIN_SURFACE_GAP: f64 = 0.5;

/// Greedy thinning in the given (deterministic) order.
fn thin_out(points: impl Iterator<Item = Vec3>, gap: f64) -> Vec<Vec3> {
    let mut cells: HashMap<[i64; 3], Vec<Vec3>> = HashMap::new();
    let mut kept = Vec::new();
    let cell_of = |p: Vec3| p.map(|c| (c / gap).floor() as i64);
    for p in points {
        let c = cell_of(p);
        let mut clear = true;
        'search: for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    if let Some(list) = cells.get(&[c[0] + dx, c[1] + dy, c[2] + dz])
                        && list
                            .iter()
                            .any(|q| (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>() < gap * gap)
                    {
                        clear = false;
                        break 'search;
                    }
                }
            }
        }
        if clear {
            cells.entry(c).or_default().push(p);
            kept.push(p);
        }
    }
    kept
}
