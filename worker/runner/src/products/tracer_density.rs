//! Tracer density maps: how many airborne tracers each map cell of a slice
//! holds at the final snapshot (`slices/tracers_<slice>.png`, and the counts
//! as `/slices/tracers_<slice>` in `result.mcap`).
//!
//! A cell is the slice grid's square, one cell size thick across the plane:
//! the box `origin + a·u + b·v + n·normal` with `a, b` in the cell and
//! `n` in `[−cell/2, cell/2)`, so neighbouring cells and layers never share
//! a tracer. Counts are stored in every cell (a tracer may sit in a cell
//! whose centre is solid); the map paints the fluid ones. The final snapshot
//! rather than a mean over snapshots: a count of real tracers a user can
//! check against the `/tracers` cloud, and where the insects end up.

use aerosph_fields::{Grid, GridField};

/// The field name of the counts.
pub const FIELD: &str = "tracers";
/// Prefix of the density grids' names (`tracers_pedestrian`).
pub const PREFIX: &str = "tracers_";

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

/// The cell of `g` holding `p` (model frame), if any.
pub fn cell_of(g: &Grid, p: [f64; 3]) -> Option<usize> {
    let d = [p[0] - g.origin[0], p[1] - g.origin[1], p[2] - g.origin[2]];
    let cs = g.cell_size;
    let n = dot(d, cross(g.u_axis, g.v_axis));
    if !(n >= -0.5 * cs && n < 0.5 * cs) {
        return None;
    }
    let (a, b) = (
        (dot(d, g.u_axis) / cs).floor(),
        (dot(d, g.v_axis) / cs).floor(),
    );
    let inside = a >= 0.0 && b >= 0.0 && a < g.columns as f64 && b < g.rows as f64;
    inside.then(|| g.index(a as usize, b as usize))
}

/// The density grid of slice `g`: its geometry and cell classes, one field
/// of counts of `points` at `sim_time_s`.
pub fn density_grid(g: &Grid, points: &[[f64; 3]], sim_time_s: f64) -> Grid {
    let mut counts = vec![0f32; g.columns * g.rows];
    for &p in points {
        if let Some(i) = cell_of(g, p) {
            counts[i] += 1.0;
        }
    }
    Grid {
        name: format!("{PREFIX}{}", g.name),
        fields: vec![GridField {
            name: FIELD.to_string(),
            unit: "tracers".to_string(),
            values: counts,
        }],
        sim_time_s,
        ..g.clone()
    }
}

/// The largest count and the total of a density grid.
pub fn max_and_total(g: &Grid) -> (f32, f64) {
    let v = g.fields.first().map_or(&[][..], |f| &f.values[..]);
    let max = v.iter().copied().fold(0f32, f32::max);
    (max, v.iter().map(|&c| f64::from(c)).sum())
}

#[cfg(test)]
mod tests {
    use super::*;
    use aerosph_fields::CellClass;

    fn plan(z: f64) -> Grid {
        Grid {
            name: "pedestrian".into(),
            plane_label: String::new(),
            axis_names: ['x', 'y'],
            origin: [-2.0, -1.0, z],
            u_axis: [1.0, 0.0, 0.0],
            v_axis: [0.0, 1.0, 0.0],
            cell_size: 0.5,
            columns: 8,
            rows: 4,
            fields: vec![],
            cells: vec![CellClass::Fluid; 32],
            sim_time_s: 0.0,
        }
    }

    #[test]
    fn points_count_in_the_cell_and_layer_that_hold_them() {
        let g = plan(1.75);
        let pts = [
            [-1.9, -0.9, 1.75],  // cell (0, 0)
            [-1.6, -0.6, 1.99],  // cell (0, 0), within the layer's upper half
            [-1.6, -0.6, 2.0],   // on the layer's upper face: the next layer
            [-1.6, -0.6, 1.5],   // on its lower face: counts
            [1.99, 0.99, 1.75],  // cell (7, 3)
            [2.0, 0.0, 1.75],    // beyond the last column
            [-0.75, 0.25, 1.70], // cell (2, 2)
        ];
        let d = density_grid(&g, &pts, 3.0);
        assert_eq!(d.name, "tracers_pedestrian");
        assert_eq!(d.sim_time_s, 3.0);
        let v = &d.field(FIELD).unwrap().values;
        assert_eq!(v[g.index(0, 0)], 3.0);
        assert_eq!(v[g.index(7, 3)], 1.0);
        assert_eq!(v[g.index(2, 2)], 1.0);
        assert_eq!(max_and_total(&d), (3.0, 5.0));
    }

    #[test]
    fn a_vertical_plane_counts_across_its_normal() {
        // u = x, v = z: the normal is −y; the layer is y in (−0.25, 0.25].
        let mut g = plan(0.0);
        g.origin = [-2.0, 0.0, 0.0];
        g.v_axis = [0.0, 0.0, 1.0];
        let d = density_grid(&g, &[[0.1, 0.2, 0.6], [0.1, -0.3, 0.6]], 0.0);
        let v = &d.field(FIELD).unwrap().values;
        assert_eq!(v[g.index(4, 1)], 1.0);
        assert_eq!(max_and_total(&d).1, 1.0);
    }
}
