//! The common pedestrian-level grid of a study and every direction's
//! speed ratio and gust factor resampled onto it.
//!
//! The grid is axis-aligned in the model frame (+x east, +y north), at the
//! finest cell size among the directions, over the **intersection** of
//! their plan extents (axis-aligned bounds): a comfort class needs every
//! direction, so only ground that every direction simulated is judged. A
//! cell of that box that a (rotated) field does not reach is
//! [`Sample::Outside`] for it; the aggregation masks such cells.

use crate::error::{ComfortError, InputError};
use aerosph_api::PedestrianField;

/// The most cells of the common grid (a 1000 × 1000 map).
pub const MAX_CELLS: usize = 1_000_000;
/// The most cells × directions of a study: what its memory and
/// `study.mcap`'s ratio channels (8 bytes a sample) grow with.
pub const MAX_DIRECTION_CELLS: usize = 16_000_000;
/// Where a direction's field carries no turbulence statistics (`gem_m_s`)
/// and the criteria judge gusts, its gust factor is this constant: Lawson's
/// gust-equivalent mean `(U + 3σ)/1.85` over `U` (Lawson 2001, *Building
/// Aerodynamics*, §10) with an assumed pedestrian-level turbulence
/// intensity σ/U = [`DEFAULT_TURBULENCE_INTENSITY`], i.e. (1 + 3·0.4)/1.85
/// = 1.189. An assumption, not a measurement: `run` states it in its warnings.
pub const DEFAULT_GUST_FACTOR: f64 = (1.0 + 3.0 * DEFAULT_TURBULENCE_INTENSITY) / 1.85;
/// The turbulence intensity behind [`DEFAULT_GUST_FACTOR`]: pedestrian-level
/// flow among buildings is far more turbulent than the approach flow; 40 %
/// is a deliberately conservative middle of the values met there.
pub const DEFAULT_TURBULENCE_INTENSITY: f64 = 0.4;

/// The common grid: cell (col, row) has its centre at
/// `origin_m + ((col + ½)·cell_m, (row + ½)·cell_m)`, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct CommonGrid {
    /// Corner of cell (0, 0) in plan, model frame, m.
    pub origin_m: [f64; 2],
    /// Height of the plane in the model frame (of the first direction), m.
    pub z_m: f64,
    pub cell_m: f64,
    pub columns: usize,
    pub rows: usize,
}

impl CommonGrid {
    pub fn len(&self) -> usize {
        self.columns * self.rows
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn centre(&self, i: usize) -> [f64; 2] {
        let (col, row) = (i % self.columns, i / self.columns);
        [
            self.origin_m[0] + (col as f64 + 0.5) * self.cell_m,
            self.origin_m[1] + (row as f64 + 0.5) * self.cell_m,
        ]
    }

    /// The cell holding a plan point, if the grid covers it.
    pub fn cell_at(&self, xy: [f64; 2]) -> Option<usize> {
        let a = ((xy[0] - self.origin_m[0]) / self.cell_m).floor();
        let b = ((xy[1] - self.origin_m[1]) / self.cell_m).floor();
        let inside =
            a >= 0.0 && b >= 0.0 && (a as usize) < self.columns && (b as usize) < self.rows;
        inside.then(|| b as usize * self.columns + a as usize)
    }

    /// The cells whose centres lie in the plan box [min, max] (only those
    /// rows and columns are visited).
    pub fn cells_in_box(&self, min: [f64; 2], max: [f64; 2]) -> impl Iterator<Item = usize> + '_ {
        // Centre of index j along axis k: origin + (j + ½)·cell.
        let range = |k: usize, n: usize| {
            let lo = ((min[k] - self.origin_m[k]) / self.cell_m - 0.5)
                .ceil()
                .max(0.0);
            let hi = ((max[k] - self.origin_m[k]) / self.cell_m - 0.5)
                .floor()
                .min(n as f64 - 1.0);
            if hi >= lo {
                lo as usize..hi as usize + 1
            } else {
                0..0
            }
        };
        let (cols, rows) = (range(0, self.columns), range(1, self.rows));
        rows.flat_map(move |r| cols.clone().map(move |c| r * self.columns + c))
    }

    /// The plan extent: min and max corners.
    pub fn bounds(&self) -> ([f64; 2], [f64; 2]) {
        let max = [
            self.origin_m[0] + self.columns as f64 * self.cell_m,
            self.origin_m[1] + self.rows as f64 * self.cell_m,
        ];
        (self.origin_m, max)
    }
}

/// One direction at one common cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sample {
    /// The direction's field does not reach the cell.
    Outside,
    /// Solid (or no fluid) in this direction.
    Solid,
    Fluid {
        ratio: f64,
        gust_factor: f64,
    },
}

/// One direction resampled onto the common grid.
#[derive(Debug, Clone, PartialEq)]
pub struct DirectionSamples {
    pub direction_deg: f64,
    /// Whether the gust factors came from the field's `gem_m_s`.
    pub measured_gusts: bool,
    pub cells: Vec<Sample>,
}

/// The common grid of `fields` (each `.check()`ed) and every direction on it.
pub fn common_grid(
    fields: &[PedestrianField],
) -> Result<(CommonGrid, Vec<DirectionSamples>), ComfortError> {
    let Some(first) = fields.first() else {
        return Err(InputError::new("directions", "a study needs at least one direction").into());
    };
    let cell_m = fields
        .iter()
        .map(|f| f.cell_m)
        .fold(f64::INFINITY, f64::min);
    let (mut lo, mut hi) = ([f64::NEG_INFINITY; 2], [f64::INFINITY; 2]);
    for f in fields {
        let (a, b) = plan_bounds(f);
        for k in 0..2 {
            lo[k] = lo[k].max(a[k]);
            hi[k] = hi[k].min(b[k]);
        }
    }
    // The 1e-9 absorbs rounding where the extent is a whole number of cells.
    let count = |k: usize| ((hi[k] - lo[k]) / cell_m + 1e-9).floor().max(0.0);
    let (columns, rows) = (count(0), count(1));
    if columns < 1.0 || rows < 1.0 {
        return Err(InputError::new(
            "directions",
            "the directions' pedestrian fields share no ground",
        )
        .into());
    }
    let cells = columns * rows;
    if cells > MAX_CELLS as f64 || cells * fields.len() as f64 > MAX_DIRECTION_CELLS as f64 {
        return Err(InputError::new(
            "directions",
            format!(
                "the common grid would hold {columns} × {rows} cells for {} directions; at most {MAX_CELLS} cells and {MAX_DIRECTION_CELLS} cells × directions",
                fields.len()
            ),
        )
        .into());
    }
    let grid = CommonGrid {
        origin_m: lo,
        z_m: first.origin_m[2],
        cell_m,
        columns: columns as usize,
        rows: rows as usize,
    };
    let samples = fields.iter().map(|f| resample(&grid, f)).collect();
    Ok((grid, samples))
}

/// A field's plan extent (axis-aligned bounds of its four corners).
fn plan_bounds(f: &PedestrianField) -> ([f64; 2], [f64; 2]) {
    let (w, h) = (f.columns as f64 * f.cell_m, f.rows as f64 * f.cell_m);
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for (a, b) in [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)] {
        for k in 0..2 {
            let p = f.origin_m[k] + a * f.u_axis[k] + b * f.v_axis[k];
            lo[k] = lo[k].min(p);
            hi[k] = hi[k].max(p);
        }
    }
    (lo, hi)
}

fn resample(grid: &CommonGrid, f: &PedestrianField) -> DirectionSamples {
    let cells = (0..grid.len())
        .map(|i| {
            let p = grid.centre(i);
            let Some(mean) = sample(f, &f.mean_speed_m_s, p) else {
                return Sample::Outside;
            };
            let Some(mean) = mean else {
                return Sample::Solid;
            };
            let gem = f.gem_m_s.as_ref().and_then(|g| sample(f, g, p).flatten());
            let gust_factor = match gem {
                Some(gem) if mean > 0.0 => (gem / mean).max(1.0),
                Some(_) => 1.0,
                None => DEFAULT_GUST_FACTOR,
            };
            Sample::Fluid {
                ratio: mean / f.reference_speed_m_s,
                gust_factor,
            }
        })
        .collect();
    DirectionSamples {
        direction_deg: f.wind_direction_deg,
        measured_gusts: f.gem_m_s.is_some(),
        cells,
    }
}

/// The field's value at plan point `p`: `None` outside its extent,
/// `Some(None)` where the cell holding `p` is solid, else the bilinear
/// interpolation of the valid ones among the four nearest cell centres.
fn sample(f: &PedestrianField, values: &[Option<f32>], p: [f64; 2]) -> Option<Option<f64>> {
    let d = [p[0] - f.origin_m[0], p[1] - f.origin_m[1]];
    let a = (d[0] * f.u_axis[0] + d[1] * f.u_axis[1]) / f.cell_m - 0.5;
    let b = (d[0] * f.v_axis[0] + d[1] * f.v_axis[1]) / f.cell_m - 0.5;
    let (cols, rows) = (f.columns as i64, f.rows as i64);
    let eps = 1e-9;
    if a < -0.5 - eps
        || b < -0.5 - eps
        || a > cols as f64 - 0.5 + eps
        || b > rows as f64 - 0.5 + eps
    {
        return None;
    }
    let at = |c: i64, r: i64| -> Option<f64> {
        (c >= 0 && r >= 0 && c < cols && r < rows)
            .then(|| values[(r * cols + c) as usize])
            .flatten()
            .map(f64::from)
    };
    let own = at(
        (a.round() as i64).clamp(0, cols - 1),
        (b.round() as i64).clamp(0, rows - 1),
    );
    let Some(own) = own else { return Some(None) };
    let (i0, j0) = (a.floor() as i64, b.floor() as i64);
    let (t, s) = (a - i0 as f64, b - j0 as f64);
    let (mut sum, mut weight) = (0.0, 0.0);
    for (di, dj) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
        let w = if di == 0 { 1.0 - t } else { t } * if dj == 0 { 1.0 - s } else { s };
        if let Some(v) = at(i0 + di, j0 + dj).filter(|_| w > 0.0) {
            sum += w * v;
            weight += w;
        }
    }
    Some(Some(if weight > 0.0 { sum / weight } else { own }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_in_a_box_are_those_whose_centres_it_holds() {
        let g = CommonGrid {
            origin_m: [-10.0, -4.0],
            z_m: 1.75,
            cell_m: 2.0,
            columns: 10,
            rows: 4,
        };
        let brute = |min: [f64; 2], max: [f64; 2]| -> Vec<usize> {
            (0..g.len())
                .filter(|&i| (0..2).all(|k| g.centre(i)[k] >= min[k] && g.centre(i)[k] <= max[k]))
                .collect()
        };
        for (min, max) in [
            ([-10.0, -4.0], [10.0, 4.0]),
            ([-9.0, -3.0], [-9.0, -3.0]),
            ([-8.5, -2.0], [3.0, 1.0]),
            ([-50.0, -50.0], [-20.0, 50.0]),
            ([5.0, 3.5], [50.0, 50.0]),
        ] {
            assert_eq!(
                g.cells_in_box(min, max).collect::<Vec<_>>(),
                brute(min, max),
                "{min:?} {max:?}"
            );
        }
        assert_eq!(g.cell_at([-10.0, -4.0]), Some(0));
        assert_eq!(g.cell_at([9.99, 3.99]), Some(39));
        assert_eq!(g.cell_at([10.0, 0.0]), None);
    }
}
