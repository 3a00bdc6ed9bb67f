//! "Is any triangle within r of this point?" on a uniform grid of
//! triangle buckets; used to keep only the fixed particles within the
//! fill depth of the surface.

use rayon::prelude::*;

use crate::mesh::{Vec3, add, dot, scale, sub};

pub(crate) struct TriangleGrid<'a> {
    tris: &'a [[Vec3; 3]],
    origin: Vec3,
    cell: f64,
    dims: [usize; 3],
    offsets: Vec<usize>,
    ids: Vec<u32>,
}

impl<'a> TriangleGrid<'a> {
    /// Buckets of edge `cell` covering the box `[lo, hi]` (triangles outside are clipped).
    pub fn new(tris: &'a [[Vec3; 3]], lo: Vec3, hi: Vec3, cell: f64) -> Self {
        let dims = [0, 1, 2].map(|k| (((hi[k] - lo[k]) / cell).floor() as usize + 1).max(1));
        let range = |t: &[Vec3; 3]| -> Option<[[usize; 2]; 3]> {
            let mut r = [[0usize; 2]; 3];
            for k in 0..3 {
                let mn = t[0][k].min(t[1][k]).min(t[2][k]);
                let mx = t[0][k].max(t[1][k]).max(t[2][k]);
                let a = ((mn - lo[k]) / cell).floor();
                let b = ((mx - lo[k]) / cell).floor();
                if b < 0.0 || a > (dims[k] - 1) as f64 {
                    return None;
                }
                r[k] = [a.max(0.0) as usize, (b as usize).min(dims[k] - 1)];
            }
            Some(r)
        };
        let ranges: Vec<Option<[[usize; 2]; 3]>> = tris.par_iter().map(range).collect();
        let n = dims[0] * dims[1] * dims[2];
        let mut counts = vec![0usize; n + 1];
        let each = |r: &[[usize; 2]; 3], f: &mut dyn FnMut(usize)| {
            for z in r[2][0]..=r[2][1] {
                for y in r[1][0]..=r[1][1] {
                    for x in r[0][0]..=r[0][1] {
                        f((z * dims[1] + y) * dims[0] + x);
                    }
                }
            }
        };
        for r in ranges.iter().flatten() {
            each(r, &mut |c| counts[c + 1] += 1);
        }
        for c in 0..n {
            counts[c + 1] += counts[c];
        }
        let mut fill = counts.clone();
        let mut ids = vec![0u32; counts[n]];
        for (id, r) in ranges.iter().enumerate() {
            if let Some(r) = r {
                each(r, &mut |c| {
                    ids[fill[c]] = id as u32;
                    fill[c] += 1;
                });
            }
        }
        TriangleGrid {
            tris,
            origin: lo,
            cell,
            dims,
            offsets: counts,
            ids,
        }
    }

    /// Whether some triangle lies within `r` of `p`.
    pub fn any_within(&self, p: Vec3, r: f64) -> bool {
        let r2 = r * r;
        let mut lo = [0usize; 3];
        let mut hi = [0usize; 3];
        for k in 0..3 {
            let a = ((p[k] - r - self.origin[k]) / self.cell).floor();
            let b = ((p[k] + r - self.origin[k]) / self.cell).floor();
            if b < 0.0 || a > (self.dims[k] - 1) as f64 {
                return false;
            }
            lo[k] = a.max(0.0) as usize;
            hi[k] = (b as usize).min(self.dims[k] - 1);
        }
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                for x in lo[0]..=hi[0] {
                    let c = (z * self.dims[1] + y) * self.dims[0] + x;
                    for &id in &self.ids[self.offsets[c]..self.offsets[c + 1]] {
                        let q = closest_point(p, &self.tris[id as usize]);
                        let d = sub(p, q);
                        if dot(d, d) <= r2 {
                            return true;
                        }
                    }
                }
            }
        }
        false
    }
}

/// The point of triangle `t` closest to `p` (Voronoi regions of the
/// vertices, edges and face, after Ericson, Real-Time Collision Detection §5.1.5).
pub(crate) fn closest_point(p: Vec3, t: &[Vec3; 3]) -> Vec3 {
    let [a, b, c] = *t;
    let ab = sub(b, a);
    let ac = sub(c, a);
    let ap = sub(p, a);
    let d1 = dot(ab, ap);
    let d2 = dot(ac, ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = sub(p, b);
    let d3 = dot(ab, bp);
    let d4 = dot(ac, bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return add(a, scale(ab, d1 / (d1 - d3)));
    }
    let cp = sub(p, c);
    let d5 = dot(ab, cp);
    let d6 = dot(ac, cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return add(a, scale(ac, d2 / (d2 - d6)));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return add(b, scale(sub(c, b), (d4 - d3) / ((d4 - d3) + (d5 - d6))));
    }
    let denom = va + vb + vc;
    if denom == 0.0 {
        // Degenerate triangle: the nearest of its vertices is close enough.
        return [a, b, c]
            .into_iter()
            .min_by(|x, y| dot(sub(p, *x), sub(p, *x)).total_cmp(&dot(sub(p, *y), sub(p, *y))))
            .unwrap_or(a);
    }
    let v = vb / denom;
    let w = vc / denom;
    add(a, add(scale(ab, v), scale(ac, w)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_point_regions() {
        let t = [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0]];
        assert_eq!(closest_point([0.5, 0.5, 3.0], &t), [0.5, 0.5, 0.0]);
        assert_eq!(closest_point([-1.0, -1.0, 0.0], &t), [0.0, 0.0, 0.0]);
        assert_eq!(closest_point([1.0, -5.0, 1.0], &t), [1.0, 0.0, 0.0]);
        assert_eq!(closest_point([3.0, 3.0, 0.0], &t), [1.0, 1.0, 0.0]);
    }

    #[test]
    fn grid_query_matches_brute_force() {
        let tris: Vec<[Vec3; 3]> = (0..50)
            .map(|i| {
                let f = i as f64;
                [
                    [f * 0.7 % 9.0, f * 1.3 % 7.0, f * 0.9 % 5.0],
                    [(f * 0.7 % 9.0) + 1.0, f * 1.3 % 7.0, f * 0.9 % 5.0],
                    [f * 0.7 % 9.0, (f * 1.3 % 7.0) + 0.5, (f * 0.9 % 5.0) + 0.8],
                ]
            })
            .collect();
        let g = TriangleGrid::new(&tris, [0.0; 3], [10.0, 8.0, 6.0], 1.5);
        for i in 0..300 {
            let f = i as f64;
            let p = [
                f * 0.37 % 11.0 - 0.5,
                f * 0.53 % 9.0 - 0.5,
                f * 0.29 % 7.0 - 0.5,
            ];
            let r = 0.2 + (f * 0.11 % 1.3);
            let brute = tris.iter().any(|t| {
                let d = sub(p, closest_point(p, t));
                dot(d, d) <= r * r
            });
            assert_eq!(g.any_within(p, r), brute, "{p:?} {r}");
        }
    }
}
