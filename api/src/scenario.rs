//! The Scenario: one wind/temperature case to simulate on one model.
//!
//! Only `model_id`, `wind.speed_m_s`, `wind.direction_deg` and `duration_s`
//! are required. Defaults (all documented on the fields, and filled in by
//! [`Scenario::parse`], so a stored job shows every value the solver used):
//!
//! | field | default |
//! |---|---|
//! | `name` | none |
//! | `wind.reference_height_m` | 10 m |
//! | `wind.profile` | `{"kind":"log","roughness_length_m":0.3}` |
//! | `air.temperature_c` | 15 °C (ISA) |
//! | `air.pressure_pa` | 101325 Pa (ISA, at ground) |
//! | `air.lapse_rate_k_per_km` | 6.5 K/km (ISA) |
//! | `resolution` | `{"target_particles": 1000000}` |
//! | `domain.*` | null = derived from the model (COST 732: 5H upstream, 15H downstream, 5H lateral and above) |
//! | `outputs.snapshot_interval_s` | 5 s (a last snapshot is always written at the end; ≥ 0.01 s, at most 10⁴ snapshots a run) |
//! | `outputs.slice_heights_m` | `[2.0]` (pedestrian level) |
//! | `outputs.vertical_slices` | `[{"axis":"y","offset_m":0.0}]` |
//! | `outputs.point_cloud_stride` | 8 |
//! | `outputs.probes` | `[]` |
//! | `outputs.map_speed_max_m_s` | none = from the inflow (the job's maps share one scale either way) |
//! | `outputs.averaging_start_s` | none = the second half of the run (mean and RMS slices, probe statistics) |
//! | `backend` | `auto` |

use serde::{Deserialize, Serialize};
use uuid::Uuid;

use crate::validate::{Checker, ValidationErrors};

/// Default number of particles when the scenario gives no resolution.
pub const DEFAULT_TARGET_PARTICLES: u64 = 1_000_000;
/// Longest simulated duration accepted (one simulated day).
pub const MAX_DURATION_S: f64 = 86_400.0;
/// Bounds on `resolution.target_particles`.
pub const MIN_TARGET_PARTICLES: u64 = 1_000;
pub const MAX_TARGET_PARTICLES: u64 = 2_000_000_000;
/// Shortest `outputs.snapshot_interval_s`, s: ten snapshots per simulated
/// second at most (each is a point cloud, slices and images on disk).
pub const MIN_SNAPSHOT_INTERVAL_S: f64 = 0.01;
/// Most snapshots one run may write (`duration_s / snapshot_interval_s`), so
/// a scenario cannot fill the disk with snapshots.
pub const MAX_SNAPSHOTS: f64 = 10_000.0;
/// At most this many probes, slices of each kind.
pub const MAX_PROBES: usize = 256;
pub const MAX_SLICES: usize = 64;
/// Longest `name` (bytes).
pub const MAX_NAME_LEN: usize = 200;
/// Pedestrian level of the comfort products and the estimate's warning, m
/// above ground: the middle of the 1.5–2 m band.
pub const PEDESTRIAN_HEIGHT_M: f64 = 1.75;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// The uploaded model (`POST /v1/models`) to simulate.
    pub model_id: Uuid,
    /// Free text label, at most 200 bytes.
    #[serde(default)]
    pub name: Option<String>,
    pub wind: Wind,
    #[serde(default)]
    pub air: Air,
    #[serde(default)]
    pub resolution: Resolution,
    #[serde(default)]
    pub domain: DomainSpec,
    /// Simulated physical time, seconds (0 < d ≤ 86400).
    pub duration_s: f64,
    #[serde(default)]
    pub outputs: Outputs,
    #[serde(default)]
    pub backend: Device,
    /// Fans and aspirators (v1.1; default none), see `ventilation`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub devices: Vec<crate::ventilation::VentilationDevice>,
    /// Passive tracers and the zones they visit (API.md v1.1; default none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracers: Option<crate::tracers::Tracers>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct Wind {
    /// Wind speed at the reference height, m/s (0 < v ≤ 100).
    pub speed_m_s: f64,
    /// Meteorological direction: where the wind blows FROM, degrees clockwise
    /// from north (+y). 0 ≤ d ≤ 360.
    pub direction_deg: f64,
    /// Height above ground at which `speed_m_s` holds, m (default 10).
    #[serde(default = "default_reference_height")]
    pub reference_height_m: f64,
    /// Vertical inflow profile (default log law, z0 = 0.3 m).
    #[serde(default)]
    pub profile: WindProfile,
}

fn default_reference_height() -> f64 {
    10.0
}

/// Inflow profile u(z).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum WindProfile {
    /// u(z) = speed everywhere.
    Uniform,
    /// u(z) = speed · ln(z/z0) / ln(z_ref/z0).
    Log {
        /// Aerodynamic roughness length z0, m (default 0.3; 0 < z0 < reference height).
        #[serde(default = "default_roughness")]
        roughness_length_m: f64,
    },
    /// u(z) = speed · (z/z_ref)^α.
    Power {
        /// Exponent α (default 0.2; 0 < α ≤ 1).
        #[serde(default = "default_exponent")]
        exponent: f64,
    },
}

fn default_roughness() -> f64 {
    0.3
}
fn default_exponent() -> f64 {
    0.2
}

impl Default for WindProfile {
    fn default() -> Self {
        WindProfile::Log {
            roughness_length_m: default_roughness(),
        }
    }
}

/// Ground-level air state; the solver builds a hydrostatic atmosphere from it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct Air {
    /// Air temperature at ground, °C (default 15; −60 … 60).
    #[serde(default = "default_temperature")]
    pub temperature_c: f64,
    /// Pressure at ground, Pa (default 101325; 50000 … 110000).
    #[serde(default = "default_pressure")]
    pub pressure_pa: f64,
    /// Temperature decrease with height, K/km (default 6.5; −20 … 20; negative is an inversion).
    #[serde(default = "default_lapse")]
    pub lapse_rate_k_per_km: f64,
}

fn default_temperature() -> f64 {
    15.0
}
fn default_pressure() -> f64 {
    101_325.0
}
fn default_lapse() -> f64 {
    6.5
}

impl Default for Air {
    fn default() -> Self {
        Air {
            temperature_c: default_temperature(),
            pressure_pa: default_pressure(),
            lapse_rate_k_per_km: default_lapse(),
        }
    }
}

impl Air {
    pub fn temperature_k(&self) -> f64 {
        self.temperature_c + 273.15
    }
}

/// Either an explicit particle spacing or a target particle count (exactly
/// one; after [`Scenario::parse`] exactly one is set).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct Resolution {
    /// Lattice spacing of the particles, m (> 0, ≤ 100).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub particle_spacing_m: Option<f64>,
    /// Particle count the domain is sized for (1000 … 2e9; default 1e6).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_particles: Option<u64>,
    /// Nested resolution levels around the model (1–5; default 1 =
    /// uniform), the spacing doubling at each level outward.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub levels: Option<u32>,
    /// The finest region's margin around the model's box, m (≥ 0; default
    /// half the model's height); only with levels > 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refine_margin_m: Option<f64>,
}

/// Most resolution levels a scenario may ask for.
pub const MAX_LEVELS: u32 = 5;

impl Default for Resolution {
    fn default() -> Self {
        Resolution {
            particle_spacing_m: None,
            target_particles: Some(DEFAULT_TARGET_PARTICLES),
            levels: None,
            refine_margin_m: None,
        }
    }
}

/// Tunnel box around the model in the wind frame; a null entry is derived
/// from the model's height H (COST 732 best practice).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct DomainSpec {
    /// Free length before the model, m (default 5H).
    #[serde(default)]
    pub upstream_m: Option<f64>,
    /// Free length behind the model, m (default 15H).
    #[serde(default)]
    pub downstream_m: Option<f64>,
    /// Free width on each side of the model, m (default 5H).
    #[serde(default)]
    pub lateral_m: Option<f64>,
    /// Total height of the domain above ground, m (default H + 5H).
    #[serde(default)]
    pub height_m: Option<f64>,
    /// Ground level in model coordinates, m (default: the model's lowest z).
    #[serde(default)]
    pub ground_z_m: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct Outputs {
    /// Simulated time between snapshots, s (default 5; 0.01 … 86400, and at
    /// most 10⁴ snapshots: `duration_s / snapshot_interval_s ≤ 10000`). A
    /// last snapshot is always written at the end of the run.
    #[serde(default = "default_snapshot_interval")]
    pub snapshot_interval_s: f64,
    /// Heights above ground of horizontal |U| slices, m (default [2.0]).
    #[serde(default = "default_slice_heights")]
    pub slice_heights_m: Vec<f64>,
    /// Vertical slices (default one through the model centre along y = 0).
    #[serde(default = "default_vertical_slices")]
    pub vertical_slices: Vec<VerticalSlice>,
    /// Every k-th gas particle goes into snapshot point clouds (default 8; ≥ 1).
    #[serde(default = "default_stride")]
    pub point_cloud_stride: u32,
    /// Named points whose velocity, pressure and temperature are recorded.
    #[serde(default)]
    pub probes: Vec<Probe>,
    /// Top of the slice maps' speed colour scale, m/s (> 0; the speed-ratio
    /// maps use it ÷ `wind.speed_m_s`). Unset: 1.5 × the inflow's fastest
    /// speed on the maps, rounded up. Every map of a job shares the scale.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub map_speed_max_m_s: Option<f64>,
    /// Start of the averaging window of the mean and RMS slices and the
    /// probes' statistics, s (≥ 0 and < `duration_s`). Unset: the second
    /// half of the run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub averaging_start_s: Option<f64>,
}

fn default_snapshot_interval() -> f64 {
    5.0
}
fn default_slice_heights() -> Vec<f64> {
    vec![2.0]
}
fn default_vertical_slices() -> Vec<VerticalSlice> {
    vec![VerticalSlice {
        axis: SliceAxis::Y,
        offset_m: 0.0,
    }]
}
fn default_stride() -> u32 {
    8
}

impl Default for Outputs {
    fn default() -> Self {
        Outputs {
            snapshot_interval_s: default_snapshot_interval(),
            slice_heights_m: default_slice_heights(),
            vertical_slices: default_vertical_slices(),
            point_cloud_stride: default_stride(),
            map_speed_max_m_s: None,
            probes: Vec::new(),
            averaging_start_s: None,
        }
    }
}

/// A vertical slice: the plane `axis = offset_m` in model coordinates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct VerticalSlice {
    pub axis: SliceAxis,
    #[serde(default)]
    pub offset_m: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "lowercase")]
pub enum SliceAxis {
    X,
    Y,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct Probe {
    /// Unique within the scenario; letters, digits, `_`, `-`, `.` (1–64 bytes).
    pub name: String,
    /// Position in model coordinates, m.
    pub position_m: [f64; 3],
}

// Named `Device`, not `Backend`: the solver's `Backend` trait is what runs
// on it. The wire keeps the field name `backend`.
/// The device a job asks to run on: `auto` (CUDA when the worker has a GPU,
/// else the CPU), `cuda` or `cpu`.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "lowercase")]
pub enum Device {
    #[default]
    Auto,
    Cuda,
    Cpu,
}

impl Device {
    pub fn as_str(self) -> &'static str {
        match self {
            Device::Auto => "auto",
            Device::Cuda => "cuda",
            Device::Cpu => "cpu",
        }
    }
}

impl std::str::FromStr for Device {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "auto" => Ok(Device::Auto),
            "cuda" => Ok(Device::Cuda),
            "cpu" => Ok(Device::Cpu),
            other => Err(format!("unknown backend {other:?} (auto, cuda or cpu)")),
        }
    }
}

impl std::fmt::Display for Device {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl Scenario {
    /// Decode and validate a request body that is already known to be JSON.
    /// Missing optional fields get their defaults; every error names its field
    /// path. This is the one entry point the server uses for `POST /v1/jobs`.
    pub fn parse(value: serde_json::Value) -> Result<Scenario, ValidationErrors> {
        let scenario: Scenario = crate::validate::decode(value)?;
        let scenario = scenario.normalized();
        scenario.validate()?;
        Ok(scenario)
    }

    /// Fill derived defaults (a resolution with neither field set gets the
    /// default target particle count).
    pub fn normalized(mut self) -> Scenario {
        if self.resolution.particle_spacing_m.is_none()
            && self.resolution.target_particles.is_none()
        {
            self.resolution.target_particles = Some(DEFAULT_TARGET_PARTICLES);
        }
        self
    }

    /// Check every field; collects all errors rather than stopping at the first.
    pub fn validate(&self) -> Result<(), ValidationErrors> {
        let mut errors = ValidationErrors::new();
        let mut c = Checker {
            errors: &mut errors,
        };
        if let Some(name) = &self.name
            && name.len() > MAX_NAME_LEN
        {
            c.errors
                .push("name", format!("must be at most {MAX_NAME_LEN} bytes"));
        }
        self.wind.check(&mut c);
        self.air.check(&mut c);
        self.resolution.check(&mut c);
        self.domain.check(&mut c);
        c.in_open_closed("duration_s", self.duration_s, 0.0, MAX_DURATION_S, "s");
        self.outputs.check(&mut c);
        self.check_snapshot_count(&mut c);
        self.check_averaging_start(&mut c);
        crate::ventilation::check(&self.devices, &mut c);
        if let Some(t) = &self.tracers {
            t.check(&mut c, self.duration_s);
        }
        errors.into_result()
    }

    /// `outputs.averaging_start_s` in [0, duration_s).
    fn check_averaging_start(&self, c: &mut Checker<'_>) {
        let Some(t) = self.outputs.averaging_start_s else {
            return;
        };
        let field = "outputs.averaging_start_s";
        if !c.finite(field, t) {
            return;
        }
        if t < 0.0 || t >= self.duration_s {
            c.errors.push(
                field,
                format!(
                    "must be at least 0 s and before the end of the run ({} s)",
                    self.duration_s
                ),
            );
        }
    }

    /// At most [`MAX_SNAPSHOTS`] snapshots a run (each one is files on disk).
    fn check_snapshot_count(&self, c: &mut Checker<'_>) {
        let (d, iv) = (self.duration_s, self.outputs.snapshot_interval_s);
        // Only when both are valid on their own; their own errors say the rest.
        let valid = d.is_finite() && d > 0.0 && iv.is_finite() && iv >= MIN_SNAPSHOT_INTERVAL_S;
        // A relative slack so that e.g. 100 s / 0.01 s (10⁴ in decimal) passes.
        if valid && d / iv > MAX_SNAPSHOTS * (1.0 + 1e-9) {
            c.errors.push(
                "outputs.snapshot_interval_s",
                format!(
                    "gives {:.0} snapshots over duration_s = {d} s; at most {MAX_SNAPSHOTS} are \
                     written, so it must be at least {} s",
                    (d / iv).ceil(),
                    d / MAX_SNAPSHOTS
                ),
            );
        }
    }
}

impl Wind {
    fn check(&self, c: &mut Checker<'_>) {
        c.in_open_closed("wind.speed_m_s", self.speed_m_s, 0.0, 100.0, "m/s");
        c.in_closed(
            "wind.direction_deg",
            self.direction_deg,
            0.0,
            360.0,
            "degrees",
        );
        c.in_open_closed(
            "wind.reference_height_m",
            self.reference_height_m,
            0.0,
            1000.0,
            "m",
        );
        match self.profile {
            WindProfile::Uniform => {}
            WindProfile::Log { roughness_length_m } => {
                let f = "wind.profile.roughness_length_m";
                if c.finite(f, roughness_length_m)
                    && !(roughness_length_m > 0.0 && roughness_length_m < self.reference_height_m)
                {
                    c.errors.push(
                        f,
                        format!(
                            "must be greater than 0 m and below wind.reference_height_m ({} m), got {roughness_length_m}",
                            self.reference_height_m
                        ),
                    );
                }
            }
            WindProfile::Power { exponent } => {
                c.in_open_closed("wind.profile.exponent", exponent, 0.0, 1.0, "");
            }
        }
    }
}

impl Air {
    fn check(&self, c: &mut Checker<'_>) {
        c.in_closed("air.temperature_c", self.temperature_c, -60.0, 60.0, "°C");
        c.in_closed(
            "air.pressure_pa",
            self.pressure_pa,
            50_000.0,
            110_000.0,
            "Pa",
        );
        c.in_closed(
            "air.lapse_rate_k_per_km",
            self.lapse_rate_k_per_km,
            -20.0,
            20.0,
            "K/km",
        );
    }
}

impl Resolution {
    fn check(&self, c: &mut Checker<'_>) {
        match (self.particle_spacing_m, self.target_particles) {
            (Some(_), Some(_)) => c.errors.push(
                "resolution",
                "give either particle_spacing_m or target_particles, not both",
            ),
            (Some(s), None) => {
                c.in_open_closed("resolution.particle_spacing_m", s, 0.0, 100.0, "m")
            }
            (None, Some(n)) => {
                if !(MIN_TARGET_PARTICLES..=MAX_TARGET_PARTICLES).contains(&n) {
                    c.errors.push(
                        "resolution.target_particles",
                        format!(
                            "must be between {MIN_TARGET_PARTICLES} and {MAX_TARGET_PARTICLES}, got {n}"
                        ),
                    );
                }
            }
            (None, None) => {}
        }
        if let Some(k) = self.levels
            && !(1..=MAX_LEVELS).contains(&k)
        {
            c.errors.push(
                "resolution.levels",
                format!("must be between 1 and {MAX_LEVELS}, got {k}"),
            );
        }
        if let Some(m) = self.refine_margin_m {
            if !(m.is_finite() && m >= 0.0) {
                c.errors.push(
                    "resolution.refine_margin_m",
                    format!("must be a finite length ≥ 0 m, got {m}"),
                );
            } else if self.levels.unwrap_or(1) <= 1 {
                c.errors.push(
                    "resolution.refine_margin_m",
                    "applies only with resolution.levels > 1",
                );
            }
        }
    }

    /// The levels asked for (1: uniform).
    pub fn level_count(&self) -> u32 {
        self.levels.unwrap_or(1)
    }
}

impl DomainSpec {
    fn check(&self, c: &mut Checker<'_>) {
        for (field, v) in [
            ("domain.upstream_m", self.upstream_m),
            ("domain.downstream_m", self.downstream_m),
            ("domain.lateral_m", self.lateral_m),
            ("domain.height_m", self.height_m),
        ] {
            if let Some(v) = v {
                c.in_open_closed(field, v, 0.0, 100_000.0, "m");
            }
        }
        if let Some(g) = self.ground_z_m {
            c.finite("domain.ground_z_m", g);
        }
    }
}

impl Outputs {
    fn check(&self, c: &mut Checker<'_>) {
        c.in_closed(
            "outputs.snapshot_interval_s",
            self.snapshot_interval_s,
            MIN_SNAPSHOT_INTERVAL_S,
            MAX_DURATION_S,
            "s",
        );
        if self.slice_heights_m.len() > MAX_SLICES {
            c.errors.push(
                "outputs.slice_heights_m",
                format!("at most {MAX_SLICES} slices"),
            );
        }
        for (i, h) in self.slice_heights_m.iter().enumerate() {
            c.in_closed(
                &format!("outputs.slice_heights_m[{i}]"),
                *h,
                0.0,
                100_000.0,
                "m",
            );
        }
        if self.vertical_slices.len() > MAX_SLICES {
            c.errors.push(
                "outputs.vertical_slices",
                format!("at most {MAX_SLICES} slices"),
            );
        }
        for (i, s) in self.vertical_slices.iter().enumerate() {
            c.finite(
                &format!("outputs.vertical_slices[{i}].offset_m"),
                s.offset_m,
            );
        }
        if self.point_cloud_stride == 0 {
            c.errors
                .push("outputs.point_cloud_stride", "must be at least 1");
        }
        if let Some(v) = self.map_speed_max_m_s {
            c.in_open_closed("outputs.map_speed_max_m_s", v, 0.0, 1000.0, "m/s");
        }
        self.check_probes(c);
    }

    /// At most `MAX_PROBES`, each with a unique well-formed name and a
    /// finite position.
    fn check_probes(&self, c: &mut Checker<'_>) {
        if self.probes.len() > MAX_PROBES {
            c.errors
                .push("outputs.probes", format!("at most {MAX_PROBES} probes"));
        }
        let mut seen = std::collections::HashSet::new();
        for (i, p) in self.probes.iter().enumerate() {
            let f = format!("outputs.probes[{i}].name");
            if p.name.is_empty()
                || p.name.len() > 64
                || !p
                    .name
                    .bytes()
                    .all(|b| b.is_ascii_alphanumeric() || b"_-.".contains(&b))
            {
                c.errors
                    .push(&f, "must be 1–64 letters, digits, '_', '-' or '.'");
            } else if !seen.insert(p.name.as_str()) {
                c.errors
                    .push(&f, format!("duplicate probe name {:?}", p.name));
            }
            for (k, v) in p.position_m.iter().enumerate() {
                c.finite(&format!("outputs.probes[{i}].position_m[{k}]"), *v);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn minimal() -> serde_json::Value {
        json!({
            "model_id": "0193b3a0-0000-7000-8000-000000000001",
            "wind": {"speed_m_s": 10.0, "direction_deg": 225.0},
            "duration_s": 60.0
        })
    }

    #[test]
    fn minimal_scenario_gets_documented_defaults() {
        let s = Scenario::parse(minimal()).unwrap();
        assert_eq!(s.wind.reference_height_m, 10.0);
        assert_eq!(
            s.wind.profile,
            WindProfile::Log {
                roughness_length_m: 0.3
            }
        );
        assert_eq!(s.air, Air::default());
        assert_eq!(s.air.pressure_pa, 101_325.0);
        assert_eq!(
            s.resolution.target_particles,
            Some(DEFAULT_TARGET_PARTICLES)
        );
        assert_eq!(s.resolution.particle_spacing_m, None);
        assert_eq!(s.outputs.point_cloud_stride, 8);
        assert_eq!(s.outputs.slice_heights_m, vec![2.0]);
        assert_eq!(s.backend, Device::Auto);
        assert_eq!(s.domain, DomainSpec::default());
    }

    #[test]
    fn example_from_the_contract_parses_and_round_trips() {
        let v = json!({
            "model_id": "0193b3a0-0000-7000-8000-000000000001",
            "name": "SW 10 m/s, summer noon",
            "wind": {"speed_m_s": 10.0, "direction_deg": 225.0, "reference_height_m": 10.0,
                     "profile": {"kind": "log", "roughness_length_m": 0.3}},
            "air": {"temperature_c": 25.0, "pressure_pa": 101325.0, "lapse_rate_k_per_km": 6.5},
            "resolution": {"particle_spacing_m": 1.0},
            "domain": {"upstream_m": null, "downstream_m": null, "lateral_m": null, "height_m": null},
            "duration_s": 60.0,
            "outputs": {"snapshot_interval_s": 5.0, "slice_heights_m": [2.0, 12.0, 21.0, 40.0],
                        "vertical_slices": [{"axis": "y", "offset_m": 0.0}],
                        "point_cloud_stride": 8,
                        "probes": [{"name": "pitch_centre", "position_m": [0.0, 0.0, 2.0]}]},
            "backend": "auto"
        });
        let s = Scenario::parse(v).unwrap();
        assert_eq!(s.resolution.particle_spacing_m, Some(1.0));
        assert_eq!(s.resolution.target_particles, None);
        assert_eq!(s.air.temperature_c, 25.0);
        let again = Scenario::parse(serde_json::to_value(&s).unwrap()).unwrap();
        assert_eq!(again, s);
    }

    fn field_of(v: serde_json::Value) -> String {
        Scenario::parse(v)
            .unwrap_err()
            .first_field()
            .unwrap()
            .to_string()
    }

    #[test]
    fn missing_required_field_is_named() {
        let mut v = minimal();
        v["wind"].as_object_mut().unwrap().remove("speed_m_s");
        assert_eq!(field_of(v), "wind.speed_m_s");
        let mut v = minimal();
        v.as_object_mut().unwrap().remove("duration_s");
        assert_eq!(field_of(v), "duration_s");
    }

    #[test]
    fn wrong_type_and_unknown_field_are_named() {
        let mut v = minimal();
        v["wind"]["speed_m_s"] = json!("fast");
        assert_eq!(field_of(v), "wind.speed_m_s");
        let mut v = minimal();
        v["wind"]["sped_m_s"] = json!(3.0);
        assert_eq!(field_of(v), "wind.sped_m_s");
        let mut v = minimal();
        v["outputs"] = json!({"probes": [{"name": "a", "position_m": [0, 0]}]});
        assert_eq!(field_of(v), "outputs.probes[0].position_m");
        let mut v = minimal();
        v["model_id"] = json!("not-a-uuid");
        assert_eq!(field_of(v), "model_id");
        let mut v = minimal();
        v["wind"]["profile"] = json!({"kind": "spiral"});
        assert!(field_of(v).starts_with("wind.profile"));
    }

    #[test]
    fn out_of_range_values_are_named() {
        let cases = [
            ("/wind/speed_m_s", json!(-1.0), "wind.speed_m_s"),
            ("/wind/speed_m_s", json!(0.0), "wind.speed_m_s"),
            ("/wind/direction_deg", json!(400.0), "wind.direction_deg"),
            ("/duration_s", json!(0.0), "duration_s"),
        ];
        for (ptr, val, field) in cases {
            let mut v = minimal();
            *v.pointer_mut(ptr).unwrap() = val;
            assert_eq!(field_of(v), field, "{ptr}");
        }
        let mut v = minimal();
        v["wind"]["profile"] = json!({"kind": "log", "roughness_length_m": 20.0});
        assert_eq!(field_of(v), "wind.profile.roughness_length_m");
        let mut v = minimal();
        v["resolution"] = json!({"particle_spacing_m": 1.0, "target_particles": 5000});
        assert_eq!(field_of(v), "resolution");
        for bad in [0, 6] {
            let mut v = minimal();
            v["resolution"] = json!({"particle_spacing_m": 1.0, "levels": bad});
            assert_eq!(field_of(v), "resolution.levels");
        }
        for bad in [
            json!({"levels": 3, "refine_margin_m": -1.0}),
            json!({"refine_margin_m": 5.0}),
        ] {
            let mut v = minimal();
            v["resolution"] = bad;
            assert_eq!(field_of(v), "resolution.refine_margin_m");
        }
        let mut v = minimal();
        v["resolution"] = json!({"particle_spacing_m": 1.0, "levels": 3, "refine_margin_m": 5.0});
        assert_eq!(Scenario::parse(v).unwrap().resolution.level_count(), 3);
        let mut v = minimal();
        v["outputs"] = json!({"point_cloud_stride": 0});
        assert_eq!(field_of(v), "outputs.point_cloud_stride");
        let mut v = minimal();
        v["outputs"] = json!({"probes": [{"name": "a", "position_m": [0, 0, 1]},
                                          {"name": "a", "position_m": [1, 0, 1]}]});
        assert_eq!(field_of(v), "outputs.probes[1].name");
        let mut v = minimal();
        v["outputs"] = json!({"map_speed_max_m_s": 0.0});
        assert_eq!(field_of(v), "outputs.map_speed_max_m_s");
    }

    #[test]
    fn snapshot_interval_is_bounded_below_and_by_the_snapshot_count() {
        let with = |duration: f64, interval: f64| {
            let mut v = minimal();
            v["duration_s"] = json!(duration);
            v["outputs"] = json!({"snapshot_interval_s": interval});
            v
        };
        // The disk filler of issue 20: a snapshot every step for a day.
        assert_eq!(
            field_of(with(86_400.0, 1e-9)),
            "outputs.snapshot_interval_s"
        );
        // Below the floor even for a short run.
        assert_eq!(field_of(with(0.05, 0.001)), "outputs.snapshot_interval_s");
        // Above the floor but 86400 / 0.5 = 172800 snapshots.
        let e = Scenario::parse(with(86_400.0, 0.5)).unwrap_err();
        assert_eq!(e.first_field(), Some("outputs.snapshot_interval_s"));
        assert!(e.to_string().contains("at least 8.64 s"), "{e}");
        // Exactly the bounds pass.
        assert!(Scenario::parse(with(100.0, MIN_SNAPSHOT_INTERVAL_S)).is_ok());
        assert!(Scenario::parse(with(86_400.0, 8.64)).is_ok());
        assert!(Scenario::parse(with(0.05, 0.05)).is_ok());
    }

    #[test]
    fn a_fixed_map_scale_is_accepted_and_kept() {
        let mut v = minimal();
        v["outputs"] = json!({"map_speed_max_m_s": 12.0});
        let s = Scenario::parse(v).unwrap();
        assert_eq!(s.outputs.map_speed_max_m_s, Some(12.0));
        let back = serde_json::to_value(&s).unwrap();
        assert_eq!(back["outputs"]["map_speed_max_m_s"], 12.0);
        // Unset, the stored scenario does not mention it.
        let s = Scenario::parse(minimal()).unwrap();
        assert!(
            serde_json::to_value(&s).unwrap()["outputs"]
                .get("map_speed_max_m_s")
                .is_none()
        );
    }

    #[test]
    fn all_errors_are_collected() {
        let mut v = minimal();
        v["wind"]["speed_m_s"] = json!(500.0);
        v["duration_s"] = json!(-3.0);
        let e = Scenario::parse(v).unwrap_err();
        let fields: Vec<_> = e.0.iter().map(|f| f.field.as_str()).collect();
        assert_eq!(fields, vec!["wind.speed_m_s", "duration_s"]);
    }

    #[test]
    fn averaging_start_is_optional_and_before_the_end() {
        let with = |t: serde_json::Value| {
            let mut v = minimal();
            v["outputs"] = json!({ "averaging_start_s": t });
            v
        };
        assert_eq!(
            Scenario::parse(minimal())
                .unwrap()
                .outputs
                .averaging_start_s,
            None
        );
        let s = Scenario::parse(with(json!(12.5))).unwrap();
        assert_eq!(s.outputs.averaging_start_s, Some(12.5));
        assert!(Scenario::parse(with(json!(0.0))).is_ok());
        for bad in [json!(-1.0), json!(60.0), json!(61.0)] {
            assert_eq!(
                field_of(with(bad.clone())),
                "outputs.averaging_start_s",
                "{bad}"
            );
        }
    }
}
