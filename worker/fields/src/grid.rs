//! A regular 2D grid of named f32 fields on a plane in 3D: the slice
//! product, laid out so it maps one-to-one onto `foxglove.Grid`.
//!
//! Ordering: cell `(col, row)` is stored at `row * columns + col`. Columns
//! advance along `u_axis`, rows along `v_axis`; row 0 is the lowest `v`
//! (for a horizontal slice the southern/upstream-lowest y, for a vertical
//! one the lowest z). `origin` is the *corner* of cell (0, 0), as in
//! `foxglove.Grid`'s pose; the sample point of a cell is its centre.

use serde::{Deserialize, Serialize};

/// What a cell's sample point lies in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[repr(u8)]
pub enum CellClass {
    Fluid = 0,
    /// Inside the building or the ground (fixed particles dominate).
    Solid = 1,
    /// Outside the particle domain.
    Empty = 2,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GridField {
    pub name: String,
    pub unit: String,
    /// `columns * rows` values, NaN where the cell is not fluid.
    pub values: Vec<f32>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    /// Slice name, e.g. `z002m`; the MCAP topic is `/slices/<name>`.
    pub name: String,
    /// Human description of the plane, e.g. `z = 2.0 m above ground`.
    pub plane_label: String,
    /// Axis letters of `u` and `v` for the image axes (`x`, `y` or `z`).
    pub axis_names: [char; 2],
    pub origin: [f64; 3],
    pub u_axis: [f64; 3],
    pub v_axis: [f64; 3],
    pub cell_size: f64,
    pub columns: usize,
    pub rows: usize,
    pub fields: Vec<GridField>,
    pub cells: Vec<CellClass>,
    pub sim_time_s: f64,
}

impl Grid {
    pub fn index(&self, col: usize, row: usize) -> usize {
        row * self.columns + col
    }

    /// World position of the centre of cell `(col, row)`.
    pub fn cell_centre(&self, col: usize, row: usize) -> [f64; 3] {
        let a = (col as f64 + 0.5) * self.cell_size;
        let b = (row as f64 + 0.5) * self.cell_size;
        [
            self.origin[0] + a * self.u_axis[0] + b * self.v_axis[0],
            self.origin[1] + a * self.u_axis[1] + b * self.v_axis[1],
            self.origin[2] + a * self.u_axis[2] + b * self.v_axis[2],
        ]
    }

    /// In-plane coordinates (along `u`, along `v`) of the grid's corner, for axes.
    pub fn plane_origin(&self) -> [f64; 2] {
        [dot(self.origin, self.u_axis), dot(self.origin, self.v_axis)]
    }

    pub fn field(&self, name: &str) -> Option<&GridField> {
        self.fields.iter().find(|f| f.name == name)
    }

    /// Fraction of cells that are fluid.
    pub fn fluid_fraction(&self) -> f64 {
        if self.cells.is_empty() {
            return 0.0;
        }
        let n = self
            .cells
            .iter()
            .filter(|c| **c == CellClass::Fluid)
            .count();
        n as f64 / self.cells.len() as f64
    }

    /// Orientation (x, y, z, w) that maps the grid's local x/y onto `u`/`v`,
    /// for `foxglove.Grid.pose.orientation`.
    pub fn orientation_quaternion(&self) -> [f64; 4] {
        let u = self.u_axis;
        let v = self.v_axis;
        let n = cross(u, v);
        // Rotation matrix with columns u, v, n.
        let m = [[u[0], v[0], n[0]], [u[1], v[1], n[1]], [u[2], v[2], n[2]]];
        quaternion_from_matrix(m)
    }

    /// Cell data interleaved for `foxglove.Grid`: every cell holds all fields
    /// as little-endian f32 in `fields` order; `cell_stride = 4 * fields`,
    /// `row_stride = columns * cell_stride`.
    pub fn interleaved_le_bytes(&self) -> Vec<u8> {
        let n = self.columns * self.rows;
        let mut out = Vec::with_capacity(n * 4 * self.fields.len());
        for i in 0..n {
            for f in &self.fields {
                out.extend_from_slice(&f.values[i].to_le_bytes());
            }
        }
        out
    }

    pub fn cell_stride(&self) -> usize {
        4 * self.fields.len()
    }

    pub fn row_stride(&self) -> usize {
        self.columns * self.cell_stride()
    }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn quaternion_from_matrix(m: [[f64; 3]; 3]) -> [f64; 4] {
    let trace = m[0][0] + m[1][1] + m[2][2];
    let (x, y, z, w);
    if trace > 0.0 {
        let s = (trace + 1.0).sqrt() * 2.0;
        w = 0.25 * s;
        x = (m[2][1] - m[1][2]) / s;
        y = (m[0][2] - m[2][0]) / s;
        z = (m[1][0] - m[0][1]) / s;
    } else if m[0][0] > m[1][1] && m[0][0] > m[2][2] {
        let s = (1.0 + m[0][0] - m[1][1] - m[2][2]).sqrt() * 2.0;
        w = (m[2][1] - m[1][2]) / s;
        x = 0.25 * s;
        y = (m[0][1] + m[1][0]) / s;
        z = (m[0][2] + m[2][0]) / s;
    } else if m[1][1] > m[2][2] {
        let s = (1.0 + m[1][1] - m[0][0] - m[2][2]).sqrt() * 2.0;
        w = (m[0][2] - m[2][0]) / s;
        x = (m[0][1] + m[1][0]) / s;
        y = 0.25 * s;
        z = (m[1][2] + m[2][1]) / s;
    } else {
        let s = (1.0 + m[2][2] - m[0][0] - m[1][1]).sqrt() * 2.0;
        w = (m[1][0] - m[0][1]) / s;
        x = (m[0][2] + m[2][0]) / s;
        y = (m[1][2] + m[2][1]) / s;
        z = 0.25 * s;
    }
    [x, y, z, w]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
        let [x, y, z, w] = q;
        let u = [x, y, z];
        let t = cross(u, v).map(|c| 2.0 * c);
        let c = cross(u, t);
        [
            v[0] + w * t[0] + c[0],
            v[1] + w * t[1] + c[1],
            v[2] + w * t[2] + c[2],
        ]
    }

    #[test]
    fn quaternion_maps_local_axes_onto_plane_axes() {
        for (u, v) in [
            ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
            ([1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
            ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]),
        ] {
            let g = Grid {
                name: "g".into(),
                plane_label: String::new(),
                axis_names: ['x', 'y'],
                origin: [0.0; 3],
                u_axis: u,
                v_axis: v,
                cell_size: 1.0,
                columns: 1,
                rows: 1,
                fields: vec![],
                cells: vec![CellClass::Fluid],
                sim_time_s: 0.0,
            };
            let q = g.orientation_quaternion();
            let ru = rotate(q, [1.0, 0.0, 0.0]);
            let rv = rotate(q, [0.0, 1.0, 0.0]);
            for a in 0..3 {
                assert!((ru[a] - u[a]).abs() < 1e-12, "{ru:?} vs {u:?}");
                assert!((rv[a] - v[a]).abs() < 1e-12, "{rv:?} vs {v:?}");
            }
        }
    }
}
