//! Passive tracers (API.md v1.1, "Passive tracers and devices"): the
//! scenario's `tracers` — releases of points carried by the air and the
//! zones whose visits are counted — and the `summary.json` rows they
//! produce. Checks that need only the request are here; the server checks
//! against the domain and the model at submit (`server/src/tracer_checks.rs`).

use std::collections::HashSet;

use serde::{Deserialize, Serialize};

use crate::validate::Checker;

/// Most tracers one scenario may release, over all releases.
pub const MAX_TRACERS: u64 = 10_000_000;
/// Most releases and most zones of one scenario.
pub const MAX_RELEASES: usize = 64;
pub const MAX_ZONES: usize = 64;
/// Fastest settling or active flight speed accepted, m/s.
pub const MAX_TRACER_SPEED_M_S: f64 = 100.0;

/// An axis-aligned box in the model frame, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct BoxM {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

impl BoxM {
    fn check(&self, c: &mut Checker<'_>, field: &str) {
        let finite = self.min.iter().chain(&self.max).all(|v| v.is_finite());
        if !finite {
            c.errors.push(field, "min and max must be finite numbers");
        } else if (0..3).any(|a| self.max[a] < self.min[a]) {
            c.errors
                .push(field, "max must be at least min on every axis");
        }
    }

    pub fn contains(&self, p: [f64; 3]) -> bool {
        (0..3).all(|a| p[a] >= self.min[a] && p[a] <= self.max[a])
    }
}

/// The scenario's `tracers`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct Tracers {
    pub releases: Vec<TracerRelease>,
    #[serde(default)]
    pub zones: Vec<TracerZone>,
}

/// `count` tracers placed at random in `box_m`, released uniformly in time
/// over [`start_s`, `end_s`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct TracerRelease {
    pub name: String,
    pub box_m: BoxM,
    pub count: u64,
    #[serde(default)]
    pub start_s: f64,
    #[serde(default)]
    pub end_s: f64,
    /// Fall speed in still air, m/s (≥ 0; default 0).
    #[serde(default)]
    pub settling_speed_m_s: f64,
    /// Own flight speed along a random heading, m/s (≥ 0; default 0).
    #[serde(default)]
    pub active_speed_m_s: f64,
    /// Random walk with the SPS eddy viscosity (default true).
    #[serde(default = "yes")]
    pub turbulent_diffusion: bool,
}

fn yes() -> bool {
    true
}

/// A zone whose visits are counted: a box, or the inside of the model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct TracerZone {
    pub name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub box_m: Option<BoxM>,
    /// Inside the model's closed surface (ray parity, as the geometry's fill).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub inside_model: bool,
}

/// One `summary.json` `tracers[]` row: a release's visits of a zone.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct TracerZoneSummary {
    pub release: String,
    pub zone: String,
    /// Distinct tracers of the release seen inside the zone.
    pub entered: u64,
    /// `entered` / the release's count.
    pub fraction_entered: f64,
    /// Simulated time of the first snapshot with one of them inside, s.
    pub first_arrival_s: Option<f64>,
    /// Mean over the tracers that entered of their time inside, s.
    pub mean_residence_s: Option<f64>,
    /// Tracers of the release deposited on a solid by the end.
    pub deposited: u64,
    /// Tracers of the release gone through the outflow by the end.
    pub left: u64,
}

impl Tracers {
    pub fn total(&self) -> u64 {
        self.releases.iter().map(|r| r.count).sum()
    }

    pub(crate) fn check(&self, c: &mut Checker<'_>, duration_s: f64) {
        if self.releases.is_empty() {
            c.errors
                .push("tracers.releases", "must name at least one release");
        }
        if self.releases.len() > MAX_RELEASES {
            c.errors.push(
                "tracers.releases",
                format!("at most {MAX_RELEASES} releases"),
            );
        }
        if self.zones.len() > MAX_ZONES {
            c.errors
                .push("tracers.zones", format!("at most {MAX_ZONES} zones"));
        }
        let mut names = HashSet::new();
        for (i, r) in self.releases.iter().enumerate() {
            r.check(c, &format!("tracers.releases[{i}]"), duration_s);
            if !names.insert(r.name.as_str()) {
                c.errors.push(
                    format!("tracers.releases[{i}].name"),
                    format!("`{}` names two releases", r.name),
                );
            }
        }
        if self.total() > MAX_TRACERS {
            c.errors.push(
                "tracers.releases",
                format!("{} tracers in all; at most {MAX_TRACERS}", self.total()),
            );
        }
        let mut names = HashSet::new();
        for (i, z) in self.zones.iter().enumerate() {
            z.check(c, &format!("tracers.zones[{i}]"));
            if !names.insert(z.name.as_str()) {
                c.errors.push(
                    format!("tracers.zones[{i}].name"),
                    format!("`{}` names two zones", z.name),
                );
            }
        }
    }
}

fn check_name(c: &mut Checker<'_>, field: &str, name: &str) {
    if name.is_empty() || name.len() > 64 {
        c.errors.push(field, "must be 1 to 64 bytes");
    }
}

impl TracerRelease {
    fn check(&self, c: &mut Checker<'_>, at: &str, duration_s: f64) {
        check_name(c, &format!("{at}.name"), &self.name);
        self.box_m.check(c, &format!("{at}.box_m"));
        if self.count == 0 || self.count > MAX_TRACERS {
            c.errors.push(
                format!("{at}.count"),
                format!("must be between 1 and {MAX_TRACERS}, got {}", self.count),
            );
        }
        c.in_closed(
            &format!("{at}.start_s"),
            self.start_s,
            0.0,
            duration_s.max(0.0),
            "s",
        );
        if c.finite(&format!("{at}.end_s"), self.end_s) && self.end_s < self.start_s {
            c.errors
                .push(format!("{at}.end_s"), "must be at least start_s");
        }
        let top = MAX_TRACER_SPEED_M_S;
        c.in_closed(
            &format!("{at}.settling_speed_m_s"),
            self.settling_speed_m_s,
            0.0,
            top,
            "m/s",
        );
        c.in_closed(
            &format!("{at}.active_speed_m_s"),
            self.active_speed_m_s,
            0.0,
            top,
            "m/s",
        );
    }
}

impl TracerZone {
    fn check(&self, c: &mut Checker<'_>, at: &str) {
        check_name(c, &format!("{at}.name"), &self.name);
        match (&self.box_m, self.inside_model) {
            (Some(b), false) => b.check(c, &format!("{at}.box_m")),
            (None, true) => {}
            _ => c.errors.push(
                format!("{at}.box_m"),
                "give box_m or inside_model: true, one of them",
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::validate::ValidationErrors;

    fn fields(t: serde_json::Value) -> Vec<String> {
        let t: Tracers = serde_json::from_value(t).unwrap();
        let mut errors = ValidationErrors::new();
        t.check(
            &mut Checker {
                errors: &mut errors,
            },
            60.0,
        );
        errors.0.into_iter().map(|e| e.field).collect()
    }

    fn release(extra: serde_json::Value) -> serde_json::Value {
        let mut r = serde_json::json!({"name": "a", "box_m": {"min": [0, 0, 0], "max": [1, 1, 1]},
            "count": 100, "start_s": 0, "end_s": 10});
        for (k, v) in extra.as_object().unwrap() {
            r[k] = v.clone();
        }
        r
    }

    #[test]
    fn good_tracers_pass_and_take_their_defaults() {
        let t = serde_json::json!({"releases": [release(serde_json::json!({}))],
            "zones": [{"name": "bowl", "box_m": {"min": [0, 0, 0], "max": [2, 2, 2]}},
                      {"name": "inside", "inside_model": true}]});
        assert!(fields(t.clone()).is_empty());
        let t: Tracers = serde_json::from_value(t).unwrap();
        assert!(t.releases[0].turbulent_diffusion);
        assert_eq!(t.releases[0].settling_speed_m_s, 0.0);
    }

    #[test]
    fn bad_tracers_name_their_fields() {
        let cases = [
            (
                release(serde_json::json!({"count": 0})),
                "tracers.releases[0].count",
            ),
            (
                release(serde_json::json!({"end_s": -1})),
                "tracers.releases[0].end_s",
            ),
            (
                release(serde_json::json!({"start_s": 100, "end_s": 100})),
                "tracers.releases[0].start_s",
            ),
            (
                release(serde_json::json!({"settling_speed_m_s": -1})),
                "tracers.releases[0].settling_speed_m_s",
            ),
            (
                release(serde_json::json!({"active_speed_m_s": -0.5})),
                "tracers.releases[0].active_speed_m_s",
            ),
            (
                release(serde_json::json!({"box_m": {"min": [0, 0, 2], "max": [1, 1, 1]}})),
                "tracers.releases[0].box_m",
            ),
            (
                release(serde_json::json!({"name": ""})),
                "tracers.releases[0].name",
            ),
        ];
        for (r, field) in cases {
            let got = fields(serde_json::json!({"releases": [r]}));
            assert_eq!(got, vec![field.to_string()]);
        }
        // More than 10 M in all, over two releases of valid counts.
        let big = |n: &str| release(serde_json::json!({"name": n, "count": 6_000_000}));
        assert_eq!(
            fields(serde_json::json!({"releases": [big("a"), big("b")]})),
            vec!["tracers.releases"]
        );
        let twice = serde_json::json!({"releases": [release(serde_json::json!({})), release(serde_json::json!({}))]});
        assert_eq!(fields(twice), vec!["tracers.releases[1].name"]);
        let zone = serde_json::json!({"releases": [release(serde_json::json!({}))],
            "zones": [{"name": "z", "inside_model": true, "box_m": {"min": [0, 0, 0], "max": [1, 1, 1]}}]});
        assert_eq!(fields(zone), vec!["tracers.zones[0].box_m"]);
    }
}
