//! The cell grid of the SP stage: cell index per particle, counting sort by
//! cell with an exclusive prefix sum, and cell ranges — O(N + M), the same
//! algorithm a GPU runs (atomic histogram, scan, scatter), written here
//! sequentially for the histogram/scan and in parallel for the gather.
//!
//! Cells are at least one support radius (2 h_max) wide, so all neighbours
//! of a particle lie in the 3×3×3 block around its cell. On periodic axes
//! the block wraps and distances use the minimum image; on the others
//! positions outside the box are clamped into the edge cells, which keeps
//! every pair within one cell of each other (clamping is 1-Lipschitz).

use crate::config::DomainBox;
use crate::error::SolverError;
use crate::state::DEAD;

#[derive(Debug, Clone, Default)]
pub struct CellGrid {
    pub origin: [f32; 3],
    pub cell: [f32; 3],
    pub dims: [usize; 3],
    pub periodic: [bool; 3],
    pub lengths: [f32; 3],
    /// cell_start[c]..cell_start[c+1] are the sorted particles of cell c;
    /// the last entry is the number of live (non-dead) particles, dead ones
    /// follow it.
    pub cell_start: Vec<u32>,
    /// Cell of every sorted particle (dead: the sentinel `n_cells()`).
    pub cell_of: Vec<u32>,
    /// Distinct neighbour offsets per axis for the current dims.
    offsets: [[i32; 3]; 3],
    offset_count: [usize; 3],
}

impl CellGrid {
    pub fn n_cells(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    pub fn live_count(&self) -> usize {
        self.cell_start.last().copied().unwrap_or(0) as usize
    }

    /// Sets up cells of at least `support` for the domain.
    pub fn configure(&mut self, domain: &DomainBox, support: f32) -> Result<(), SolverError> {
        if !(support.is_finite() && support > 0.0) {
            return Err(SolverError::State(format!(
                "kernel support {support} is not a positive number (smoothing lengths broken)"
            )));
        }
        for a in 0..3 {
            let len = domain.length(a);
            self.lengths[a] = len;
            self.periodic[a] = domain.periodic[a];
            self.origin[a] = domain.min[a];
            let n = if domain.periodic[a] {
                if len < 2.0 * support {
                    return Err(SolverError::State(format!(
                        "periodic axis {} is {len} long, less than two kernel supports ({}): a particle would meet the same neighbour twice",
                        ["x", "y", "z"][a],
                        2.0 * support
                    )));
                }
                ((len / support).floor() as usize).max(1)
            } else {
                ((len / support).ceil() as usize).max(1)
            };
            self.dims[a] = n;
            self.cell[a] = if domain.periodic[a] {
                len / n as f32
            } else {
                support
            };
            let cand: Vec<i32> = match n {
                1 => vec![0],
                2 if domain.periodic[a] => vec![0, 1],
                _ => vec![-1, 0, 1],
            };
            self.offset_count[a] = cand.len();
            for (k, o) in cand.iter().enumerate() {
                self.offsets[a][k] = *o;
            }
        }
        let m = self.n_cells();
        if m > 1usize << 31 {
            return Err(SolverError::State(format!(
                "{m} cells: domain too large for its spacing"
            )));
        }
        Ok(())
    }

    #[inline]
    fn cell_coord(&self, p: &[f32; 3]) -> [usize; 3] {
        let mut c = [0usize; 3];
        for a in 0..3 {
            let t = ((p[a] - self.origin[a]) / self.cell[a]).floor();
            let n = self.dims[a] as i64;
            let k = t as i64;
            c[a] = if self.periodic[a] {
                k.rem_euclid(n) as usize
            } else {
                k.clamp(0, n - 1) as usize
            };
        }
        c
    }

    #[inline]
    fn linear(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// Counting sort by cell. Returns the permutation (new k ← old perm[k]).
    pub fn sort(&mut self, pos: &[[f32; 3]], kind: &[u8]) -> Vec<u32> {
        use rayon::prelude::*;
        let n = pos.len();
        let m = self.n_cells();
        let cells: Vec<u32> = pos
            .par_iter()
            .zip(kind.par_iter())
            .map(|(p, &k)| {
                if k == DEAD {
                    m as u32
                } else {
                    self.linear(self.cell_coord(p)) as u32
                }
            })
            .collect();
        let mut start = vec![0u32; m + 2];
        for &c in &cells {
            start[c as usize + 1] += 1;
        }
        for c in 0..=m {
            start[c + 1] += start[c];
        }
        let mut cursor = start.clone();
        let mut perm = vec![0u32; n];
        for (i, &c) in cells.iter().enumerate() {
            let slot = &mut cursor[c as usize];
            perm[*slot as usize] = i as u32;
            *slot += 1;
        }
        self.cell_of = perm.iter().map(|&i| cells[i as usize]).collect();
        start.truncate(m + 1);
        self.cell_start = start;
        perm
    }

    /// Displacement pᵢ − pⱼ with the minimum image on periodic axes.
    #[inline(always)]
    pub fn delta(&self, pi: &[f32; 3], pj: &[f32; 3]) -> [f32; 3] {
        let mut d = [pi[0] - pj[0], pi[1] - pj[1], pi[2] - pj[2]];
        if !(self.periodic[0] || self.periodic[1] || self.periodic[2]) {
            return d;
        }
        for ((da, &periodic), &l) in d.iter_mut().zip(&self.periodic).zip(&self.lengths) {
            if periodic {
                if *da > 0.5 * l {
                    *da -= l;
                } else if *da < -0.5 * l {
                    *da += l;
                }
            }
        }
        d
    }

    /// Calls `f(j)` for every live particle in the 27 (or fewer, distinct)
    /// cells around sorted particle `i`.
    #[inline(always)]
    pub fn for_neighbours(&self, i: usize, f: impl FnMut(usize)) {
        let c = self.cell_of[i] as usize;
        let (nx, ny) = (self.dims[0], self.dims[1]);
        self.for_block([c % nx, (c / nx) % ny, c / (nx * ny)], f);
    }

    /// Calls `f(j)` for every live particle in the cells around an
    /// arbitrary point (a tracer's, a statistics point): the block of the
    /// cell `p` falls in, clamped or wrapped like a particle's, in
    /// [`CellGrid::for_neighbours`]' order. Nothing before the first SP.
    #[inline(always)]
    pub fn for_point(&self, p: &[f32; 3], f: impl FnMut(usize)) {
        if self.cell_start.len() != self.n_cells() + 1 {
            return;
        }
        self.for_block(self.cell_coord(p), f);
    }

    /// The particles of the cells around cell `home`, z, then y, then x.
    #[inline(always)]
    fn for_block(&self, home: [usize; 3], mut f: impl FnMut(usize)) {
        let mut ax = [[0usize; 3]; 3];
        let mut cnt = [0usize; 3];
        for a in 0..3 {
            let n = self.dims[a] as i64;
            for k in 0..self.offset_count[a] {
                let t = home[a] as i64 + self.offsets[a][k] as i64;
                let t = if self.periodic[a] {
                    t.rem_euclid(n)
                } else if t < 0 || t >= n {
                    continue;
                } else {
                    t
                };
                ax[a][cnt[a]] = t as usize;
                cnt[a] += 1;
            }
        }
        for &z in &ax[2][..cnt[2]] {
            for &y in &ax[1][..cnt[1]] {
                let row = self.linear([0, y, z]);
                for &x in &ax[0][..cnt[0]] {
                    let cell = row + x;
                    let (s, e) = (self.cell_start[cell], self.cell_start[cell + 1]);
                    (s as usize..e as usize).for_each(&mut f);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state::GAS;

    fn brute(pos: &[[f32; 3]], g: &CellGrid, i: usize, r: f32) -> Vec<usize> {
        let mut v: Vec<usize> = (0..pos.len())
            .filter(|&j| {
                let d = g.delta(&pos[i], &pos[j]);
                (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() < r
            })
            .collect();
        v.sort();
        v
    }

    #[test]
    fn sorted_neighbours_match_brute_force_with_periodic_axes() {
        // A pseudo-random cloud, some points outside the box on the open axis.
        let mut s = 12345u64;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 33) as f32) / (1u64 << 31) as f32
        };
        let n = 600;
        let mut pos: Vec<[f32; 3]> = (0..n)
            .map(|_| [rnd() * 1.0, rnd() * 0.7, rnd() * 1.4 - 0.2])
            .collect();
        let kind = vec![GAS; n];
        let domain = DomainBox {
            min: [0.0, 0.0, 0.0],
            max: [1.0, 0.7, 1.0],
            periodic: [true, true, false],
        };
        let support = 0.3;
        let mut g = CellGrid::default();
        g.configure(&domain, support).unwrap();
        let perm = g.sort(&pos, &kind);
        pos = perm.iter().map(|&k| pos[k as usize]).collect();
        // Sorted order: cell indices non-decreasing.
        assert!(g.cell_of.windows(2).all(|w| w[0] <= w[1]));
        for i in (0..n).step_by(7) {
            let mut found = Vec::new();
            g.for_neighbours(i, |j| {
                let d = g.delta(&pos[i], &pos[j]);
                if (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() < support {
                    found.push(j);
                }
            });
            found.sort();
            assert_eq!(found, brute(&pos, &g, i, support), "particle {i}");
        }
    }

    #[test]
    fn too_short_periodic_axis_is_an_error() {
        let domain = DomainBox {
            min: [0.0; 3],
            max: [0.5, 1.0, 1.0],
            periodic: [true, false, false],
        };
        let mut g = CellGrid::default();
        assert!(g.configure(&domain, 0.3).is_err());
    }
}
