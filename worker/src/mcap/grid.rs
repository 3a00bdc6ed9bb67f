//! `aerosph_fields::Grid` (a slice) → `foxglove.Grid`.
//!
//! Cells carry every field of the slice interleaved as f32 (speed, ux, uy,
//! uz, p_pert, temperature_c, then a `solid` flag: 1 inside the building or
//! ground, 0 in air, NaN outside the domain). The pose puts cell (0, 0)'s
//! corner at the slice origin with local x/y along the slice's u/v axes.

use aerosph_fields::{CellClass, Grid as Slice};
use foxglove::messages::packed_element_field::NumericType;
use foxglove::messages::{Grid, PackedElementField, Pose, Quaternion, Vector2, Vector3};

use super::MODEL_FRAME;
use super::pointcloud::timestamp;

/// Name of the extra per-cell field that says what the cell is in.
pub const SOLID_FIELD: &str = "solid";

pub fn slice_to_grid(slice: &Slice, timestamp_ns: u64) -> Grid {
    let n = slice.columns * slice.rows;
    let nfields = slice.fields.len() + 1;
    let mut data = Vec::with_capacity(n * nfields * 4);
    for i in 0..n {
        for f in &slice.fields {
            let v = f.values.get(i).copied().unwrap_or(f32::NAN);
            data.extend_from_slice(&v.to_le_bytes());
        }
        let solid = match slice.cells.get(i) {
            Some(CellClass::Fluid) => 0.0f32,
            Some(CellClass::Solid) => 1.0,
            Some(CellClass::Empty) | None => f32::NAN,
        };
        data.extend_from_slice(&solid.to_le_bytes());
    }
    let mut fields: Vec<PackedElementField> = slice
        .fields
        .iter()
        .enumerate()
        .map(|(k, f)| PackedElementField {
            name: f.name.clone(),
            offset: 4 * k as u32,
            r#type: NumericType::Float32 as i32,
        })
        .collect();
    fields.push(PackedElementField {
        name: SOLID_FIELD.to_string(),
        offset: 4 * slice.fields.len() as u32,
        r#type: NumericType::Float32 as i32,
    });
    let q = slice.orientation_quaternion();
    let cell_stride = 4 * nfields as u32;
    Grid {
        timestamp: Some(timestamp(timestamp_ns)),
        frame_id: MODEL_FRAME.to_string(),
        pose: Some(Pose {
            position: Some(Vector3 {
                x: slice.origin[0],
                y: slice.origin[1],
                z: slice.origin[2],
            }),
            orientation: Some(Quaternion {
                x: q[0],
                y: q[1],
                z: q[2],
                w: q[3],
            }),
        }),
        column_count: slice.columns as u32,
        cell_size: Some(Vector2 {
            x: slice.cell_size,
            y: slice.cell_size,
        }),
        row_stride: cell_stride * slice.columns as u32,
        cell_stride,
        fields,
        data: data.into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use aerosph_fields::GridField;

    #[test]
    fn slice_cells_land_at_their_declared_offsets() {
        let slice = Slice {
            name: "z002m".into(),
            plane_label: "z = 2.0 m above ground".into(),
            axis_names: ['x', 'y'],
            origin: [-5.0, -3.0, 2.0],
            u_axis: [1.0, 0.0, 0.0],
            v_axis: [0.0, 1.0, 0.0],
            cell_size: 0.5,
            columns: 3,
            rows: 2,
            fields: vec![
                GridField {
                    name: "speed".into(),
                    unit: "m/s".into(),
                    values: vec![1.0, 2.0, 3.0, 4.0, 5.0, f32::NAN],
                },
                GridField {
                    name: "ux".into(),
                    unit: "m/s".into(),
                    values: vec![-1.0, -2.0, -3.0, -4.0, -5.0, f32::NAN],
                },
            ],
            cells: vec![
                CellClass::Fluid,
                CellClass::Fluid,
                CellClass::Fluid,
                CellClass::Fluid,
                CellClass::Fluid,
                CellClass::Solid,
            ],
            sim_time_s: 1.0,
        };
        let g = slice_to_grid(&slice, 1_000_000_000);
        assert_eq!(g.column_count, 3);
        assert_eq!(g.cell_stride, 12);
        assert_eq!(g.row_stride, 36);
        assert_eq!(g.data.len(), 6 * 12);
        let at = |cell: usize, field: &str| {
            let f = g.fields.iter().find(|f| f.name == field).unwrap();
            let o = cell * g.cell_stride as usize + f.offset as usize;
            f32::from_le_bytes(g.data[o..o + 4].try_into().unwrap())
        };
        // Row 1, column 1 is cell 4.
        assert_eq!(at(4, "speed"), 5.0);
        assert_eq!(at(4, "ux"), -5.0);
        assert_eq!(at(4, SOLID_FIELD), 0.0);
        assert_eq!(at(5, SOLID_FIELD), 1.0);
        assert!(at(5, "speed").is_nan());
        let q = g.pose.as_ref().unwrap().orientation.unwrap();
        assert!(
            (q.w.abs() - 1.0).abs() < 1e-12,
            "horizontal slice needs no rotation"
        );
        assert_eq!(g.pose.unwrap().position.unwrap().z, 2.0);
    }
}
