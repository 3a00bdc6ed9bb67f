//! Ray parity per lattice column: every column of sites parallel to one
//! axis is one ray, crossed with every triangle once; the crossings are
//! kept sorted so that any site of the column is classified by counting
//! the crossings below it (seed paper Fig. 2, one ray for a whole column
//! instead of one per point).
//!
//! Rays that pass exactly through an edge or a vertex are resolved by
//! symbolic perturbation: the ray is moved by (ε, ε²) in the projection
//! plane, and every edge is evaluated with its endpoints in a canonical
//! order, so two triangles sharing an edge always agree about which of
//! them the ray hits. A closed surface is therefore crossed an even number
//! of times by every column, even on meshes aligned with the lattice.

use rayon::prelude::*;

use crate::mesh::Vec3;

/// Sorted crossings of every column along `axis`, in lattice units.
pub(crate) struct Columns {
    /// The two in-plane axes: column (iu, iv) has index `iv·nu + iu`.
    pub u: usize,
    pub v: usize,
    pub nu: usize,
    offsets: Vec<usize>,
    t: Vec<f64>,
}

impl Columns {
    pub fn column(&self, iu: usize, iv: usize) -> &[f64] {
        let c = iv * self.nu + iu;
        &self.t[self.offsets[c]..self.offsets[c + 1]]
    }
}

/// Crossings of the columns along `axis` of a lattice with `dims` sites;
/// `tris` are in lattice units (site (i,j,k) at (i,j,k)).
pub(crate) fn crossings(tris: &[[Vec3; 3]], dims: [usize; 3], axis: usize) -> Columns {
    let u = (axis + 1) % 3;
    let v = (axis + 2) % 3;
    let (nu, nv) = (dims[u], dims[v]);
    let mut rows: Vec<Vec<u32>> = vec![Vec::new(); nv];
    for (id, t) in tris.iter().enumerate() {
        if let Some((lo, hi)) = index_range(t.map(|p| p[v]), nv) {
            for row in &mut rows[lo..=hi] {
                row.push(id as u32);
            }
        }
    }
    let per_row: Vec<Vec<Vec<f64>>> = rows
        .par_iter()
        .enumerate()
        .map(|(iv, ids)| {
            let mut cols: Vec<Vec<f64>> = vec![Vec::new(); nu];
            let q_v = iv as f64;
            for &id in ids {
                let t = &tris[id as usize];
                let p = t.map(|x| [x[u], x[v]]);
                let Some((lo, hi)) = index_range(t.map(|x| x[u]), nu) else {
                    continue;
                };
                for (iu, col) in cols.iter_mut().enumerate().take(hi + 1).skip(lo) {
                    if let Some(w) = hit([iu as f64, q_v], p) {
                        let along = w[0] * t[0][axis] + w[1] * t[1][axis] + w[2] * t[2][axis];
                        col.push(along);
                    }
                }
            }
            for c in &mut cols {
                c.sort_unstable_by(f64::total_cmp);
            }
            cols
        })
        .collect();
    let mut offsets = Vec::with_capacity(nu * nv + 1);
    let total: usize = per_row.iter().flatten().map(Vec::len).sum();
    let mut t = Vec::with_capacity(total);
    offsets.push(0);
    for row in per_row {
        for col in row {
            t.extend_from_slice(&col);
            offsets.push(t.len());
        }
    }
    Columns {
        u,
        v,
        nu,
        offsets,
        t,
    }
}

/// Integer lattice indices within `[min, max]` of three coordinates, clipped to `0..n`.
fn index_range(c: [f64; 3], n: usize) -> Option<(usize, usize)> {
    let lo = c[0].min(c[1]).min(c[2]).ceil().max(0.0);
    let hi = c[0].max(c[1]).max(c[2]).floor().min(n as f64 - 1.0);
    if n == 0 || lo > hi {
        None
    } else {
        Some((lo as usize, hi as usize))
    }
}

/// Barycentric weights of `q` if the perturbed ray through `q` hits the
/// projected triangle `p`.
fn hit(q: [f64; 2], p: [[f64; 2]; 3]) -> Option<[f64; 3]> {
    let (e0, s0) = edge(p[1], p[2], q);
    let (e1, s1) = edge(p[2], p[0], q);
    let (e2, s2) = edge(p[0], p[1], q);
    if s0 == 0 || s0 != s1 || s1 != s2 {
        return None;
    }
    let sum = e0 + e1 + e2;
    if sum == 0.0 {
        return None;
    }
    // Weights are of one sign, so the crossing lies within the triangle.
    Some([e0 / sum, e1 / sum, e2 / sum])
}

/// The orientation of `q` against the directed edge a→b, and its sign
/// under the perturbation q + (ε, ε²). The value is computed with the
/// endpoints in lexicographic order, so it is the same number (up to sign)
/// for both triangles that share the edge.
fn edge(a: [f64; 2], b: [f64; 2], q: [f64; 2]) -> (f64, i8) {
    let flip = (b[0], b[1]) < (a[0], a[1]);
    let (lo, hi) = if flip { (b, a) } else { (a, b) };
    let e = (hi[0] - lo[0]) * (q[1] - lo[1]) - (hi[1] - lo[1]) * (q[0] - lo[0]);
    let s: i8 = if e > 0.0 {
        1
    } else if e < 0.0 {
        -1
    } else if hi[1] != lo[1] {
        if hi[1] > lo[1] { -1 } else { 1 }
    } else if hi[0] != lo[0] {
        1
    } else {
        0
    };
    if flip { (-e, -s) } else { (e, s) }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two triangles tiling the square [0,4]² (lattice aligned).
    fn square(z: f64) -> [[Vec3; 3]; 2] {
        let a = [0.0, 0.0, z];
        let b = [4.0, 0.0, z];
        let c = [4.0, 4.0, z];
        let d = [0.0, 4.0, z];
        [[a, b, c], [a, c, d]]
    }

    #[test]
    fn shared_edges_and_vertices_are_hit_once() {
        // Columns run through the square's corners, edges and diagonal.
        let tris = square(1.5);
        let cols = crossings(&tris, [6, 6, 3], 2);
        let mut hits = 0;
        for iv in 0..6 {
            for iu in 0..6 {
                let c = cols.column(iu, iv);
                assert!(c.len() <= 1, "column {iu},{iv}: {c:?}");
                hits += c.len();
                for &t in c {
                    assert_eq!(t, 1.5);
                }
            }
        }
        // A half-open tiling: 4×4 of the 5×5 grid points are inside.
        assert_eq!(hits, 16);
    }

    #[test]
    fn opposite_windings_agree() {
        // The same square written with reversed orientation is hit by the
        // same columns, so a closed box is always crossed an even number of times.
        let top = square(2.0);
        let bottom: Vec<[Vec3; 3]> = square(0.0).iter().map(|t| [t[0], t[2], t[1]]).collect();
        let both: Vec<[Vec3; 3]> = top.iter().copied().chain(bottom).collect();
        let cols = crossings(&both, [6, 6, 3], 2);
        for iv in 0..6 {
            for iu in 0..6 {
                assert_eq!(cols.column(iu, iv).len() % 2, 0);
            }
        }
    }
}
