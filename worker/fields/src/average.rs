//! Time averages of slices over a window of simulated time.
//!
//! Mean speed is the mean of |u| (what comfort criteria start from), not the
//! magnitude of the mean velocity; both are kept. Cells are averaged over
//! the snapshots in which they were fluid.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::error::FieldsError;
use crate::grid::{CellClass, Grid, GridField};

/// Averaging window `[start_s, end_s]` in simulated time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AverageWindow {
    pub start_s: f64,
    pub end_s: f64,
}

impl AverageWindow {
    /// The second half of a run of `duration_s`.
    pub fn second_half(duration_s: f64) -> AverageWindow {
        AverageWindow {
            start_s: 0.5 * duration_s,
            end_s: duration_s,
        }
    }

    pub fn contains(&self, t: f64) -> bool {
        // A snapshot exactly at the end of the run belongs to the window.
        t >= self.start_s - 1e-9 && t <= self.end_s + 1e-9
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Accumulator {
    template: Grid,
    speed: Vec<f64>,
    velocity: [Vec<f64>; 3],
    count: Vec<u32>,
    snapshots: u32,
    first_s: f64,
    last_s: f64,
}

/// Accumulates slices (by name) inside the window. Serialisable, so a
/// checkpoint can carry the sums so far (the template grids hold no
/// field values, so no NaN reaches the encoding).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TimeAverager {
    window: AverageWindow,
    /// Reference speed for the speed ratio U / U_ref.
    u_ref_m_s: f64,
    acc: BTreeMap<String, Accumulator>,
}

/// Field names of an averaged grid.
pub const MEAN_FIELDS: [(&str, &str); 6] = [
    ("mean_speed", "m/s"),
    ("mean_ux", "m/s"),
    ("mean_uy", "m/s"),
    ("mean_uz", "m/s"),
    ("mean_velocity_magnitude", "m/s"),
    ("speed_ratio", "1"),
];

impl TimeAverager {
    pub fn new(window: AverageWindow, u_ref_m_s: f64) -> Result<TimeAverager, FieldsError> {
        if !(u_ref_m_s.is_finite() && u_ref_m_s > 0.0) {
            return Err(FieldsError::InvalidParameter {
                what: "reference speed",
                value: u_ref_m_s,
            });
        }
        Ok(TimeAverager {
            window,
            u_ref_m_s,
            acc: BTreeMap::new(),
        })
    }

    pub fn window(&self) -> AverageWindow {
        self.window
    }

    /// Adds a slice if its time is inside the window; returns whether it was used.
    pub fn add(&mut self, g: &Grid) -> Result<bool, FieldsError> {
        if !self.window.contains(g.sim_time_s) {
            return Ok(false);
        }
        let field = |name: &str| {
            g.field(name).ok_or_else(|| FieldsError::UnknownField {
                grid: g.name.clone(),
                field: name.to_string(),
            })
        };
        let (speed, ux, uy, uz) = (field("speed")?, field("ux")?, field("uy")?, field("uz")?);
        let n = g.columns * g.rows;
        let acc = self
            .acc
            .entry(g.name.clone())
            .or_insert_with(|| Accumulator {
                template: Grid {
                    fields: Vec::new(),
                    ..g.clone()
                },
                speed: vec![0.0; n],
                velocity: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
                count: vec![0; n],
                snapshots: 0,
                first_s: g.sim_time_s,
                last_s: g.sim_time_s,
            });
        if acc.template.columns != g.columns
            || acc.template.rows != g.rows
            || acc.template.origin != g.origin
        {
            return Err(FieldsError::GridMismatch(format!(
                "slice {} changed shape between snapshots",
                g.name
            )));
        }
        for i in 0..n {
            if g.cells[i] != CellClass::Fluid {
                continue;
            }
            acc.speed[i] += speed.values[i] as f64;
            acc.velocity[0][i] += ux.values[i] as f64;
            acc.velocity[1][i] += uy.values[i] as f64;
            acc.velocity[2][i] += uz.values[i] as f64;
            acc.count[i] += 1;
            // A cell that was solid in an earlier snapshot stays solid in the template.
        }
        acc.snapshots += 1;
        acc.first_s = acc.first_s.min(g.sim_time_s);
        acc.last_s = acc.last_s.max(g.sim_time_s);
        Ok(true)
    }

    /// Number of snapshots averaged into slice `name`.
    pub fn snapshots(&self, name: &str) -> u32 {
        self.acc.get(name).map_or(0, |a| a.snapshots)
    }

    /// The averaged grids (named `mean_<slice>`), one per slice seen in the window.
    pub fn means(&self) -> Vec<Grid> {
        self.acc
            .values()
            .map(|a| {
                let n = a.count.len();
                let mut fields: Vec<Vec<f32>> = vec![vec![f32::NAN; n]; MEAN_FIELDS.len()];
                let mut cells = a.template.cells.clone();
                for i in 0..n {
                    if a.count[i] == 0 {
                        if cells[i] == CellClass::Fluid {
                            cells[i] = CellClass::Empty;
                        }
                        continue;
                    }
                    cells[i] = CellClass::Fluid;
                    let c = a.count[i] as f64;
                    let s = a.speed[i] / c;
                    let v = [
                        a.velocity[0][i] / c,
                        a.velocity[1][i] / c,
                        a.velocity[2][i] / c,
                    ];
                    fields[0][i] = s as f32;
                    fields[1][i] = v[0] as f32;
                    fields[2][i] = v[1] as f32;
                    fields[3][i] = v[2] as f32;
                    fields[4][i] = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() as f32;
                    fields[5][i] = (s / self.u_ref_m_s) as f32;
                }
                Grid {
                    name: format!("mean_{}", a.template.name),
                    cells,
                    fields: MEAN_FIELDS
                        .iter()
                        .zip(fields)
                        .map(|((name, unit), values)| GridField {
                            name: (*name).to_string(),
                            unit: (*unit).to_string(),
                            values,
                        })
                        .collect(),
                    sim_time_s: a.last_s,
                    ..a.template.clone()
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(t: f64, speed: [f32; 2], ux: [f32; 2]) -> Grid {
        let f = |name: &str, v: [f32; 2]| GridField {
            name: name.into(),
            unit: "m/s".into(),
            values: v.to_vec(),
        };
        Grid {
            name: "z002m".into(),
            plane_label: String::new(),
            axis_names: ['x', 'y'],
            origin: [0.0; 3],
            u_axis: [1.0, 0.0, 0.0],
            v_axis: [0.0, 1.0, 0.0],
            cell_size: 1.0,
            columns: 2,
            rows: 1,
            fields: vec![
                f("speed", speed),
                f("ux", ux),
                f("uy", [0.0, 0.0]),
                f("uz", [0.0, 0.0]),
            ],
            cells: vec![CellClass::Fluid, CellClass::Fluid],
            sim_time_s: t,
        }
    }

    #[test]
    fn averages_inside_window_only() {
        let mut avg = TimeAverager::new(AverageWindow::second_half(10.0), 4.0).unwrap();
        assert!(!avg.add(&grid(2.0, [100.0, 100.0], [100.0, 100.0])).unwrap());
        assert!(avg.add(&grid(5.0, [2.0, 4.0], [2.0, -4.0])).unwrap());
        assert!(avg.add(&grid(10.0, [4.0, 4.0], [4.0, 4.0])).unwrap());
        assert_eq!(avg.snapshots("z002m"), 2);
        let m = &avg.means()[0];
        assert_eq!(m.name, "mean_z002m");
        let get = |n: &str| m.field(n).unwrap().values.clone();
        assert_eq!(get("mean_speed"), vec![3.0, 4.0]);
        assert_eq!(get("mean_ux"), vec![3.0, 0.0]);
        // Mean speed and the magnitude of the mean velocity differ where the flow reverses.
        assert_eq!(get("mean_velocity_magnitude"), vec![3.0, 0.0]);
        assert_eq!(get("speed_ratio"), vec![0.75, 1.0]);
    }
}
