//! Pedestrian wind comfort studies (API.md v1.1, "Comfort studies"): the
//! pure library the studies service calls. No I/O beyond byte slices and
//! `Write` sinks; the caller reads the jobs' [`PedestrianField`]s and
//! stores what [`run`] returns.
//!
//! - [`climate`]: validation of a [`Climate`] and of a study's directions;
//! - [`weather`]: hourly records from EPW and CSV files;
//! - [`fit`]: sector frequencies and Weibull A, k by maximum likelihood;
//! - [`grid`]: the common pedestrian grid and each direction's ratio and
//!   gust factor on it;
//! - [`criteria`]: Lawson LDDC, City of London, NEN 8100 categories;
//! - [`check`]: every input check of [`run`];
//! - [`aggregate`]: exceedance probabilities, V5, classes per cell;
//! - [`report`]: per probe and per area, `report.json` and `report.csv`;
//! - [`render`] and [`rose`]: `comfort.png`, `safety.png`, `wind_rose.png`;
//! - [`mcap`]: `study.mcap` of `foxglove.Grid`s.

pub mod aggregate;
pub mod check;
pub mod climate;
pub mod criteria;
pub mod error;
pub mod fit;
pub mod grid;
pub mod mcap;
pub mod render;
pub mod report;
pub mod rose;
pub mod weather;

pub use aerosph_api::{Climate, Criteria, PedestrianField, SectorClimate};
pub use aggregate::Aggregate;
pub use climate::{validate_climate, validate_directions};
pub use error::{ComfortError, InputError};
pub use fit::{FIT_METHOD, Fit, fit};
pub use report::{Report, ReportArea, ReportProbe};
pub use weather::{HourlyRecord, parse_epw, parse_hourly_csv};

use climate::{SAME_DIRECTION_DEG, angular_distance};
use render::MapKind;

/// Artifact names of a study.
pub const STUDY_MCAP: &str = "study.mcap";
pub const COMFORT_PNG: &str = "comfort.png";
pub const SAFETY_PNG: &str = "safety.png";
pub const WIND_ROSE_PNG: &str = "wind_rose.png";
pub const REPORT_JSON: &str = "report.json";
pub const REPORT_CSV: &str = "report.csv";

/// Everything one study's aggregation needs.
#[derive(Debug, Clone)]
pub struct StudyInputs {
    pub title: String,
    /// Validated (it is checked again).
    pub climate: Climate,
    pub criteria: Criteria,
    /// One per direction, each `.check()`ed; `wind_direction_deg` inside.
    pub directions: Vec<PedestrianField>,
    pub probes: Vec<ReportProbe>,
    pub areas: Vec<ReportArea>,
    /// The model's outline at pedestrian height in plan, model frame: segments.
    pub outline: Vec<[[f64; 2]; 2]>,
}

/// What a study produces.
#[derive(Debug, Clone)]
pub struct StudyOutputs {
    /// Artifact name → bytes: "study.mcap", "comfort.png", "safety.png",
    /// "wind_rose.png", "report.json", "report.csv".
    pub artifacts: Vec<(String, Vec<u8>)>,
    /// The same as report.json.
    pub report: serde_json::Value,
    /// E.g. the constant gust factor used.
    pub warnings: Vec<String>,
}

/// Aggregates a study and writes its artifacts. Bad inputs come back as
/// [`ComfortError::Input`], every error naming its field.
pub fn run(inputs: &StudyInputs) -> Result<StudyOutputs, ComfortError> {
    let scheme = check::check_inputs(inputs)?;
    let (grid, samples) = grid::common_grid(&inputs.directions)?;
    let agg = aggregate::aggregate(scheme, &inputs.climate, grid, samples);
    let warnings = warnings(&agg, inputs);
    let report = report::build(
        &inputs.title,
        &agg,
        &inputs.probes,
        &inputs.areas,
        &warnings,
    );
    let report_json =
        serde_json::to_value(&report).map_err(|e| ComfortError::Report(e.to_string()))?;
    let json_bytes =
        serde_json::to_vec_pretty(&report_json).map_err(|e| ComfortError::Report(e.to_string()))?;
    let mut mcap = Vec::new();
    mcap::write_study_mcap(&mut mcap, &agg)?;
    let map = |kind, artifact| {
        render::render_map(&agg, kind, &inputs.title, &inputs.outline, &warnings)
            .map(|m| m.png)
            .map_err(|source| ComfortError::Render { artifact, source })
    };
    let rose = rose::wind_rose_png(&inputs.climate, &inputs.title).map_err(|source| {
        ComfortError::Render {
            artifact: WIND_ROSE_PNG,
            source,
        }
    })?;
    let artifacts = vec![
        (STUDY_MCAP.to_string(), mcap),
        (COMFORT_PNG.to_string(), map(MapKind::Comfort, COMFORT_PNG)?),
        (SAFETY_PNG.to_string(), map(MapKind::Safety, SAFETY_PNG)?),
        (WIND_ROSE_PNG.to_string(), rose),
        (REPORT_JSON.to_string(), json_bytes),
        (REPORT_CSV.to_string(), report::to_csv(&report).into_bytes()),
    ];
    Ok(StudyOutputs {
        artifacts,
        report: report_json,
        warnings,
    })
}

/// What the aggregation assumed: the constant gust factor, sectors that
/// use a direction other than their own, directions no sector uses.
fn warnings(agg: &Aggregate, inputs: &StudyInputs) -> Vec<String> {
    let mut out = Vec::new();
    let constant: Vec<String> = agg
        .directions
        .iter()
        .filter(|d| !d.measured_gusts)
        .map(|d| format!("{}°", d.direction_deg))
        .collect();
    if agg.scheme.criteria.uses_gusts() && !constant.is_empty() {
        out.push(format!(
            "gust factor: the constant {:.3} (Lawson's GEM with an assumed turbulence intensity of {:.0}%) for directions without turbulence statistics: {}",
            grid::DEFAULT_GUST_FACTOR,
            100.0 * grid::DEFAULT_TURBULENCE_INTENSITY,
            constant.join(", ")
        ));
    }
    for (s, &d) in inputs.climate.sectors.iter().zip(&agg.sector_direction) {
        let dir = agg.directions[d].direction_deg;
        if angular_distance(s.direction_deg, dir) >= SAME_DIRECTION_DEG {
            out.push(format!(
                "sector {}° uses the nearest direction {dir}°",
                s.direction_deg
            ));
        }
    }
    for (i, d) in agg.directions.iter().enumerate() {
        if !agg.sector_direction.contains(&i) {
            out.push(format!(
                "direction {}° is nearest to no climate sector and is not used",
                d.direction_deg
            ));
        }
    }
    out
}
