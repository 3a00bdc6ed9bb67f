//! What a device comparison answers, from its two jobs: the state, and
//! once both succeeded the lines per release and zone ("fraction of
//! midges_south entering bowl: 0.31 without devices, 0.12 with") and per
//! device (its achieved flow), built from the two `summary.json` values.
//! No I/O: the route hands it the jobs' states and summaries.

use aerosph_api::{ComparisonDevice, ComparisonRow, JobState, tracers::TracerZoneSummary};
use serde_json::Value;

/// The comparison's state from its jobs' (with devices, without).
pub fn state(with: JobState, without: JobState) -> JobState {
    use JobState::*;
    match (with, without) {
        (Failed, _) | (_, Failed) => Failed,
        (Cancelled, _) | (_, Cancelled) => Cancelled,
        (Succeeded, Succeeded) => Succeeded,
        (Queued, Queued) => Queued,
        _ => Running,
    }
}

/// The answer lines and the numbers behind them.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct Answer {
    pub lines: Vec<String>,
    pub rows: Vec<ComparisonRow>,
    pub devices: Vec<ComparisonDevice>,
    pub warnings: Vec<String>,
}

/// A fraction as the answer prints it: two decimals, more below 0.01 so a
/// small but real fraction does not read as none.
pub fn fraction_text(f: f64) -> String {
    if f == 0.0 || f.abs() >= 0.01 {
        format!("{f:.2}")
    } else {
        format!("{f:.4}")
    }
}

/// A summary's `tracers[]` rows (None: it has none or they do not decode).
fn tracer_rows(summary: &Value) -> Option<Vec<TracerZoneSummary>> {
    serde_json::from_value(summary.get("tracers")?.clone()).ok()
}

/// The answer of two succeeded jobs' summaries; rows follow the order of
/// the run with devices, matched by release and zone.
pub fn answer(with: &Value, without: &Value) -> Answer {
    let mut a = Answer::default();
    let (Some(w), Some(wo)) = (tracer_rows(with), tracer_rows(without)) else {
        a.warnings
            .push("a summary has no tracers[]: no tracer answer".to_string());
        a.devices = devices(with);
        a.lines.extend(a.devices.iter().map(device_line));
        return a;
    };
    for row in w.into_iter().filter(|r| !r.zone.is_empty()) {
        let Some(base) = wo
            .iter()
            .find(|b| b.release == row.release && b.zone == row.zone)
        else {
            a.warnings.push(format!(
                "{} in {}: not in the run without devices",
                row.release, row.zone
            ));
            continue;
        };
        a.lines.push(format!(
            "fraction of {} entering {}: {} without devices, {} with",
            row.release,
            row.zone,
            fraction_text(base.fraction_entered),
            fraction_text(row.fraction_entered)
        ));
        a.rows.push(ComparisonRow {
            release: row.release.clone(),
            zone: row.zone.clone(),
            fraction_change: row.fraction_entered - base.fraction_entered,
            without_devices: base.clone(),
            with_devices: row,
        });
    }
    a.devices = devices(with);
    a.lines.extend(a.devices.iter().map(device_line));
    a
}

/// The devices of a summary's `devices[]` (entries that do not decode are
/// left out).
fn devices(summary: &Value) -> Vec<ComparisonDevice> {
    let Some(list) = summary.get("devices").and_then(Value::as_array) else {
        return Vec::new();
    };
    list.iter()
        .filter_map(|d| {
            Some(ComparisonDevice {
                name: d.get("name")?.as_str()?.to_string(),
                kind: d.get("kind")?.as_str()?.to_string(),
                set_flow_m3_s: d.get("set_flow_m3_s").and_then(Value::as_f64),
                achieved_flow_m3_s: d.get("achieved_flow_m3_s").and_then(Value::as_f64),
            })
        })
        .collect()
}

fn device_line(d: &ComparisonDevice) -> String {
    let flow = |f: f64| format!("{f:.2} m³/s");
    let what = match (d.achieved_flow_m3_s, d.set_flow_m3_s) {
        (Some(a), Some(s)) => format!("{} achieved of {} set", flow(a), flow(s)),
        (Some(a), None) => format!("{} achieved", flow(a)),
        (None, Some(s)) => format!("{} set, achieved not measured", flow(s)),
        (None, None) => "no flow reported".to_string(),
    };
    format!("{} ({}): {what}", d.name, d.kind)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn row(release: &str, zone: &str, entered: u64, of: u64) -> Value {
        json!({"release": release, "zone": zone, "entered": entered,
               "fraction_entered": entered as f64 / of as f64, "first_arrival_s": null,
               "mean_residence_s": null, "deposited": 0, "left": 0})
    }

    #[test]
    fn states_combine_the_worst_first() {
        use JobState::*;
        assert_eq!(state(Succeeded, Failed), Failed);
        assert_eq!(state(Cancelled, Running), Cancelled);
        assert_eq!(state(Succeeded, Queued), Running);
        assert_eq!(state(Queued, Queued), Queued);
        assert_eq!(state(Succeeded, Succeeded), Succeeded);
    }

    #[test]
    fn lines_pair_the_rows_and_name_the_devices() {
        let with = json!({"tracers": [row("m", "bowl", 12, 100), row("m", "inside", 1, 400)],
                          "devices": [{"name": "asp_1", "kind": "aspirator",
                                       "set_flow_m3_s": 25.0, "achieved_flow_m3_s": 24.126}]});
        let without = json!({"tracers": [row("m", "inside", 0, 100), row("m", "bowl", 31, 100)]});
        let a = answer(&with, &without);
        assert_eq!(
            a.lines,
            [
                "fraction of m entering bowl: 0.31 without devices, 0.12 with",
                "fraction of m entering inside: 0.00 without devices, 0.0025 with",
                "asp_1 (aspirator): 24.13 m³/s achieved of 25.00 m³/s set",
            ]
        );
        assert!((a.rows[0].fraction_change + 0.19).abs() < 1e-12);
        assert!(a.warnings.is_empty());
    }

    #[test]
    fn a_row_missing_on_one_side_is_a_warning() {
        let with = json!({"tracers": [row("m", "bowl", 1, 10)]});
        let a = answer(&with, &json!({"tracers": []}));
        assert!(a.lines.is_empty());
        assert_eq!(a.warnings, ["m in bowl: not in the run without devices"]);
        assert_eq!(answer(&with, &json!({})).warnings.len(), 1);
    }
}
