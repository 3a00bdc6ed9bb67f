//! A cubic lattice of candidate particle sites.

use crate::mesh::Vec3;

/// Sites `origin + (i, j, k)·spacing` for `i < dims[0]`, `j < dims[1]`,
/// `k < dims[2]`; linear index `(k·ny + j)·nx + i` (x fastest).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Lattice {
    pub origin: Vec3,
    pub spacing: f64,
    pub dims: [usize; 3],
}

impl Lattice {
    pub fn len(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        (k * self.dims[1] + j) * self.dims[0] + i
    }

    pub fn ijk(&self, index: usize) -> [usize; 3] {
        let nx = self.dims[0];
        let ny = self.dims[1];
        [index % nx, (index / nx) % ny, index / (nx * ny)]
    }

    pub fn site(&self, i: usize, j: usize, k: usize) -> Vec3 {
        [
            self.origin[0] + i as f64 * self.spacing,
            self.origin[1] + j as f64 * self.spacing,
            self.origin[2] + k as f64 * self.spacing,
        ]
    }

    /// Position in lattice units: site (i,j,k) is at (i,j,k).
    pub fn to_units(&self, p: Vec3) -> Vec3 {
        [
            (p[0] - self.origin[0]) / self.spacing,
            (p[1] - self.origin[1]) / self.spacing,
            (p[2] - self.origin[2]) / self.spacing,
        ]
    }

    pub fn from_units(&self, u: Vec3) -> Vec3 {
        [
            self.origin[0] + u[0] * self.spacing,
            self.origin[1] + u[1] * self.spacing,
            self.origin[2] + u[2] * self.spacing,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_round_trip() {
        let l = Lattice {
            origin: [1.0, 2.0, 3.0],
            spacing: 0.5,
            dims: [4, 3, 2],
        };
        assert_eq!(l.len(), 24);
        for n in 0..l.len() {
            let [i, j, k] = l.ijk(n);
            assert_eq!(l.index(i, j, k), n);
        }
        assert_eq!(l.site(1, 2, 1), [1.5, 3.0, 3.5]);
        assert_eq!(l.to_units([1.5, 3.0, 3.5]), [1.0, 2.0, 1.0]);
    }
}
