//! Slices: the interpolated state on a regular grid over a plane.

use rayon::prelude::*;
use serde::Serialize;

use crate::error::FieldsError;
use crate::frame::FrameTransform;
use crate::grid::{CellClass, Grid, GridField};
use crate::interpolate::{self, Sample};
use crate::neighbours::CellIndex;
use crate::particles::Particles;

/// Absolute zero in °C: temperatures are written in °C, as at the API.
pub const KELVIN_OFFSET: f64 = 273.15;

/// Fields of every slice, in this order, with their units.
pub const FIELDS: [(&str, &str); 6] = [
    ("speed", "m/s"),
    ("ux", "m/s"),
    ("uy", "m/s"),
    ("uz", "m/s"),
    ("p_pert", "Pa"),
    ("temperature_c", "°C"),
];

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    X,
    Y,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Plane {
    /// z = ground + height.
    Horizontal { height_above_ground_m: f64 },
    /// x = offset (axis X) or y = offset (axis Y), spanning the domain's height.
    Vertical { axis: Axis, offset_m: f64 },
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SliceSpec {
    pub name: String,
    pub plane: Plane,
}

/// Metres for labels: one decimal, two where the second one matters (1.75).
fn metres_label(v: f64) -> String {
    if ((v * 10.0).round() - v * 10.0).abs() < 1e-6 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

/// Metres as a file-name-safe token: `2` → `002`, `1.75` → `001p75`, `-50` → `n050`.
fn metres_token(v: f64) -> String {
    let sign = if v < 0.0 { "n" } else { "" };
    let a = v.abs();
    let rounded = (a * 100.0).round() / 100.0;
    if (rounded - rounded.round()).abs() < 1e-9 {
        format!("{sign}{:03}", rounded.round() as i64)
    } else {
        let text = format!("{rounded:.2}");
        let text = text.trim_end_matches('0');
        let (int, frac) = text.split_once('.').unwrap_or((text, ""));
        let int: i64 = int.parse().unwrap_or(0);
        format!("{sign}{int:03}p{frac}")
    }
}

impl SliceSpec {
    /// `z002m` for 2 m above ground.
    pub fn horizontal(height_above_ground_m: f64) -> SliceSpec {
        SliceSpec {
            name: format!("z{}m", metres_token(height_above_ground_m)),
            plane: Plane::Horizontal {
                height_above_ground_m,
            },
        }
    }

    /// `y000m` for the plane y = 0, `xn050m` for x = -50.
    pub fn vertical(axis: Axis, offset_m: f64) -> SliceSpec {
        let letter = match axis {
            Axis::X => 'x',
            Axis::Y => 'y',
        };
        SliceSpec {
            name: format!("{letter}{}m", metres_token(offset_m)),
            plane: Plane::Vertical { axis, offset_m },
        }
    }
}

/// How the grids are laid out. Planes, bounds and the ground are in the
/// model frame; the particles are in the wind frame `frame` describes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SliceParams {
    /// Grid cell size; the particle spacing.
    pub cell_size_m: f64,
    /// z of the ground in the model frame.
    pub ground_z_m: f64,
    /// Extent of the grids (min, max corner, model frame); `None` = the
    /// model-frame bounding box of the live particles.
    pub bounds: Option<([f64; 3], [f64; 3])>,
    pub frame: FrameTransform,
}

/// The slice's grid within `bounds` (model frame): plane, origin, cells;
/// no fields or cell classes yet. Errors where the plane misses the bounds.
pub fn layout(
    spec: &SliceSpec,
    params: &SliceParams,
    bounds: ([f64; 3], [f64; 3]),
    sim_time_s: f64,
) -> Result<Grid, FieldsError> {
    let cell = params.cell_size_m;
    if !(cell.is_finite() && cell > 0.0) {
        return Err(FieldsError::InvalidParameter {
            what: "slice cell size",
            value: cell,
        });
    }
    let empty = || FieldsError::EmptySlice {
        name: spec.name.clone(),
    };
    let (lo, hi) = bounds;
    let (origin, u_axis, v_axis, extent_u, extent_v, axis_names, plane_label) = match spec.plane {
        Plane::Horizontal {
            height_above_ground_m,
        } => {
            let z = params.ground_z_m + height_above_ground_m;
            if z < lo[2] || z > hi[2] {
                return Err(empty());
            }
            (
                [lo[0], lo[1], z],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                hi[0] - lo[0],
                hi[1] - lo[1],
                ['x', 'y'],
                format!("z = {} m above ground", metres_label(height_above_ground_m)),
            )
        }
        Plane::Vertical { axis, offset_m } => match axis {
            Axis::Y => {
                if offset_m < lo[1] || offset_m > hi[1] {
                    return Err(empty());
                }
                (
                    [lo[0], offset_m, lo[2]],
                    [1.0, 0.0, 0.0],
                    [0.0, 0.0, 1.0],
                    hi[0] - lo[0],
                    hi[2] - lo[2],
                    ['x', 'z'],
                    format!("vertical plane y = {} m", metres_label(offset_m)),
                )
            }
            Axis::X => {
                if offset_m < lo[0] || offset_m > hi[0] {
                    return Err(empty());
                }
                (
                    [offset_m, lo[1], lo[2]],
                    [0.0, 1.0, 0.0],
                    [0.0, 0.0, 1.0],
                    hi[1] - lo[1],
                    hi[2] - lo[2],
                    ['y', 'z'],
                    format!("vertical plane x = {} m", metres_label(offset_m)),
                )
            }
        },
    };
    // Cells cover the extent; a degenerate extent still gets one cell.
    let columns = ((extent_u / cell).ceil() as usize).max(1);
    let rows = ((extent_v / cell).ceil() as usize).max(1);
    // The plane itself passes through `origin`; offset only in-plane.
    Ok(Grid {
        name: spec.name.clone(),
        plane_label,
        axis_names,
        origin,
        u_axis,
        v_axis,
        cell_size: cell,
        columns,
        rows,
        fields: Vec::new(),
        cells: Vec::new(),
        sim_time_s,
    })
}

/// Interpolates the snapshot onto the slice's plane (velocity components in model axes).
pub fn slice(
    p: &Particles,
    index: &CellIndex,
    spec: &SliceSpec,
    params: &SliceParams,
    sim_time_s: f64,
) -> Result<Grid, FieldsError> {
    p.validate()?;
    let bounds = params
        .bounds
        .or_else(|| {
            p.live_bounds()
                .map(|(lo, hi)| params.frame.bounds_to_model(lo, hi))
        })
        .ok_or_else(|| FieldsError::EmptySlice {
            name: spec.name.clone(),
        })?;
    let mut grid = layout(spec, params, bounds, sim_time_s)?;
    let (columns, rows) = (grid.columns, grid.rows);
    let samples: Vec<Sample> = (0..rows * columns)
        .into_par_iter()
        .map(|i| {
            let q = grid.cell_centre(i % columns, i / columns);
            interpolate::sample_at_model(p, index, &params.frame, q)
        })
        .collect();
    grid.cells = samples.iter().map(|s| s.class).collect();
    grid.fields = FIELDS
        .iter()
        .enumerate()
        .map(|(k, (name, unit))| GridField {
            name: (*name).to_string(),
            unit: (*unit).to_string(),
            values: samples
                .iter()
                .map(|s| {
                    if s.class != CellClass::Fluid {
                        return f32::NAN;
                    }
                    (match k {
                        0 => s.speed(),
                        1 => s.values[interpolate::UX],
                        2 => s.values[interpolate::UY],
                        3 => s.values[interpolate::UZ],
                        4 => s.values[interpolate::P_PERT],
                        _ => s.values[interpolate::TEMPERATURE_K] - KELVIN_OFFSET,
                    }) as f32
                })
                .collect(),
        })
        .collect();
    Ok(grid)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::Kind;

    #[test]
    fn names_are_file_safe() {
        assert_eq!(SliceSpec::horizontal(2.0).name, "z002m");
        assert_eq!(SliceSpec::horizontal(40.0).name, "z040m");
        assert_eq!(SliceSpec::horizontal(1.75).name, "z001p75m");
        assert_eq!(SliceSpec::vertical(Axis::Y, 0.0).name, "y000m");
        assert_eq!(SliceSpec::vertical(Axis::X, -50.0).name, "xn050m");
    }

    #[test]
    fn horizontal_slice_follows_a_linear_field_and_masks_a_block() {
        let mut p = Particles::default();
        for k in 0..10 {
            for j in 0..10 {
                for i in 0..20 {
                    let pos = [i as f32, j as f32, k as f32];
                    let solid = (8..12).contains(&i) && (3..7).contains(&j);
                    let vel = if solid {
                        [0.0; 3]
                    } else {
                        [3.0 + 0.1 * i as f32, 0.2 * j as f32, 0.0]
                    };
                    let kind = if solid { Kind::Fixed } else { Kind::Gas };
                    p.push(pos, vel, 1.2, 1.2, 1.2, 0.0, 300.0, kind);
                }
            }
        }
        let index = CellIndex::build(&p);
        let params = SliceParams {
            cell_size_m: 1.0,
            ground_z_m: 0.0,
            bounds: None,
            frame: FrameTransform::IDENTITY,
        };
        let g = slice(&p, &index, &SliceSpec::horizontal(4.5), &params, 1.5).unwrap();
        assert_eq!((g.columns, g.rows), (19, 9));
        let ux = &g.field("ux").unwrap().values;
        let t = &g.field("temperature_c").unwrap().values;
        // Cell (2, 1) centre is (2.5, 1.5): far from the block.
        let i = g.index(2, 1);
        assert_eq!(g.cells[i], CellClass::Fluid);
        assert!((ux[i] - 3.25).abs() < 1e-5, "{}", ux[i]);
        assert!((t[i] - 26.85).abs() < 1e-4);
        // Cell (9, 4) centre (9.5, 4.5) is inside the block.
        let i = g.index(9, 4);
        assert_eq!(g.cells[i], CellClass::Solid);
        assert!(ux[i].is_nan());
        assert!(g.fluid_fraction() > 0.8 && g.fluid_fraction() < 1.0);
    }

    #[test]
    fn rotated_wind_frame_slices_in_model_axes() {
        // Uniform wind of 5 m/s along wind-frame +x; the wind frame is the
        // model frame turned by 90°, so in model axes the air moves north.
        let mut p = Particles::default();
        for k in 0..6 {
            for j in 0..12 {
                for i in 0..12 {
                    let pos = [i as f32, j as f32, k as f32];
                    p.push(pos, [5.0, 0.0, 0.0], 1.2, 1.2, 1.2, 0.0, 288.15, Kind::Gas);
                }
            }
        }
        let index = CellIndex::build(&p);
        let frame = FrameTransform {
            yaw_rad: std::f64::consts::FRAC_PI_2,
            origin_m: [100.0, 200.0, 10.0],
        };
        let params = SliceParams {
            cell_size_m: 1.0,
            ground_z_m: 10.0,
            bounds: None,
            frame,
        };
        let g = slice(&p, &index, &SliceSpec::horizontal(2.5), &params, 0.0).unwrap();
        // Model-frame extent: x from 100 - 11 to 100, y from 200 to 211.
        assert_eq!(g.origin, [89.0, 200.0, 12.5]);
        let i = g.index(5, 5);
        assert_eq!(g.cells[i], CellClass::Fluid);
        assert!(g.field("ux").unwrap().values[i].abs() < 1e-5);
        assert!((g.field("uy").unwrap().values[i] - 5.0).abs() < 1e-5);
        assert!((g.field("speed").unwrap().values[i] - 5.0).abs() < 1e-5);
    }
}
