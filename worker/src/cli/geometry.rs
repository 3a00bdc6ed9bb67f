//! `aerosph-worker geometry info|fill|domain|sample`: the geometry
//! library on the command line. Every failure is one line on stderr and
//! a non-zero exit (through `main`).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use aerosph_geometry::domain::{DEFAULT_GROUND_LAYERS, DomainSpec, Resolution};
use aerosph_geometry::fill::{FillParams, fill_mesh};
use aerosph_geometry::levels::{LevelPlan, LevelSpec};
use aerosph_geometry::pipeline::{
    DEFAULT_BYTES_PER_PARTICLE, DomainReport, SetupParams, domain_report, level_plan,
};
use aerosph_geometry::{Units, samples, stats, stl};
use anyhow::{Context, bail};

/// Particles per run when a scenario names no resolution (as the API's default).
const DEFAULT_TARGET_PARTICLES: u64 = 1_000_000;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, clap::Subcommand)]
pub enum Command {
    /// Statistics of an STL model (triangles, bbox, watertight, volume) as JSON.
    Info {
        model: PathBuf,
        /// Unit of the file's coordinates: m, cm, mm or ft.
        #[arg(long, default_value = "m")]
        units: Units,
    },
    /// Fixed particles of a model as CSV (x,y,z in metres, model frame).
    Fill {
        model: PathBuf,
        /// Lattice spacing, m.
        #[arg(long)]
        spacing: f64,
        /// Fill depth below the surface, m (default 3 × spacing).
        #[arg(long)]
        depth: Option<f64>,
        #[arg(long, default_value = "m")]
        units: Units,
        #[arg(long)]
        out: PathBuf,
    },
    /// Domain report for a scenario: sizes, particle counts by type, memory.
    Domain {
        model: PathBuf,
        /// Scenario JSON (as POSTed to /v1/jobs).
        #[arg(long)]
        scenario: PathBuf,
        #[arg(long, default_value = "m")]
        units: Units,
        /// Fill depth below the surface, m (default 3 × spacing).
        #[arg(long)]
        depth: Option<f64>,
        /// Bytes of solver state per particle, for the memory estimate.
        #[arg(long, default_value_t = DEFAULT_BYTES_PER_PARTICLE)]
        bytes_per_particle: f64,
        /// Layers of fixed ground particles.
        #[arg(long, default_value_t = DEFAULT_GROUND_LAYERS)]
        ground_layers: usize,
    },
    /// Write a generated sample model as binary STL (metres).
    Sample {
        #[arg(value_enum)]
        kind: SampleKind,
        #[arg(long)]
        out: PathBuf,
        /// Edge of the cube, m.
        #[arg(long, default_value_t = 10.0)]
        edge: f64,
        /// Write ASCII STL instead of binary.
        #[arg(long)]
        ascii: bool,
    },
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum SampleKind {
    Stadium,
    Cube,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    match args.command {
        Command::Info { model, units } => info(&model, units),
        Command::Fill {
            model,
            spacing,
            depth,
            units,
            out,
        } => fill(&model, spacing, depth, units, &out),
        Command::Domain {
            model,
            scenario,
            units,
            depth,
            bytes_per_particle,
            ground_layers,
        } => domain(
            &model,
            &scenario,
            units,
            depth,
            bytes_per_particle,
            ground_layers,
        ),
        Command::Sample {
            kind,
            out,
            edge,
            ascii,
        } => sample(kind, &out, edge, ascii),
    }
}

fn info(model: &Path, units: Units) -> anyhow::Result<()> {
    let s = stats::analyze_path(model, units).with_context(|| format!("{}", model.display()))?;
    println!("{}", serde_json::to_string_pretty(&s)?);
    Ok(())
}

fn read_model(model: &Path, units: Units) -> anyhow::Result<aerosph_geometry::Mesh> {
    stl::read_path(model, units).with_context(|| format!("{}", model.display()))
}

fn fill(
    model: &Path,
    spacing: f64,
    depth: Option<f64>,
    units: Units,
    out: &Path,
) -> anyhow::Result<()> {
    let mesh = read_model(model, units)?;
    let f = fill_mesh(&mesh, &FillParams { spacing, depth })?;
    let file = File::create(out).with_context(|| format!("creating {}", out.display()))?;
    let mut w = BufWriter::new(file);
    let write = |w: &mut BufWriter<File>| -> std::io::Result<()> {
        writeln!(w, "x,y,z")?;
        for p in f.positions() {
            writeln!(w, "{},{},{}", p[0], p[1], p[2])?;
        }
        w.flush()
    };
    write(&mut w).with_context(|| format!("writing {}", out.display()))?;
    eprintln!(
        "{} fixed particles ({} lattice sites, {} on thin surfaces), depth {} m -> {}",
        f.fixed_site_count() + f.surface.len(),
        f.fixed_site_count(),
        f.surface.len(),
        f.depth,
        out.display()
    );
    Ok(())
}

/// The parts of a Scenario (API.md) that shape the geometry; the rest is ignored.
#[derive(Debug, serde::Deserialize)]
struct ScenarioGeometry {
    wind: WindIn,
    #[serde(default)]
    resolution: Option<ResolutionIn>,
    #[serde(default)]
    domain: Option<DomainSpec>,
}

#[derive(Debug, serde::Deserialize)]
struct WindIn {
    direction_deg: f64,
}

#[derive(Debug, Default, serde::Deserialize)]
struct ResolutionIn {
    #[serde(default)]
    particle_spacing_m: Option<f64>,
    #[serde(default)]
    target_particles: Option<u64>,
    #[serde(default)]
    levels: Option<u32>,
    #[serde(default)]
    refine_margin_m: Option<f64>,
}

fn resolution(r: &ResolutionIn) -> anyhow::Result<Resolution> {
    Ok(match (r.particle_spacing_m, r.target_particles) {
        (Some(_), Some(_)) => {
            bail!(
                "scenario resolution: give either particle_spacing_m or target_particles, not both"
            )
        }
        (Some(dx), None) => Resolution::SpacingM(dx),
        (None, Some(n)) => Resolution::TargetParticles(n),
        (None, None) => Resolution::TargetParticles(DEFAULT_TARGET_PARTICLES),
    })
}

fn domain(
    model: &Path,
    scenario: &Path,
    units: Units,
    depth: Option<f64>,
    bytes_per_particle: f64,
    ground_layers: usize,
) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(scenario)
        .with_context(|| format!("reading {}", scenario.display()))?;
    let sc: ScenarioGeometry = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a valid scenario", scenario.display()))?;
    let mesh = read_model(model, units)?;
    let r = sc.resolution.unwrap_or_default();
    let mut params = SetupParams {
        wind_direction_deg: sc.wind.direction_deg,
        domain: sc.domain.unwrap_or_default(),
        resolution: resolution(&r)?,
        ground_layers,
        depth_m: depth,
    };
    let spec = LevelSpec {
        levels: r.levels.unwrap_or(1),
        refine_margin_m: r.refine_margin_m,
    };
    if spec.levels == 1 && spec.refine_margin_m.is_none() {
        let report = domain_report(&mesh, &params, bytes_per_particle)?;
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    // Levels: the plan, and the uniform domain at the finest spacing as
    // the report (what the levels save against).
    let plan = level_plan(&mesh, &params, &spec)?;
    params.resolution = Resolution::SpacingM(plan.finest_spacing());
    let report = domain_report(&mesh, &params, bytes_per_particle)?;
    let mut out = serde_json::to_value(&report)?;
    out["resolution_levels"] = levels_report(&plan, &report);
    println!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}

/// The level plan beside the uniform domain at its finest spacing.
fn levels_report(plan: &LevelPlan, uniform: &DomainReport) -> serde_json::Value {
    let l = uniform.lattice;
    let uniform_sites = (l[0] * l[1]) as f64 * (l[2] + uniform.ground_layers) as f64;
    let total = plan.total_sites() as f64;
    let work = plan.work_per_finest_step();
    serde_json::json!({
        "levels": plan.levels,
        "sites": plan.total_sites(),
        "uniform_sites": uniform_sites,
        "fewer_sites": uniform_sites / total,
        "work_per_finest_step": work,
        "less_work_per_finest_step": uniform_sites / work,
        "solver": "not built yet: jobs with levels > 1 are refused (422 resolution.levels)",
    })
}

fn sample(kind: SampleKind, out: &Path, edge: f64, ascii: bool) -> anyhow::Result<()> {
    let mesh = match kind {
        SampleKind::Stadium => samples::stadium(),
        SampleKind::Cube => {
            if !(edge.is_finite() && edge > 0.0) {
                bail!("cube edge {edge} m must be finite and > 0");
            }
            samples::cube(edge)
        }
    };
    let file = File::create(out).with_context(|| format!("creating {}", out.display()))?;
    let w = BufWriter::new(file);
    let name = match kind {
        SampleKind::Stadium => "aerosph sample stadium",
        SampleKind::Cube => "aerosph sample cube",
    };
    if ascii {
        stl::write_ascii(w, &mesh, name)
    } else {
        stl::write_binary(w, &mesh)
    }
    .with_context(|| format!("writing {}", out.display()))?;
    eprintln!("{} triangles -> {}", mesh.len(), out.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Cli {
        #[command(subcommand)]
        command: Command,
    }

    fn run_args(args: &[&str]) -> anyhow::Result<()> {
        let cli = Cli::try_parse_from(std::iter::once("geometry").chain(args.iter().copied()))?;
        run(Args {
            command: cli.command,
        })
    }

    fn fixture(name: &str) -> String {
        format!("{}/../tests/fixtures/{name}", env!("CARGO_MANIFEST_DIR"))
    }

    #[test]
    fn fill_writes_the_fixed_particles_of_a_cube() {
        let dir = tempfile::tempdir().unwrap();
        let cube = dir.path().join("cube.stl");
        let csv = dir.path().join("fixed.csv");
        run_args(&[
            "sample",
            "cube",
            "--edge",
            "4",
            "--out",
            cube.to_str().unwrap(),
        ])
        .unwrap();
        run_args(&[
            "fill",
            cube.to_str().unwrap(),
            "--spacing",
            "0.5",
            "--depth",
            "10",
            "--out",
            csv.to_str().unwrap(),
        ])
        .unwrap();
        let text = std::fs::read_to_string(&csv).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("x,y,z"));
        let rows: Vec<Vec<f64>> = lines
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect();
        // 8 × 8 × 8 sites in a 4 m cube at 0.5 m, in the model frame
        // (the cube is centred on the z axis, standing on z = 0).
        assert_eq!(rows.len(), 512);
        for r in &rows {
            assert!(r[0].abs() < 2.0 && r[1].abs() < 2.0 && r[2] > 0.0 && r[2] < 4.0);
        }
    }

    #[test]
    fn stadium_sample_round_trips_through_info_stats() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("stadium.stl");
        run_args(&["sample", "stadium", "--out", out.to_str().unwrap()]).unwrap();
        let s = stats::analyze_path(&out, Units::M).unwrap();
        assert!(s.watertight);
        assert!(s.triangles > 20_000);
        run_args(&["info", out.to_str().unwrap()]).unwrap();
    }

    #[test]
    fn domain_levels_from_a_scenario_and_their_bad_input() {
        let dir = tempfile::tempdir().unwrap();
        let cube = dir.path().join("cube.stl");
        run_args(&[
            "sample",
            "cube",
            "--edge",
            "10",
            "--out",
            cube.to_str().unwrap(),
        ])
        .unwrap();
        let scenario = dir.path().join("s.json");
        let with = |resolution: &str| {
            std::fs::write(
                &scenario,
                format!(
                    r#"{{"wind":{{"speed_m_s":10.0,"direction_deg":270.0}},"resolution":{resolution}}}"#
                ),
            )
            .unwrap();
            run_args(&[
                "domain",
                cube.to_str().unwrap(),
                "--scenario",
                scenario.to_str().unwrap(),
            ])
        };
        with(r#"{"particle_spacing_m":1.0,"levels":3}"#).unwrap();
        with(r#"{"target_particles":200000,"levels":2,"refine_margin_m":4.0}"#).unwrap();
        for (bad, field) in [
            (
                r#"{"particle_spacing_m":1.0,"levels":6}"#,
                "resolution.levels",
            ),
            (
                r#"{"particle_spacing_m":1.0,"levels":3,"refine_margin_m":60.0}"#,
                "resolution.refine_margin_m",
            ),
            (
                r#"{"particle_spacing_m":8.0,"levels":5}"#,
                "resolution.levels",
            ),
        ] {
            let e = with(bad).unwrap_err().to_string();
            assert!(e.contains(field), "{bad}: {e}");
        }
    }

    #[test]
    fn domain_report_from_a_scenario() {
        let dir = tempfile::tempdir().unwrap();
        let scenario = dir.path().join("s.json");
        std::fs::write(
            &scenario,
            r#"{"model_id":"0190a0a0-0000-7000-8000-000000000000",
                "wind":{"speed_m_s":10.0,"direction_deg":225.0},
                "resolution":{"particle_spacing_m":0.25},
                "domain":{"upstream_m":2.0,"downstream_m":5.0,"lateral_m":2.0,"height_m":4.0},
                "duration_s":60.0}"#,
        )
        .unwrap();
        let model = fixture("cube-binary.stl");
        run_args(&["domain", &model, "--scenario", scenario.to_str().unwrap()]).unwrap();
        std::fs::write(
            &scenario,
            r#"{"wind":{"direction_deg":0},"resolution":{"particle_spacing_m":1,"target_particles":5}}"#,
        )
        .unwrap();
        let err =
            run_args(&["domain", &model, "--scenario", scenario.to_str().unwrap()]).unwrap_err();
        assert!(format!("{err:#}").contains("not both"));
        std::fs::write(&scenario, r#"{"wind":{}}"#).unwrap();
        let err =
            run_args(&["domain", &model, "--scenario", scenario.to_str().unwrap()]).unwrap_err();
        assert!(format!("{err:#}").contains("direction_deg"), "{err:#}");
    }

    #[test]
    fn bad_files_are_one_line_errors() {
        let dir = tempfile::tempdir().unwrap();
        let bad = dir.path().join("bad.stl");
        let mut bytes = std::fs::read(fixture("cube-binary.stl")).unwrap();
        bytes.truncate(300);
        std::fs::write(&bad, &bytes).unwrap();
        let csv = dir.path().join("x.csv");
        for args in [
            vec!["info", bad.to_str().unwrap()],
            vec![
                "fill",
                bad.to_str().unwrap(),
                "--spacing",
                "1",
                "--out",
                csv.to_str().unwrap(),
            ],
            vec!["info", "/nonexistent/model.stl"],
        ] {
            let err = run_args(&args).unwrap_err();
            let msg = format!("{err:#}");
            assert!(!msg.contains('\n'), "{msg}");
            assert!(msg.contains(".stl"), "{msg}");
        }
        let err = run_args(&["info", bad.to_str().unwrap()]).unwrap_err();
        assert!(format!("{err:#}").contains("byte 300"), "{err:#}");
    }
}
