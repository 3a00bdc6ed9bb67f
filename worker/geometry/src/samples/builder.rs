//! Indexed mesh building: shared vertices are stored once, so solids made
//! here are watertight by construction (exact vertex welding).

use crate::mesh::{Mesh, Triangle, Vec3, cross, dot, sub};

#[derive(Default)]
pub struct Builder {
    verts: Vec<Vec3>,
    tris: Vec<[usize; 3]>,
}

impl Builder {
    pub fn vertex(&mut self, p: Vec3) -> usize {
        self.verts.push(p);
        self.verts.len() - 1
    }

    pub fn tri(&mut self, a: usize, b: usize, c: usize) {
        self.tris.push([a, b, c]);
    }

    /// Quad a-b-c-d (counter-clockwise seen from outside) as two triangles.
    pub fn quad(&mut self, a: usize, b: usize, c: usize, d: usize) {
        self.tri(a, b, c);
        self.tri(a, c, d);
    }

    /// Signed volume of the closed surface (positive for outward normals).
    fn signed_volume(&self) -> f64 {
        let o = self.verts.first().copied().unwrap_or([0.0; 3]);
        self.tris
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| sub(self.verts[i], o));
                dot(a, cross(b, c))
            })
            .sum::<f64>()
            / 6.0
    }

    /// The closed solid with outward normals.
    pub fn into_solid(mut self) -> Mesh {
        if self.signed_volume() < 0.0 {
            for t in &mut self.tris {
                t.swap(1, 2);
            }
        }
        self.into_mesh()
    }

    /// The surface as built (for open surfaces).
    pub fn into_mesh(self) -> Mesh {
        Mesh::new(
            self.tris
                .iter()
                .map(|t| Triangle {
                    vertices: t.map(|i| self.verts[i]),
                })
                .collect(),
        )
    }
}

/// Ear-clipping triangulation of a simple polygon given counter-clockwise
/// (indices into `pts`). Collinear vertices are kept and never become the
/// tip of a zero-area ear.
pub fn triangulate(pts: &[[f64; 2]]) -> Vec<[usize; 3]> {
    let mut idx: Vec<usize> = (0..pts.len()).collect();
    let mut out = Vec::with_capacity(pts.len().saturating_sub(2));
    let cross2 = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
        (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    };
    let mut guard = 0;
    while idx.len() > 3 && guard < 10 * pts.len() * pts.len() {
        guard += 1;
        let n = idx.len();
        let mut clipped = false;
        for i in 0..n {
            let (ia, ib, ic) = (idx[(i + n - 1) % n], idx[i], idx[(i + 1) % n]);
            let (a, b, c) = (pts[ia], pts[ib], pts[ic]);
            if cross2(a, b, c) <= 1e-12 {
                continue;
            }
            let blocked = idx.iter().any(|&j| {
                if j == ia || j == ib || j == ic {
                    return false;
                }
                let p = pts[j];
                cross2(a, b, p) >= 0.0 && cross2(b, c, p) >= 0.0 && cross2(c, a, p) >= 0.0
            });
            if blocked {
                continue;
            }
            out.push([ia, ib, ic]);
            idx.remove(i);
            clipped = true;
            break;
        }
        if !clipped {
            break;
        }
    }
    if idx.len() == 3 {
        out.push([idx[0], idx[1], idx[2]]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn staircase_with_collinear_points() {
        // A stepped profile with a vertex in the middle of the bottom edge.
        let p = [
            [0.0, 0.0],
            [1.0, 0.0],
            [2.0, 0.0],
            [2.0, 2.0],
            [1.0, 2.0],
            [1.0, 1.0],
            [0.0, 1.0],
        ];
        let t = triangulate(&p);
        assert_eq!(t.len(), p.len() - 2);
        let area: f64 = t
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| p[i]);
                0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
            })
            .sum();
        assert!((area - 3.0).abs() < 1e-12);
        assert!(t.iter().all(|t| {
            let [a, b, c] = t.map(|i| p[i]);
            (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) > 0.0
        }));
    }
}
