//! Turbulence statistics of a job's products (API.md v1.1): the sample
//! points the solver keeps running sums at (every slice grid's cell
//! centres, then every probe, mapped into the wind frame), and what the
//! products make of the sums at the end: the `mean_<slice>` grids (the
//! fields and names of the snapshot averages they replace),
//! `rms_<slice>` grids (`urms`, `vrms`, `wrms`, `ti`, `gem`) and the
//! probes' mean speed, RMS and turbulence intensity.
//!
//! Velocities are summed in the wind frame; the model-frame RMS of u and v
//! comes from the wind-frame variances and the u–v covariance rotated by
//! the frame's yaw (w and |U| do not change).

use aerosph_fields::slice::{self, SliceParams, SliceSpec};
use aerosph_fields::{CellClass, FrameTransform, Grid, GridField, Probe};
use aerosph_sph::stats::{PointMoments, StatsSums};

/// Field names and units of an RMS grid, in this order.
pub const RMS_FIELDS: [(&str, &str); 5] = [
    ("urms", "m/s"),
    ("vrms", "m/s"),
    ("wrms", "m/s"),
    ("ti", "1"),
    ("gem", "m/s"),
];

/// Samples once every this many solver steps. Measured on the CPU (2
/// shared cores, uniform-wind case at 16 cells across: 31 488 particles,
/// 20 000 points, 2026-12-22): a sample costs 150 ms, a step's HFC 130 ms
/// and DC 30 ms, so sampling every step would more than double a step
/// where points are as many as particles (a job's slices have a few % of
/// its particle count). Ten steps apart the samples are still far closer
/// than any gust (a step is ~10⁻³ s of flow at 1 m spacing), so every
/// tenth step costs ~1/10 of that and loses nothing of the statistics.
pub const SAMPLE_EVERY_STEPS: u64 = 10;

/// One slice's share of the points.
#[derive(Debug, Clone)]
struct SliceBlock {
    /// The grid's geometry (no fields, no cells).
    layout: Grid,
    first: usize,
}

/// Where every slice's and probe's points are among the solver's.
#[derive(Debug, Clone)]
pub struct StatsLayout {
    slices: Vec<SliceBlock>,
    probes: Vec<(String, usize)>,
    frame: FrameTransform,
    points: Vec<[f32; 3]>,
}

impl StatsLayout {
    /// The points of `specs` laid out as the snapshots' slices (bounds
    /// fixed, so every grid has one shape) and of `probes`. None without
    /// fixed bounds: the grids' shape is not known before the first
    /// snapshot.
    pub fn new(specs: &[SliceSpec], params: &SliceParams, probes: &[Probe]) -> Option<StatsLayout> {
        let bounds = params.bounds?;
        let frame = params.frame;
        let wind = |q: [f64; 3]| frame.point_to_wind(q).map(|x| x as f32);
        let mut points = Vec::new();
        let mut slices = Vec::new();
        for spec in specs {
            // A plane outside the domain has no slice (the snapshots skip it too).
            let Ok(layout) = slice::layout(spec, params, bounds, 0.0) else {
                continue;
            };
            let first = points.len();
            for row in 0..layout.rows {
                for col in 0..layout.columns {
                    points.push(wind(layout.cell_centre(col, row)));
                }
            }
            slices.push(SliceBlock { layout, first });
        }
        let probes = probes
            .iter()
            .map(|p| {
                points.push(wind(p.position_m));
                (p.name.clone(), points.len() - 1)
            })
            .collect();
        Some(StatsLayout {
            slices,
            probes,
            frame,
            points,
        })
    }

    pub fn points(&self) -> &[[f32; 3]] {
        &self.points
    }

    /// Sums with no sample yet at every point.
    pub fn fresh_sums(&self) -> StatsSums {
        StatsSums::new(self.points.clone())
    }

    /// Whether `sums` are of these points.
    pub fn matches(&self, sums: &StatsSums) -> bool {
        sums.points == self.points && sums.validate().is_ok()
    }

    fn block(&self, slice_name: &str, template: &Grid) -> Option<&SliceBlock> {
        self.slices.iter().find(|b| {
            b.layout.name == slice_name
                && b.layout.columns == template.columns
                && b.layout.rows == template.rows
                && b.layout.origin == template.origin
        })
    }

    /// Each cell's moments, for the cells of `template` (a `mean_<slice>`
    /// grid) that are not solid; None if the template is not one of these
    /// slices.
    fn cell_moments(&self, template: &Grid, sums: &StatsSums) -> Option<Vec<Option<PointMoments>>> {
        let name = template.name.strip_prefix("mean_")?;
        let b = self.block(name, template)?;
        let n = b.layout.columns * b.layout.rows;
        Some(
            (0..n)
                .map(|i| match template.cells.get(i) {
                    Some(CellClass::Solid) => None,
                    _ => sums.moments(b.first + i),
                })
                .collect(),
        )
    }

    /// `template` (a snapshot-average `mean_<slice>` grid) with its fields
    /// from the running sums: mean speed, the mean velocity in model axes,
    /// its magnitude and the speed ratio to `u_ref`. Solid cells stay
    /// solid; a cell with no sample is empty. None where the template is
    /// not one of these slices.
    pub fn mean_grid(&self, template: &Grid, sums: &StatsSums, u_ref: f64) -> Option<Grid> {
        let cells = self.cell_moments(template, sums)?;
        let mut values = vec![vec![f32::NAN; cells.len()]; 6];
        for (i, m) in cells.iter().enumerate() {
            let Some(m) = m else { continue };
            let v = self
                .frame
                .vector_to_model([m.mean[0], m.mean[1], m.mean[2]]);
            let row = [
                m.mean_speed(),
                v[0],
                v[1],
                v[2],
                (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt(),
                m.mean_speed() / u_ref,
            ];
            for (f, x) in values.iter_mut().zip(row) {
                f[i] = x as f32;
            }
        }
        let names = aerosph_fields::average::MEAN_FIELDS;
        Some(Grid {
            cells: classes(template, &cells),
            fields: fields(&names, values),
            ..template.clone()
        })
    }

    /// The `rms_<slice>` grid beside `template`'s mean: the model-frame
    /// RMS of each velocity component, TI and GEM of the speed.
    pub fn rms_grid(&self, template: &Grid, sums: &StatsSums) -> Option<Grid> {
        let cells = self.cell_moments(template, sums)?;
        let mut values = vec![vec![f32::NAN; cells.len()]; RMS_FIELDS.len()];
        for (i, m) in cells.iter().enumerate() {
            let Some(m) = m else { continue };
            let [u, v] = self.model_var_uv(m);
            let row = [u.sqrt(), v.sqrt(), m.var[2].sqrt(), m.ti(), m.gem()];
            for (f, x) in values.iter_mut().zip(row) {
                f[i] = x as f32;
            }
        }
        let slice = template.name.strip_prefix("mean_")?;
        Some(Grid {
            name: format!("rms_{slice}"),
            cells: classes(template, &cells),
            fields: fields(&RMS_FIELDS, values),
            ..template.clone()
        })
    }

    /// Variances of the model-frame u and v: the wind frame's rotated by
    /// the yaw (u_m = c u − s v, v_m = s u + c v).
    fn model_var_uv(&self, m: &PointMoments) -> [f64; 2] {
        let (s, c) = self.frame.yaw_rad.sin_cos();
        let (vu, vv, cuv) = (m.var[0], m.var[1], m.cov_uv);
        [
            (c * c * vu + s * s * vv - 2.0 * c * s * cuv).max(0.0),
            (s * s * vu + c * c * vv + 2.0 * c * s * cuv).max(0.0),
        ]
    }

    /// Per probe (by name): mean speed, RMS of the speed, TI, samples;
    /// nulls where the probe got no sample.
    pub fn probe_stats(&self, sums: &StatsSums) -> Vec<(String, serde_json::Value)> {
        let num = |x: f64| {
            serde_json::Number::from_f64(x)
                .map_or(serde_json::Value::Null, serde_json::Value::Number)
        };
        self.probes
            .iter()
            .map(|(name, i)| {
                let v = match sums.moments(*i) {
                    Some(m) => serde_json::json!({
                        "mean_speed_m_s": num(m.mean_speed()),
                        "rms_speed_m_s": num(m.rms_speed()),
                        "ti": num(m.ti()),
                        "stats_samples": m.samples,
                    }),
                    None => serde_json::json!({
                        "mean_speed_m_s": null,
                        "rms_speed_m_s": null,
                        "ti": null,
                        "stats_samples": 0,
                    }),
                };
                (name.clone(), v)
            })
            .collect()
    }

    /// The most samples any point of slice `name` has.
    pub fn slice_samples(&self, name: &str, sums: &StatsSums) -> u64 {
        self.slices
            .iter()
            .find(|b| b.layout.name == name)
            .map_or(0, |b| {
                (0..b.layout.columns * b.layout.rows)
                    .filter_map(|i| sums.moments(b.first + i))
                    .map(|m| m.samples)
                    .max()
                    .unwrap_or(0)
            })
    }
}

/// Whether any point has a sample.
pub fn any_sample(sums: &StatsSums) -> bool {
    (0..sums.len()).any(|i| sums.moments(i).is_some())
}

/// The template's classes with the sums' verdict: solid stays solid, a
/// cell with samples is fluid, one without is empty.
fn classes(template: &Grid, cells: &[Option<PointMoments>]) -> Vec<CellClass> {
    cells
        .iter()
        .enumerate()
        .map(|(i, m)| match (template.cells.get(i), m) {
            (Some(CellClass::Solid), _) => CellClass::Solid,
            (_, Some(_)) => CellClass::Fluid,
            (_, None) => CellClass::Empty,
        })
        .collect()
}

fn fields(names: &[(&str, &str)], values: Vec<Vec<f32>>) -> Vec<GridField> {
    names
        .iter()
        .zip(values)
        .map(|((name, unit), values)| GridField {
            name: (*name).to_string(),
            unit: (*unit).to_string(),
            values,
        })
        .collect()
}

/// The pedestrian slice's gust-equivalent mean speed per cell (row-major as
/// the `mean_pedestrian` grid; NaN where not fluid), from the final
/// products' `rms_pedestrian` grid. For the comfort studies'
/// `fields/pedestrian.json` (`gem_m_s`).
pub fn pedestrian_gem(rms_grids: &[Grid]) -> Option<&[f32]> {
    let name = format!("rms_{}", super::PEDESTRIAN_SLICE);
    rms_grids
        .iter()
        .find(|g| g.name == name)?
        .field("gem")
        .map(|f| f.values.as_slice())
}

#[cfg(test)]
mod tests;
