//! Validation of a site's wind [`Climate`] and of a study's directions:
//! every error names its field path (`climate.sectors[3].weibull_k`).

use crate::error::InputError;
use aerosph_api::Climate;

/// Frequencies must sum to 1 within this (API.md).
pub const FREQUENCY_SUM_TOLERANCE: f64 = 0.01;
/// Two directions closer than this (degrees) are the same direction.
pub const SAME_DIRECTION_DEG: f64 = 1e-6;
/// The most sectors a climate (or a fit) may hold: 1° sectors.
pub const MAX_SECTORS: usize = 360;

/// Checks a climate: reference height > 0, 1 to [`MAX_SECTORS`] sectors,
/// directions in [0, 360) without duplicates, frequencies ≥ 0 summing to
/// 1 ± [`FREQUENCY_SUM_TOLERANCE`], Weibull A > 0 and k > 0. All errors at once.
pub fn validate_climate(c: &Climate) -> Result<(), Vec<InputError>> {
    let mut errors = Vec::new();
    if !(c.reference_height_m.is_finite() && c.reference_height_m > 0.0) {
        errors.push(InputError::new(
            "climate.reference_height_m",
            format!("must be positive, got {}", c.reference_height_m),
        ));
    }
    if c.sectors.is_empty() || c.sectors.len() > MAX_SECTORS {
        errors.push(InputError::new(
            "climate.sectors",
            format!(
                "must hold 1 to {MAX_SECTORS} sectors, got {}",
                c.sectors.len()
            ),
        ));
    }
    let directions: Vec<f64> = c.sectors.iter().map(|s| s.direction_deg).collect();
    errors.extend(direction_errors(
        &directions,
        "climate.sectors",
        ".direction_deg",
    ));
    for (i, s) in c.sectors.iter().enumerate() {
        let at = |f: &str| format!("climate.sectors[{i}].{f}");
        if !(s.frequency.is_finite() && (0.0..=1.0).contains(&s.frequency)) {
            errors.push(InputError::new(
                at("frequency"),
                format!("must be in [0, 1], got {}", s.frequency),
            ));
        }
        if !(s.weibull_a_m_s.is_finite() && s.weibull_a_m_s > 0.0) {
            errors.push(InputError::new(
                at("weibull_a_m_s"),
                format!("must be positive, got {}", s.weibull_a_m_s),
            ));
        }
        if !(s.weibull_k.is_finite() && s.weibull_k > 0.0) {
            errors.push(InputError::new(
                at("weibull_k"),
                format!("must be positive, got {}", s.weibull_k),
            ));
        }
    }
    let sum: f64 = c.sectors.iter().map(|s| s.frequency).sum();
    if !c.sectors.is_empty() && (sum - 1.0).abs() > FREQUENCY_SUM_TOLERANCE {
        errors.push(InputError::new(
            "climate.sectors",
            format!("frequencies sum to {sum}, must be 1 ± {FREQUENCY_SUM_TOLERANCE}"),
        ));
    }
    if errors.is_empty() {
        Ok(())
    } else {
        Err(errors)
    }
}

/// Checks a study's list of directions (`directions_deg` of the request):
/// each in [0, 360), no duplicates, 1 to [`MAX_SECTORS`] of them.
pub fn validate_directions(directions_deg: &[f64]) -> Result<(), Vec<InputError>> {
    let mut errors = direction_errors(directions_deg, "directions_deg", "");
    if directions_deg.is_empty() || directions_deg.len() > MAX_SECTORS {
        errors.push(InputError::new(
            "directions_deg",
            format!(
                "must hold 1 to {MAX_SECTORS} directions, got {}",
                directions_deg.len()
            ),
        ));
    }
    if errors.is_empty() {
        Ok(())
    } else {
        Err(errors)
    }
}

/// Range and duplicate errors of a list of directions, at `list[i]suffix`.
pub(crate) fn direction_errors(directions: &[f64], list: &str, suffix: &str) -> Vec<InputError> {
    let mut errors = Vec::new();
    for (i, &d) in directions.iter().enumerate() {
        let at = format!("{list}[{i}]{suffix}");
        if !(d.is_finite() && (0.0..360.0).contains(&d)) {
            errors.push(InputError::new(at, format!("must be in [0, 360), got {d}")));
        } else if let Some(j) = directions[..i]
            .iter()
            .position(|&e| angular_distance(d, e) < SAME_DIRECTION_DEG)
        {
            errors.push(InputError::new(at, format!("{d}° duplicates {list}[{j}]")));
        }
    }
    errors
}

/// The angle between two directions, degrees in [0, 180].
pub fn angular_distance(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}
