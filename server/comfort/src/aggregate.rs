//! The aggregation: per cell of the common grid, the climate combined with
//! every direction's speed ratio into exceedance probabilities (API.md),
//! `P(U > V) = Σ_s f_s · exp(−(V / (r_d(s) · g_d(s) · A_s))^{k_s})`,
//! then V5, the comfort class and the safety class. Where the criteria
//! judge gusts (Lawson), `g_d` scales every exceedance, the safety limits'
//! P(>15) and P(>20) included; elsewhere `g_d = 1`.
//!
//! Directions and sectors: each climate sector s takes the direction d(s)
//! of the study nearest its centre (an exact match when the study ran one
//! direction per sector, the normal case), so every sector's time is
//! counted once. A cell solid in direction d(s) (but fluid in others)
//! counts sector s as calm there: it adds nothing to any exceedance. A cell
//! solid in every direction, or not reached by some direction's field, is
//! not judged (class −1).

use crate::climate::angular_distance;
use crate::criteria::{
    ALL_UNSAFE_SPEED_M_S, DANGER_SPEED_M_S, Measure, NEN_COMFORT_SPEED_M_S, Scheme, V5_PROBABILITY,
};
use crate::grid::{CommonGrid, DirectionSamples, Sample};
use aerosph_api::Climate;

/// V5 is found to this tolerance, m/s.
pub const V5_TOLERANCE_M_S: f64 = 1e-6;

/// One cell's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellResult {
    /// Comfort class index into the scheme's categories; −1 not judged.
    pub class: i32,
    /// Safety class index; −1 not judged.
    pub safety: i32,
    /// The speed exceeded 5 % of the time, m/s (NaN where not judged).
    pub v5_m_s: f64,
    pub p_exceed_5: f64,
    pub p_exceed_15: f64,
    pub p_exceed_20: f64,
    /// Index into the directions of the one contributing most to the
    /// exceedance of the class speed (V5 for Lawson, 5 m/s for NEN).
    pub worst_direction: Option<usize>,
}

impl CellResult {
    pub const NOT_JUDGED: CellResult = CellResult {
        class: -1,
        safety: -1,
        v5_m_s: f64::NAN,
        p_exceed_5: f64::NAN,
        p_exceed_15: f64::NAN,
        p_exceed_20: f64::NAN,
        worst_direction: None,
    };

    pub fn judged(&self) -> bool {
        self.class >= 0
    }
}

/// One sector's Weibull term at a cell: the direction it uses, its
/// frequency, the scale r·g·A and the shape k.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Term {
    pub direction: usize,
    pub frequency: f64,
    pub scale_m_s: f64,
    pub k: f64,
}

/// `P(U > v)` of a cell's terms.
pub fn p_exceed(terms: &[Term], v: f64) -> f64 {
    terms.iter().map(|t| term_p(t, v)).sum()
}

fn term_p(t: &Term, v: f64) -> f64 {
    if t.scale_m_s > 0.0 {
        t.frequency * (-(v / t.scale_m_s).powf(t.k)).exp()
    } else {
        0.0
    }
}

/// The speed exceeded with probability `p`: Newton's method on the
/// decreasing P(U > v) − p, kept inside a bracket found by doubling
/// (a step leaving it bisects); 0 where even calm air exceeds less.
pub fn speed_exceeded(terms: &[Term], p: f64) -> f64 {
    if p_exceed(terms, 0.0) <= p {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    while p_exceed(terms, hi) > p && hi < 1e6 {
        lo = hi;
        hi *= 2.0;
    }
    let mut v = 0.5 * (lo + hi);
    for _ in 0..200 {
        let (value, slope) = p_and_slope(terms, v);
        if value > p {
            lo = v
        } else {
            hi = v
        }
        let newton = v - (value - p) / slope;
        let next = if slope < 0.0 && newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        let done = (next - v).abs() < 1e-3 * V5_TOLERANCE_M_S || hi - lo < V5_TOLERANCE_M_S;
        v = next;
        if done {
            break;
        }
    }
    v
}

/// P(U > v) and its derivative in v (v > 0).
fn p_and_slope(terms: &[Term], v: f64) -> (f64, f64) {
    terms
        .iter()
        .filter(|t| t.scale_m_s > 0.0)
        .fold((0.0, 0.0), |(p, d), t| {
            let x = (v / t.scale_m_s).powf(t.k);
            let term = t.frequency * (-x).exp();
            (p + term, d - term * t.k * x / v)
        })
}

/// The aggregation of a study.
#[derive(Debug, Clone)]
pub struct Aggregate {
    pub scheme: &'static Scheme,
    pub climate: Climate,
    pub grid: CommonGrid,
    pub directions: Vec<DirectionSamples>,
    /// Per climate sector, the index of the direction it uses.
    pub sector_direction: Vec<usize>,
    pub cells: Vec<CellResult>,
}

/// For each sector, the nearest direction (the first of equals).
pub fn sector_directions(climate: &Climate, directions: &[f64]) -> Vec<usize> {
    climate
        .sectors
        .iter()
        .map(|s| {
            (0..directions.len())
                .min_by(|&a, &b| {
                    angular_distance(s.direction_deg, directions[a])
                        .total_cmp(&angular_distance(s.direction_deg, directions[b]))
                })
                .unwrap_or(0)
        })
        .collect()
}

/// Aggregates `directions` (non-empty, resampled on `grid`) with `climate`.
pub fn aggregate(
    scheme: &'static Scheme,
    climate: &Climate,
    grid: CommonGrid,
    directions: Vec<DirectionSamples>,
) -> Aggregate {
    let dirs: Vec<f64> = directions.iter().map(|d| d.direction_deg).collect();
    let sector_direction = sector_directions(climate, &dirs);
    let gusts = scheme.criteria.uses_gusts();
    let cells = (0..grid.len())
        .map(|i| {
            let samples: Vec<Sample> = directions.iter().map(|d| d.cells[i]).collect();
            cell_terms(climate, &sector_direction, &samples, gusts)
                .map_or(CellResult::NOT_JUDGED, |terms| {
                    judge(scheme, &terms, directions.len())
                })
        })
        .collect();
    Aggregate {
        scheme,
        climate: climate.clone(),
        grid,
        directions,
        sector_direction,
        cells,
    }
}

/// The terms of one cell, `None` where it is not judged.
pub fn cell_terms(
    climate: &Climate,
    sector_direction: &[usize],
    samples: &[Sample],
    gusts: bool,
) -> Option<Vec<Term>> {
    if samples.iter().any(|s| matches!(s, Sample::Outside))
        || samples.iter().all(|s| matches!(s, Sample::Solid))
    {
        return None;
    }
    let terms = climate
        .sectors
        .iter()
        .zip(sector_direction)
        .filter_map(|(s, &d)| match samples[d] {
            Sample::Fluid { ratio, gust_factor } => Some(Term {
                direction: d,
                frequency: s.frequency,
                scale_m_s: ratio * if gusts { gust_factor } else { 1.0 } * s.weibull_a_m_s,
                k: s.weibull_k,
            }),
            _ => None,
        })
        .collect();
    Some(terms)
}

/// A judged cell's probabilities, V5, classes and worst direction.
pub fn judge(scheme: &Scheme, terms: &[Term], directions: usize) -> CellResult {
    let v5 = speed_exceeded(terms, V5_PROBABILITY);
    let (p5, p15, p20) = (
        p_exceed(terms, NEN_COMFORT_SPEED_M_S),
        p_exceed(terms, DANGER_SPEED_M_S),
        p_exceed(terms, ALL_UNSAFE_SPEED_M_S),
    );
    let class_speed = match scheme.measure {
        Measure::V5 => v5,
        Measure::PExceed5 => NEN_COMFORT_SPEED_M_S,
    };
    CellResult {
        class: scheme.comfort_class(v5, p5) as i32,
        safety: scheme.safety_class(p15, p20) as i32,
        v5_m_s: v5,
        p_exceed_5: p5,
        p_exceed_15: p15,
        p_exceed_20: p20,
        worst_direction: worst_direction(terms, class_speed, directions),
    }
}

/// The direction whose sectors contribute most to P(U > v); ties go to
/// the first; `None` where nothing exceeds v.
pub fn worst_direction(terms: &[Term], v: f64, directions: usize) -> Option<usize> {
    let mut by_direction = vec![0.0; directions];
    for t in terms {
        by_direction[t.direction] += term_p(t, v);
    }
    let (best, p) =
        by_direction.iter().enumerate().fold(
            (0, 0.0),
            |acc, (d, &p)| if p > acc.1 { (d, p) } else { acc },
        );
    (p > 0.0).then_some(best)
}
