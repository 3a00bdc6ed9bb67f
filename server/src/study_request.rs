//! `POST /v1/studies`' body, decoded field by field so that every error
//! names its field path, and the study as stored (`StoredRequest`). No I/O:
//! a climate named by id (`{"hourly_csv": "<id>"}`) is resolved by the
//! route between [`decode`] and [`finish`].
//!
//! Decisions where API.md is silent (README "Comfort studies" says them too):
//! - without `sectors` and `directions_deg` the directions are the climate's
//!   sector centres; with either, the climate must have one sector per
//!   direction, centred on it;
//! - the template's `wind.reference_height_m` may be left out (it is set to
//!   the climate's reference height) or must equal it: the ratio the
//!   aggregation uses is relative to the climate's reference speed;
//! - `pedestrian_height_m` must be the jobs' pedestrian plane height
//!   (1.75 m), the only plane every job writes as `fields/pedestrian.json`.

use aerosph_api::scenario::PEDESTRIAN_HEIGHT_M;
use aerosph_api::{Climate, Criteria, Scenario, StudyArea, ValidationErrors};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use uuid::Uuid;

use crate::error::ApiError;
use crate::study_store::{StudyRow, corrupt};

/// Most directions a study may have.
pub const MAX_DIRECTIONS: usize = 36;
/// Most report areas.
pub const MAX_AREAS: usize = 50;
const MAX_NAME_LEN: usize = 200;
/// Two directions closer than this (degrees) are the same one.
const SAME_DIRECTION_DEG: f64 = 1e-6;

const FIELDS: [&str; 9] = [
    "model_id",
    "name",
    "sectors",
    "directions_deg",
    "climate",
    "criteria",
    "pedestrian_height_m",
    "areas",
    "scenario",
];

/// The climate as the request gives it.
#[derive(Debug, Clone)]
pub enum ClimateSource {
    Given(Climate),
    /// A climate `POST /v1/climates` fitted, by id.
    Fitted(Uuid),
}

/// A decoded request before its climate is resolved.
#[derive(Debug, Clone)]
pub struct Draft {
    pub model_id: Uuid,
    pub name: Option<String>,
    pub directions: Option<Vec<f64>>,
    pub climate: ClimateSource,
    pub criteria: Criteria,
    pub pedestrian_height_m: f64,
    pub areas: Vec<StudyArea>,
    pub scenario: Map<String, Value>,
}

/// The study as stored in `studies.request`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StoredRequest {
    pub directions_deg: Vec<f64>,
    pub climate: Climate,
    /// The fitted climate it came from, if named by id.
    #[serde(default)]
    pub climate_id: Option<Uuid>,
    pub criteria: Criteria,
    pub pedestrian_height_m: f64,
    pub areas: Vec<StudyArea>,
    /// The template, with `wind.reference_height_m` set.
    pub scenario: Value,
}

impl StoredRequest {
    pub fn from_row(row: &StudyRow) -> Result<StoredRequest, ApiError> {
        serde_json::from_str(&row.request).map_err(|e| corrupt("request", e))
    }
}

/// Decodes everything but the named climate's contents.
pub fn decode(body: Value) -> Result<Draft, ValidationErrors> {
    let mut e = ValidationErrors::new();
    let Value::Object(body) = body else {
        e.push("", "the body must be a JSON object");
        return Err(e);
    };
    for k in body.keys().filter(|k| !FIELDS.contains(&k.as_str())) {
        e.push(
            k.as_str(),
            format!("unknown field; expected one of {}", FIELDS.join(", ")),
        );
    }
    let model_id = match body.get("model_id").and_then(Value::as_str) {
        Some(s) => s
            .parse::<Uuid>()
            .map_err(|_| e.push("model_id", "must be a UUID"))
            .ok(),
        None => {
            e.push("model_id", "is required (the id of an uploaded model)");
            None
        }
    };
    let name = match body.get("name") {
        None | Some(Value::Null) => None,
        Some(Value::String(s)) if s.len() <= MAX_NAME_LEN => Some(s.clone()),
        Some(_) => {
            e.push(
                "name",
                format!("must be a string of at most {MAX_NAME_LEN} bytes"),
            );
            None
        }
    };
    let directions = directions(&body, &mut e);
    let climate = climate(body.get("climate"), &mut e);
    let criteria = match body.get("criteria") {
        None => {
            e.push("criteria", "is required (lawson_lddc, lawson_city_of_london, nen8100 or davenport)");
            None
        }
        Some(v) => serde_json::from_value::<Criteria>(v.clone())
            .map_err(|_| {
                e.push(
                    "criteria",
                    format!(
                        "unknown criteria {v}; one of lawson_lddc, lawson_city_of_london, nen8100, davenport"
                    ),
                )
            })
            .ok(),
    };
    // Criteria the library cannot apply yet (Davenport) are refused here,
    // not after every job has run.
    if let Some(c) = criteria
        && let Err(err) = aerosph_comfort::criteria::scheme(c)
    {
        e.push(err.at, err.message);
    }
    let pedestrian_height_m = pedestrian_height(body.get("pedestrian_height_m"), &mut e);
    let areas = areas(body.get("areas"), &mut e);
    let scenario = template(body.get("scenario"), &mut e);
    match (model_id, climate, criteria, scenario) {
        (Some(model_id), Some(climate), Some(criteria), Some(scenario)) if e.is_empty() => {
            Ok(Draft {
                model_id,
                name,
                directions,
                climate,
                criteria,
                pedestrian_height_m,
                areas,
                scenario,
            })
        }
        _ => Err(e),
    }
}

/// `sectors` (1 … 36) or `directions_deg` (distinct, in [0, 360)); `None`
/// when neither is given.
fn directions(body: &Map<String, Value>, e: &mut ValidationErrors) -> Option<Vec<f64>> {
    match (body.get("sectors"), body.get("directions_deg")) {
        (Some(_), Some(_)) => {
            e.push("sectors", "give sectors or directions_deg, not both");
            None
        }
        (Some(v), None) => match v.as_u64() {
            Some(n @ 1..=36) => Some((0..n).map(|i| i as f64 * 360.0 / n as f64).collect()),
            _ => {
                e.push(
                    "sectors",
                    format!("must be an integer 1 … {MAX_DIRECTIONS}, got {v}"),
                );
                None
            }
        },
        (None, Some(v)) => direction_list(v, e),
        (None, None) => None,
    }
}

fn direction_list(v: &Value, e: &mut ValidationErrors) -> Option<Vec<f64>> {
    let Some(items) = v
        .as_array()
        .filter(|a| (1..=MAX_DIRECTIONS).contains(&a.len()))
    else {
        e.push(
            "directions_deg",
            format!("must be a list of 1 … {MAX_DIRECTIONS} directions"),
        );
        return None;
    };
    let mut out: Vec<f64> = Vec::new();
    let before = e.0.len();
    for (i, d) in items.iter().enumerate() {
        let field = format!("directions_deg[{i}]");
        match d.as_f64() {
            Some(d) if (0.0..360.0).contains(&d) => {
                if let Some(j) = out.iter().position(|o| (o - d).abs() < SAME_DIRECTION_DEG) {
                    e.push(field, format!("{d}° duplicates directions_deg[{j}]"));
                }
                out.push(d);
            }
            _ => e.push(
                field,
                format!("must be a number of degrees in [0, 360), got {d}"),
            ),
        }
    }
    (e.0.len() == before).then_some(out)
}

fn climate(v: Option<&Value>, e: &mut ValidationErrors) -> Option<ClimateSource> {
    let Some(v) = v else {
        e.push(
            "climate",
            "is required: per-sector statistics or {\"hourly_csv\": \"<climate id>\"}",
        );
        return None;
    };
    if let Some(named) = v.get("hourly_csv") {
        if v.as_object().is_some_and(|o| o.len() != 1) {
            e.push("climate", "with hourly_csv, give nothing else");
            return None;
        }
        return match named.as_str().and_then(|s| s.parse::<Uuid>().ok()) {
            Some(id) => Some(ClimateSource::Fitted(id)),
            None => {
                e.push(
                    "climate.hourly_csv",
                    "must be the id POST /v1/climates answered",
                );
                None
            }
        };
    }
    let climate: Climate = match decode_at("climate", v) {
        Ok(c) => c,
        Err(err) => {
            e.0.extend(err.0);
            return None;
        }
    };
    let before = e.0.len();
    check_climate(&climate, e);
    (e.0.len() == before).then_some(ClimateSource::Given(climate))
}

/// `v` decoded as `T`, a failure named by its path under `prefix`.
fn decode_at<T: serde::de::DeserializeOwned>(
    prefix: &str,
    v: &Value,
) -> Result<T, ValidationErrors> {
    aerosph_api::validate::decode(v.clone()).map_err(|errors| {
        let mut out = ValidationErrors::new();
        for fe in errors.0 {
            let field = match fe.field.as_str() {
                "" => prefix.to_string(),
                f if f.starts_with('[') => format!("{prefix}{f}"),
                f => format!("{prefix}.{f}"),
            };
            out.push(field, fe.message);
        }
        out
    })
}

/// The comfort library's checks of a climate (field paths `climate.…`).
pub fn check_climate(c: &Climate, e: &mut ValidationErrors) {
    if let Err(errors) = aerosph_comfort::validate_climate(c) {
        for err in errors {
            e.push(err.at, err.message);
        }
    }
}

fn pedestrian_height(v: Option<&Value>, e: &mut ValidationErrors) -> f64 {
    match v {
        None | Some(Value::Null) => PEDESTRIAN_HEIGHT_M,
        Some(v) => match v.as_f64() {
            Some(h) if (h - PEDESTRIAN_HEIGHT_M).abs() < 1e-9 => h,
            _ => {
                e.push(
                    "pedestrian_height_m",
                    format!(
                        "must be {PEDESTRIAN_HEIGHT_M} m (got {v}): the jobs write their \
                         pedestrian plane at that height, the only one a study can aggregate"
                    ),
                );
                PEDESTRIAN_HEIGHT_M
            }
        },
    }
}

fn areas(v: Option<&Value>, e: &mut ValidationErrors) -> Vec<StudyArea> {
    let Some(v) = v.filter(|v| !v.is_null()) else {
        return Vec::new();
    };
    let areas: Vec<StudyArea> = match decode_at("areas", v) {
        Ok(a) => a,
        Err(err) => {
            e.0.extend(err.0);
            return Vec::new();
        }
    };
    if areas.len() > MAX_AREAS {
        e.push("areas", format!("at most {MAX_AREAS} areas"));
    }
    for (i, a) in areas.iter().enumerate() {
        if a.name.is_empty() || a.name.len() > 100 {
            e.push(format!("areas[{i}].name"), "must be 1 … 100 bytes");
        }
        let ok = (0..2)
            .all(|k| a.min_m[k].is_finite() && a.max_m[k].is_finite() && a.min_m[k] < a.max_m[k]);
        if !ok {
            e.push(
                format!("areas[{i}].max_m"),
                "must be finite and above min_m on both axes",
            );
        }
    }
    areas
}

fn template(v: Option<&Value>, e: &mut ValidationErrors) -> Option<Map<String, Value>> {
    let Some(Value::Object(t)) = v else {
        e.push(
            "scenario",
            "is required: a job scenario without model_id and wind.direction_deg",
        );
        return None;
    };
    if t.contains_key("model_id") {
        e.push(
            "scenario.model_id",
            "is set by the study (its model_id); leave it out",
        );
    }
    match t.get("wind") {
        Some(Value::Object(w)) if w.contains_key("direction_deg") => e.push(
            "scenario.wind.direction_deg",
            "is set per direction by the study; leave it out",
        ),
        Some(Value::Object(_)) => {}
        _ => e.push(
            "scenario.wind",
            "is required (at least speed_m_s, the reference speed)",
        ),
    }
    Some(t.clone())
}

/// The stored request and each direction's job scenario, validated as a
/// job's (field paths `scenario.…`).
pub fn finish(
    d: Draft,
    climate: Climate,
    climate_id: Option<Uuid>,
) -> Result<(StoredRequest, Vec<Scenario>), ValidationErrors> {
    let mut e = ValidationErrors::new();
    let directions = match d.directions {
        Some(dirs) => {
            match_climate(&dirs, &climate, &mut e);
            dirs
        }
        None => climate.sectors.iter().map(|s| s.direction_deg).collect(),
    };
    if directions.len() > MAX_DIRECTIONS {
        e.push(
            "climate.sectors",
            format!("at most {MAX_DIRECTIONS} sectors"),
        );
    }
    let mut template = d.scenario;
    set_reference_height(&mut template, climate.reference_height_m, &mut e);
    if !e.is_empty() {
        return Err(e);
    }
    let mut scenarios = Vec::with_capacity(directions.len());
    for &dir in &directions {
        match job_scenario(&template, d.model_id, dir) {
            Ok(s) => scenarios.push(s),
            Err(errors) => {
                for fe in errors.0 {
                    e.push(format!("scenario.{}", fe.field), fe.message);
                }
                return Err(e);
            }
        }
    }
    let stored = StoredRequest {
        directions_deg: directions,
        climate,
        climate_id,
        criteria: d.criteria,
        pedestrian_height_m: d.pedestrian_height_m,
        areas: d.areas,
        scenario: Value::Object(template),
    };
    Ok((stored, scenarios))
}

/// One sector per direction, centred on it.
fn match_climate(dirs: &[f64], c: &Climate, e: &mut ValidationErrors) {
    if dirs.len() != c.sectors.len() {
        e.push(
            "climate.sectors",
            format!(
                "has {} sectors for {} directions; give one sector per direction",
                c.sectors.len(),
                dirs.len()
            ),
        );
        return;
    }
    for (i, s) in c.sectors.iter().enumerate() {
        let near = |d: &f64| angle_between(*d, s.direction_deg) < SAME_DIRECTION_DEG;
        if !dirs.iter().any(near) {
            e.push(
                format!("climate.sectors[{i}].direction_deg"),
                format!("{}° is none of the study's directions", s.direction_deg),
            );
        }
    }
}

fn angle_between(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

fn set_reference_height(t: &mut Map<String, Value>, h: f64, e: &mut ValidationErrors) {
    let Some(Value::Object(w)) = t.get_mut("wind") else {
        return;
    };
    match w.get("reference_height_m").map(Value::as_f64) {
        None => {
            w.insert("reference_height_m".into(), Value::from(h));
        }
        Some(Some(given)) if (given - h).abs() < 1e-9 => {}
        Some(_) => e.push(
            "scenario.wind.reference_height_m",
            format!(
                "must equal the climate's reference height {h} m (or be left out): the \
                 aggregation scales each direction's speeds by the climate at that height"
            ),
        ),
    }
}

fn job_scenario(
    t: &Map<String, Value>,
    model: Uuid,
    dir: f64,
) -> Result<Scenario, ValidationErrors> {
    let mut s = t.clone();
    s.insert("model_id".into(), Value::from(model.to_string()));
    if let Some(Value::Object(w)) = s.get_mut("wind") {
        w.insert("direction_deg".into(), Value::from(dir));
    }
    let mut sc = Scenario::parse(Value::Object(s))?;
    if sc.name.is_none() {
        sc.name = Some(format!("direction {dir}°"));
    }
    Ok(sc)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn body() -> Value {
        json!({"model_id": Uuid::nil(), "sectors": 4, "criteria": "lawson_lddc",
               "climate": {"reference_height_m": 10.0, "sectors": [
                   {"direction_deg": 0.0, "frequency": 0.25, "weibull_a_m_s": 5.0, "weibull_k": 2.0},
                   {"direction_deg": 90.0, "frequency": 0.25, "weibull_a_m_s": 5.0, "weibull_k": 2.0},
                   {"direction_deg": 180.0, "frequency": 0.25, "weibull_a_m_s": 5.0, "weibull_k": 2.0},
                   {"direction_deg": 270.0, "frequency": 0.25, "weibull_a_m_s": 5.0, "weibull_k": 2.0}]},
               "scenario": {"wind": {"speed_m_s": 10.0}, "duration_s": 1.0}})
    }

    fn fields(r: Result<Draft, ValidationErrors>) -> Vec<String> {
        r.err().unwrap().0.into_iter().map(|e| e.field).collect()
    }

    #[test]
    fn four_sectors_give_four_job_scenarios_with_the_reference_height() {
        let d = decode(body()).unwrap();
        let ClimateSource::Given(c) = d.climate.clone() else {
            panic!()
        };
        let (stored, jobs) = finish(d, c, None).unwrap();
        assert_eq!(stored.directions_deg, vec![0.0, 90.0, 180.0, 270.0]);
        let dirs: Vec<f64> = jobs.iter().map(|s| s.wind.direction_deg).collect();
        assert_eq!(dirs, stored.directions_deg);
        assert!(jobs.iter().all(|s| s.wind.reference_height_m == 10.0));
    }

    #[test]
    fn each_bad_field_is_named() {
        let mut b = body();
        b["criteria"] = json!("lawson");
        assert_eq!(fields(decode(b)), ["criteria"]);
        let mut b = body();
        b.as_object_mut().unwrap().remove("sectors");
        b["directions_deg"] = json!([0.0, 90.0, 90.0, 270.0]);
        assert_eq!(fields(decode(b)), ["directions_deg[2]"]);
        let mut b = body();
        b["sectors"] = json!(37);
        assert_eq!(fields(decode(b)), ["sectors"]);
        let mut b = body();
        b["scenario"]["wind"]["direction_deg"] = json!(10.0);
        assert_eq!(fields(decode(b)), ["scenario.wind.direction_deg"]);
        let mut b = body();
        b["scenario"]["wind"]["reference_height_m"] = json!(20.0);
        let d = decode(b).unwrap();
        let ClimateSource::Given(c) = d.climate.clone() else {
            panic!()
        };
        let e = finish(d, c, None).unwrap_err();
        assert_eq!(e.first_field(), Some("scenario.wind.reference_height_m"));
        let mut b = body();
        b["scenario"]["duration_s"] = json!(-1.0);
        let d = decode(b).unwrap();
        let ClimateSource::Given(c) = d.climate.clone() else {
            panic!()
        };
        assert_eq!(
            finish(d, c, None).unwrap_err().first_field(),
            Some("scenario.duration_s")
        );
    }

    #[test]
    fn directions_must_match_the_climate_sectors() {
        let mut b = body();
        b["sectors"] = json!(8);
        let d = decode(b).unwrap();
        let ClimateSource::Given(c) = d.climate.clone() else {
            panic!()
        };
        assert_eq!(
            finish(d, c, None).unwrap_err().first_field(),
            Some("climate.sectors")
        );
    }
}
