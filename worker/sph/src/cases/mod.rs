//! Validation cases with analytic or published references. Each case builds
//! its particles, runs on the given backend and returns a [`CaseOutput`]:
//! the summary (`summary.json`) and the profile (`profile.csv`) of the
//! `aerosph-worker case` contract.

pub mod couette;
pub mod cube;
pub mod hydrostatic;
pub mod orifice;
pub mod sod;
pub mod uniform_wind;

use std::io::Write;
use std::path::Path;

use serde_json::{Map, Value, json};

use crate::backend::Backend;
use crate::error::SolverError;
use crate::sim::{RunSummary, Simulation};

/// Names accepted by [`run`] and [`prepare`].
pub const NAMES: &[&str] = &[
    "sod",
    "couette",
    "hydrostatic",
    "orifice",
    "uniform-wind",
    "cube",
];

/// Options shared by all cases.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CaseOptions {
    /// Case-specific resolution (documented per case); None: the default.
    pub resolution: Option<u32>,
    /// Simulated end time, s; None: the case's default.
    pub t_end: Option<f64>,
}

impl CaseOptions {
    pub fn resolution_or(&self, default: u32, min: u32, max: u32) -> Result<u32, SolverError> {
        let r = self.resolution.unwrap_or(default);
        if r < min || r > max {
            return Err(SolverError::invalid(
                "resolution",
                format!("{r} is outside {min}–{max} for this case"),
            ));
        }
        Ok(r)
    }

    pub fn t_end_or(&self, default: f64) -> Result<f64, SolverError> {
        let t = self.t_end.unwrap_or(default);
        crate::error::require_positive("t_end", t)?;
        Ok(t)
    }
}

/// A table with named columns.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Profile {
    pub columns: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl Profile {
    pub fn new(columns: &[&str]) -> Profile {
        Profile {
            columns: columns.iter().map(|c| c.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    pub fn to_csv(&self) -> String {
        let mut s = self.columns.join(",");
        s.push('\n');
        for r in &self.rows {
            let cells: Vec<String> = r.iter().map(|v| format!("{v:.9e}")).collect();
            s.push_str(&cells.join(","));
            s.push('\n');
        }
        s
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct CaseOutput {
    pub case: String,
    pub run: RunSummary,
    pub params: Map<String, Value>,
    pub metrics: Map<String, Value>,
    pub profile: Profile,
}

impl CaseOutput {
    pub fn summary_json(&self) -> Value {
        json!({
            "case": self.case,
            "backend": self.run.backend,
            "particles": self.run.particles,
            "steps": self.run.steps,
            "wall_s": self.run.wall_s,
            "particle_steps_per_s": self.run.particle_steps_per_s,
            "sim_s_per_wall_s": self.run.sim_s_per_wall_s,
            "stage_seconds": self.run.stages,
            "params": self.params,
            "metrics": self.metrics,
        })
    }

    /// Writes `summary.json` and `profile.csv` into `dir` (created if needed).
    pub fn write(&self, dir: &Path) -> Result<(), SolverError> {
        let io = |path: &Path, e: std::io::Error| SolverError::Io {
            path: path.display().to_string(),
            source: e,
        };
        std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
        let sp = dir.join("summary.json");
        let text = serde_json::to_string_pretty(&self.summary_json())
            .map_err(|e| io(&sp, std::io::Error::other(e)))?;
        let mut f = std::fs::File::create(&sp).map_err(|e| io(&sp, e))?;
        f.write_all(text.as_bytes()).map_err(|e| io(&sp, e))?;
        f.write_all(b"\n").map_err(|e| io(&sp, e))?;
        let pp = dir.join("profile.csv");
        std::fs::write(&pp, self.profile.to_csv()).map_err(|e| io(&pp, e))?;
        Ok(())
    }
}

/// A case's starting point, ready to run: the simulation exactly as the
/// case's `run` starts it (resolution and defaults resolved, inflow book,
/// config, snapshot interval), with what the case needs to measure it
/// afterwards. The simulation may be inspected or changed before
/// [`Prepared::run`] (a stage-by-stage comparison uploads it as it is).
pub enum Prepared {
    Sod(sod::Setup),
    Couette(couette::Setup),
    Hydrostatic(hydrostatic::Setup),
    Orifice(orifice::Setup),
    UniformWind(uniform_wind::Setup),
    Cube(cube::Setup),
}

impl Prepared {
    pub fn sim(&self) -> &Simulation {
        match self {
            Prepared::Sod(s) => &s.sim,
            Prepared::Couette(s) => &s.sim,
            Prepared::Hydrostatic(s) => &s.sim,
            Prepared::Orifice(s) => &s.sim,
            Prepared::UniformWind(s) => &s.sim,
            Prepared::Cube(s) => &s.sim,
        }
    }

    pub fn sim_mut(&mut self) -> &mut Simulation {
        match self {
            Prepared::Sod(s) => &mut s.sim,
            Prepared::Couette(s) => &mut s.sim,
            Prepared::Hydrostatic(s) => &mut s.sim,
            Prepared::Orifice(s) => &mut s.sim,
            Prepared::UniformWind(s) => &mut s.sim,
            Prepared::Cube(s) => &mut s.sim,
        }
    }

    pub fn into_sim(self) -> Simulation {
        match self {
            Prepared::Sod(s) => s.sim,
            Prepared::Couette(s) => s.sim,
            Prepared::Hydrostatic(s) => s.sim,
            Prepared::Orifice(s) => s.sim,
            Prepared::UniformWind(s) => s.sim,
            Prepared::Cube(s) => s.sim,
        }
    }

    /// The resolution the case resolved (its own unit, see each case).
    pub fn resolution(&self) -> u32 {
        match self {
            Prepared::Sod(s) => s.resolution,
            Prepared::Couette(s) => s.resolution,
            Prepared::Hydrostatic(s) => s.resolution,
            Prepared::Orifice(s) => s.resolution,
            Prepared::UniformWind(s) => s.resolution,
            Prepared::Cube(s) => s.resolution,
        }
    }

    /// The simulated end time the case resolved, s.
    pub fn t_end(&self) -> f64 {
        match self {
            Prepared::Sod(s) => s.t_end,
            Prepared::Couette(s) => s.t_end,
            Prepared::Hydrostatic(s) => s.t_end,
            Prepared::Orifice(s) => s.t_end,
            Prepared::UniformWind(s) => s.t_end,
            Prepared::Cube(s) => s.t_end,
        }
    }

    /// Runs the case from its starting point and measures it.
    pub fn run(self, backend: &mut dyn Backend) -> Result<CaseOutput, SolverError> {
        match self {
            Prepared::Sod(s) => s.run(backend),
            Prepared::Couette(s) => s.run(backend),
            Prepared::Hydrostatic(s) => s.run(backend),
            Prepared::Orifice(s) => s.run(backend),
            Prepared::UniformWind(s) => s.run(backend),
            Prepared::Cube(s) => s.run(backend),
        }
    }
}

/// The named case's starting point (see [`Prepared`]).
pub fn prepare(name: &str, opts: &CaseOptions) -> Result<Prepared, SolverError> {
    Ok(match name {
        "sod" => Prepared::Sod(sod::prepare(opts)?),
        "couette" => Prepared::Couette(couette::prepare(opts)?),
        "hydrostatic" => Prepared::Hydrostatic(hydrostatic::prepare(opts)?),
        "orifice" => Prepared::Orifice(orifice::prepare(opts)?),
        "uniform-wind" => Prepared::UniformWind(uniform_wind::prepare(opts)?),
        "cube" => Prepared::Cube(cube::prepare(opts)?),
        other => {
            return Err(SolverError::invalid(
                "case",
                format!("unknown case `{other}`; known: {}", NAMES.join(", ")),
            ));
        }
    })
}

/// The exact starting simulation of the named case's [`run`] at these
/// options.
pub fn build(name: &str, opts: &CaseOptions) -> Result<Simulation, SolverError> {
    Ok(prepare(name, opts)?.into_sim())
}

/// Runs the named case.
pub fn run(
    name: &str,
    opts: &CaseOptions,
    backend: &mut dyn Backend,
) -> Result<CaseOutput, SolverError> {
    prepare(name, opts)?.run(backend)
}

/// Mean of values per bin of `width` starting at `start` (empty bins skipped):
/// (bin centre, means of each quantity).
pub(crate) fn bin_means(
    coords: &[f64],
    values: &[Vec<f64>],
    start: f64,
    width: f64,
    nbins: usize,
) -> Vec<(f64, Vec<f64>)> {
    let nq = values.len();
    let mut sums = vec![vec![0.0; nq]; nbins];
    let mut counts = vec![0usize; nbins];
    for (k, &x) in coords.iter().enumerate() {
        let b = ((x - start) / width).floor();
        if b < 0.0 || b >= nbins as f64 {
            continue;
        }
        let b = b as usize;
        counts[b] += 1;
        for q in 0..nq {
            sums[b][q] += values[q][k];
        }
    }
    (0..nbins)
        .filter(|&b| counts[b] > 0)
        .map(|b| {
            let c = counts[b] as f64;
            (
                start + (b as f64 + 0.5) * width,
                sums[b].iter().map(|s| s / c).collect(),
            )
        })
        .collect()
}
