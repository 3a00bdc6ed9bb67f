//! Every input check of [`run`](crate::run), all errors at once, each
//! naming its field (`directions[2].reference_height_m`).

use crate::climate::{self, direction_errors, validate_climate};
use crate::error::{ComfortError, InputError};
use crate::{PedestrianField, StudyInputs, criteria, report};

/// The most outline segments a study may pass.
pub const MAX_OUTLINE_SEGMENTS: usize = 200_000;
/// A field's reference height must equal the climate's within this, m.
pub const REFERENCE_HEIGHT_TOLERANCE_M: f64 = 1e-6;

/// Every input check of [`run`], all errors at once; the criteria's scheme.
pub fn check_inputs(inputs: &StudyInputs) -> Result<&'static criteria::Scheme, ComfortError> {
    let mut errors = Vec::new();
    let scheme = criteria::scheme(inputs.criteria)
        .map_err(|e| errors.push(e))
        .ok();
    if let Err(e) = validate_climate(&inputs.climate) {
        errors.extend(e);
    }
    if inputs.directions.is_empty() || inputs.directions.len() > climate::MAX_SECTORS {
        errors.push(InputError::new(
            "directions",
            format!(
                "must hold 1 to {} directions, got {}",
                climate::MAX_SECTORS,
                inputs.directions.len()
            ),
        ));
    }
    let dirs: Vec<f64> = inputs
        .directions
        .iter()
        .map(|f| f.wind_direction_deg)
        .collect();
    errors.extend(direction_errors(&dirs, "directions", ".wind_direction_deg"));
    for (i, f) in inputs.directions.iter().enumerate() {
        errors.extend(check_field(i, f, inputs.climate.reference_height_m));
    }
    if let Err(e) = report::validate_items(&inputs.probes, &inputs.areas) {
        errors.extend(e);
    }
    if inputs.outline.len() > MAX_OUTLINE_SEGMENTS
        || !inputs
            .outline
            .iter()
            .flatten()
            .flatten()
            .all(|v| v.is_finite())
    {
        errors.push(InputError::new(
            "outline",
            format!("at most {MAX_OUTLINE_SEGMENTS} finite segments"),
        ));
    }
    match scheme {
        Some(s) if errors.is_empty() => Ok(s),
        _ => Err(ComfortError::Input(errors)),
    }
}

/// Whether a field's axes span a horizontal plane: unit, orthogonal, no z.
fn plan_axes(f: &PedestrianField) -> bool {
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let tol = 1e-6;
    let unit = |a: [f64; 3]| (dot(a, a) - 1.0).abs() < tol && a[2].abs() < tol;
    unit(f.u_axis) && unit(f.v_axis) && dot(f.u_axis, f.v_axis).abs() < tol
}

/// The checks of direction `i`'s field: its shape, its values, a plan,
/// the climate's reference height.
fn check_field(i: usize, f: &PedestrianField, climate_height_m: f64) -> Vec<InputError> {
    let mut errors = Vec::new();
    if let Err(e) = f.check() {
        errors.push(InputError::new(format!("directions[{i}]"), e.to_string()));
    }
    let bad = |v: &[Option<f32>]| v.iter().flatten().any(|x| !(x.is_finite() && *x >= 0.0));
    if bad(&f.mean_speed_m_s) {
        errors.push(InputError::new(
            format!("directions[{i}].mean_speed_m_s"),
            "speeds must be finite and ≥ 0",
        ));
    }
    if f.gem_m_s.as_deref().is_some_and(bad) {
        errors.push(InputError::new(
            format!("directions[{i}].gem_m_s"),
            "speeds must be finite and ≥ 0",
        ));
    }
    if !plan_axes(f) {
        errors.push(InputError::new(
            format!("directions[{i}].u_axis"),
            "u_axis and v_axis must be orthogonal horizontal unit vectors (a plan)",
        ));
    }
    if (f.reference_height_m - climate_height_m).abs() > REFERENCE_HEIGHT_TOLERANCE_M {
        errors.push(InputError::new(
            format!("directions[{i}].reference_height_m"),
            format!(
                "{} m differs from the climate's {} m",
                f.reference_height_m, climate_height_m
            ),
        ));
    }
    errors
}
