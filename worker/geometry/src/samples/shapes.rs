//! Analytic solids and surfaces: boxes, spheres, tori, plates.

use std::f64::consts::PI;

use super::builder::Builder;
use crate::mesh::{Mesh, Vec3};

/// The box `[min, max]` as 12 outward-facing triangles.
pub fn cuboid(min: Vec3, max: Vec3) -> Mesh {
    let mut b = Builder::default();
    let v: Vec<usize> = (0..8)
        .map(|i| {
            b.vertex([
                if i & 1 == 0 { min[0] } else { max[0] },
                if i & 2 == 0 { min[1] } else { max[1] },
                if i & 4 == 0 { min[2] } else { max[2] },
            ])
        })
        .collect();
    for q in [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ] {
        b.quad(v[q[0]], v[q[1]], v[q[2]], v[q[3]]);
    }
    b.into_solid()
}

/// A cube of edge `edge_m` standing on z = 0, centred on the z axis.
pub fn cube(edge_m: f64) -> Mesh {
    let h = 0.5 * edge_m;
    cuboid([-h, -h, 0.0], [h, h, edge_m])
}

/// A box with a closed cavity: the outer box with outward normals and the
/// cavity's box with inward normals.
pub fn hollow_box(outer: (Vec3, Vec3), cavity: (Vec3, Vec3)) -> Mesh {
    let mut m = cuboid(outer.0, outer.1);
    let inner = cuboid(cavity.0, cavity.1);
    m.triangles.extend(inner.triangles.into_iter().map(|mut t| {
        t.vertices.swap(1, 2);
        t
    }));
    m
}

/// A UV sphere with `rings` latitude bands and `segments` longitudes.
pub fn sphere(centre: Vec3, radius: f64, rings: usize, segments: usize) -> Mesh {
    let rings = rings.max(2);
    let segments = segments.max(3);
    let mut b = Builder::default();
    let north = b.vertex([centre[0], centre[1], centre[2] + radius]);
    let south = b.vertex([centre[0], centre[1], centre[2] - radius]);
    let mut ring = Vec::new();
    for i in 1..rings {
        let th = PI * i as f64 / rings as f64;
        let row: Vec<usize> = (0..segments)
            .map(|j| {
                let ph = 2.0 * PI * j as f64 / segments as f64;
                b.vertex([
                    centre[0] + radius * th.sin() * ph.cos(),
                    centre[1] + radius * th.sin() * ph.sin(),
                    centre[2] + radius * th.cos(),
                ])
            })
            .collect();
        ring.push(row);
    }
    for j in 0..segments {
        let k = (j + 1) % segments;
        b.tri(north, ring[0][j], ring[0][k]);
        for r in 0..ring.len() - 1 {
            b.quad(ring[r][j], ring[r + 1][j], ring[r + 1][k], ring[r][k]);
        }
        let last = ring.len() - 1;
        b.tri(south, ring[last][k], ring[last][j]);
    }
    b.into_solid()
}

/// A torus around the z axis through `centre`: tube radius `minor` at
/// distance `major` from the axis.
pub fn torus(centre: Vec3, major: f64, minor: f64, n_major: usize, n_minor: usize) -> Mesh {
    let mut b = Builder::default();
    let grid: Vec<Vec<usize>> = (0..n_major)
        .map(|i| {
            let u = 2.0 * PI * i as f64 / n_major as f64;
            (0..n_minor)
                .map(|j| {
                    let v = 2.0 * PI * j as f64 / n_minor as f64;
                    let r = major + minor * v.cos();
                    b.vertex([
                        centre[0] + r * u.cos(),
                        centre[1] + r * u.sin(),
                        centre[2] + minor * v.sin(),
                    ])
                })
                .collect()
        })
        .collect();
    for i in 0..n_major {
        for j in 0..n_minor {
            let (i2, j2) = ((i + 1) % n_major, (j + 1) % n_minor);
            b.quad(grid[i][j], grid[i2][j], grid[i2][j2], grid[i][j2]);
        }
    }
    b.into_solid()
}

/// An open, zero-thickness plate: the parallelogram `corner + s·a + t·b`,
/// s, t ∈ [0, 1], split into `n × n` quads.
pub fn plate(corner: Vec3, a: Vec3, b: Vec3, n: usize) -> Mesh {
    let n = n.max(1);
    let mut m = Builder::default();
    let grid: Vec<Vec<usize>> = (0..=n)
        .map(|i| {
            (0..=n)
                .map(|j| {
                    let (s, t) = (i as f64 / n as f64, j as f64 / n as f64);
                    m.vertex([0, 1, 2].map(|k| corner[k] + s * a[k] + t * b[k]))
                })
                .collect()
        })
        .collect();
    for i in 0..n {
        for j in 0..n {
            m.quad(
                grid[i][j],
                grid[i + 1][j],
                grid[i + 1][j + 1],
                grid[i][j + 1],
            );
        }
    }
    m.into_mesh()
}
