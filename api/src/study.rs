//! Comfort studies (API.md v1.1): the site's wind climate and the comfort
//! criteria. The study request, its states and its listing join these here.

use serde::{Deserialize, Serialize};
use time::OffsetDateTime;
use uuid::Uuid;

/// The wind statistics of one direction sector at the site.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct SectorClimate {
    /// Centre of the sector, degrees clockwise from north, where the wind comes from.
    pub direction_deg: f64,
    /// Fraction of the time the wind blows from this sector (all sectors sum to 1).
    pub frequency: f64,
    /// Weibull scale A of the hourly mean speed at the reference height, m/s.
    pub weibull_a_m_s: f64,
    /// Weibull shape k (> 0).
    pub weibull_k: f64,
}

/// The site's wind climate per sector at one reference height.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct Climate {
    /// Height of the statistics above the ground, m (10 m for most weather stations).
    pub reference_height_m: f64,
    pub sectors: Vec<SectorClimate>,
}

/// The comfort and safety criteria a study applies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Criteria {
    /// Lawson LDDC: V5 classes sitting … uncomfortable, two safety limits.
    LawsonLddc,
    /// The City of London's variant of Lawson (five comfort classes).
    LawsonCityOfLondon,
    /// NEN 8100: classes A–E by P(U > 5 m/s), danger by P(U > 15 m/s).
    Nen8100,
    /// Davenport (1972) by the speed exceeded 5 % of the time (see aerosph-comfort).
    Davenport,
}

impl Criteria {
    pub const ALL: [Criteria; 4] = [
        Criteria::LawsonLddc,
        Criteria::LawsonCityOfLondon,
        Criteria::Nen8100,
        Criteria::Davenport,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            Criteria::LawsonLddc => "lawson_lddc",
            Criteria::LawsonCityOfLondon => "lawson_city_of_london",
            Criteria::Nen8100 => "nen8100",
            Criteria::Davenport => "davenport",
        }
    }

    /// Whether the criteria judge gusts (the aggregation then multiplies
    /// each cell's ratio by its gust factor).
    pub fn uses_gusts(self) -> bool {
        matches!(self, Criteria::LawsonLddc | Criteria::LawsonCityOfLondon)
    }
}

impl std::str::FromStr for Criteria {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Criteria::ALL
            .into_iter()
            .find(|c| c.as_str() == s)
            .ok_or_else(|| {
                format!(
                    "unknown criteria {s:?} (lawson_lddc, lawson_city_of_london, nen8100 or davenport)"
                )
            })
    }
}

/// Lifecycle of a study: `queued → running → aggregating → succeeded |
/// failed | cancelled`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "lowercase")]
pub enum StudyState {
    /// No job of the study has been claimed yet.
    Queued,
    /// At least one job was claimed; not all have succeeded.
    Running,
    /// Every job succeeded; the comfort aggregation runs.
    Aggregating,
    Succeeded,
    Failed,
    Cancelled,
}

impl StudyState {
    pub const ALL: [StudyState; 6] = [
        StudyState::Queued,
        StudyState::Running,
        StudyState::Aggregating,
        StudyState::Succeeded,
        StudyState::Failed,
        StudyState::Cancelled,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            StudyState::Queued => "queued",
            StudyState::Running => "running",
            StudyState::Aggregating => "aggregating",
            StudyState::Succeeded => "succeeded",
            StudyState::Failed => "failed",
            StudyState::Cancelled => "cancelled",
        }
    }

    pub fn is_terminal(self) -> bool {
        matches!(
            self,
            StudyState::Succeeded | StudyState::Failed | StudyState::Cancelled
        )
    }
}

impl std::str::FromStr for StudyState {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        StudyState::ALL
            .into_iter()
            .find(|st| st.as_str() == s)
            .ok_or_else(|| {
                format!(
                    "unknown study state {s:?} (queued, running, aggregating, succeeded, failed or cancelled)"
                )
            })
    }
}

impl std::fmt::Display for StudyState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A named rectangle of the report (model frame, plan, metres).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct StudyArea {
    pub name: String,
    pub min_m: [f64; 2],
    pub max_m: [f64; 2],
}

/// The body of `POST /v1/studies`, as documented (the server decodes it
/// field by field so that every error names its field path).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct StudyRequest {
    pub model_id: Uuid,
    #[serde(default)]
    pub name: Option<String>,
    /// Evenly spaced directions from north, `360/N` apart (1 … 36).
    /// Without `sectors` and `directions_deg` the climate's sector centres.
    #[serde(default)]
    pub sectors: Option<u32>,
    /// The directions (degrees where the wind comes from, in [0, 360), no duplicates).
    #[serde(default)]
    pub directions_deg: Option<Vec<f64>>,
    /// A [`Climate`], or `{"hourly_csv": "<climate id>"}` naming one that
    /// `POST /v1/climates` fitted from an EPW or CSV upload.
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub climate: serde_json::Value,
    pub criteria: Criteria,
    /// Height of the pedestrian plane, m (default and, for now, only value:
    /// the jobs' pedestrian slice height, 1.75).
    #[serde(default)]
    pub pedestrian_height_m: Option<f64>,
    /// Named areas the report summarises (the scenario's probes are its points).
    #[serde(default)]
    pub areas: Vec<StudyArea>,
    /// A job Scenario without `model_id` and `wind.direction_deg`.
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub scenario: serde_json::Value,
}

/// Progress over all of a study's jobs.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct StudyProgress {
    /// Mean of the jobs' fractions (a succeeded job counts 1), 0 … 1.
    pub fraction: f64,
    pub jobs_total: u32,
    pub jobs_queued: u32,
    pub jobs_running: u32,
    pub jobs_succeeded: u32,
    pub jobs_failed: u32,
    pub jobs_cancelled: u32,
}

/// One direction of a study and its job.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct StudyJob {
    pub direction_deg: f64,
    pub job_id: Uuid,
    pub state: crate::job::JobState,
    /// The job's progress fraction (1 once succeeded).
    pub fraction: f64,
    pub attempts: u32,
    pub error: Option<String>,
}

/// A comfort study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Study {
    pub id: Uuid,
    pub name: Option<String>,
    pub model_id: Uuid,
    pub state: StudyState,
    pub directions_deg: Vec<f64>,
    pub climate: Climate,
    pub criteria: Criteria,
    pub pedestrian_height_m: f64,
    pub areas: Vec<StudyArea>,
    /// The scenario template the jobs were made from.
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub scenario: serde_json::Value,
    #[serde(with = "time::serde::rfc3339")]
    pub created_at: OffsetDateTime,
    #[serde(with = "time::serde::rfc3339::option")]
    pub started_at: Option<OffsetDateTime>,
    #[serde(with = "time::serde::rfc3339::option")]
    pub finished_at: Option<OffsetDateTime>,
    pub progress: StudyProgress,
    pub jobs: Vec<StudyJob>,
    pub error: Option<String>,
    /// `report.json` once the aggregation succeeded.
    #[cfg_attr(feature = "openapi", schema(value_type = Option<Object>))]
    pub report: Option<serde_json::Value>,
    /// What the aggregation assumed (e.g. a constant gust factor).
    #[serde(default)]
    pub warnings: Vec<String>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct StudyList {
    pub studies: Vec<Study>,
    pub next_cursor: Option<String>,
}

/// A climate fitted from an uploaded weather file (`POST /v1/climates`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct FittedClimate {
    /// What a study names: `"climate": {"hourly_csv": "<id>"}`.
    pub id: Uuid,
    /// `epw` or `csv`.
    pub source: String,
    /// Hourly records the fit used.
    pub records: u64,
    pub climate: Climate,
    pub warnings: Vec<String>,
    #[serde(with = "time::serde::rfc3339")]
    pub created_at: OffsetDateTime,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn criteria_names_round_trip_on_the_wire() {
        for c in Criteria::ALL {
            let json = serde_json::to_string(&c).unwrap();
            assert_eq!(json, format!("\"{}\"", c.as_str()));
            assert_eq!(c.as_str().parse::<Criteria>().unwrap(), c);
        }
        assert!("lawson".parse::<Criteria>().is_err());
    }
}
