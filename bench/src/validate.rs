//! `aerosph-dev validate [--backend cpu] [--gpu-size] [--out FILE]`: runs
//! every case of the validation table (`aerosph_sph::validation`) at its CI
//! size, or with `--gpu-size` at the issues' size, and writes its section
//! of `bench/results/validation.md`: case, backend, resolution, metric,
//! reference, bar, result. The other sections of the file are kept, so the
//! CPU table from a development machine and the GPU table from an H100 live
//! side by side. Exits non-zero when a bar is missed.

use std::path::{Path, PathBuf};

use aerosph_sph::cases::{self, CaseOutput};
use aerosph_sph::validation::{self, Bar, Check, Size};
use anyhow::{Context, bail};

use aerosph_runner::device::backend_by_name;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The backend to run on (cpu, cuda).
    #[arg(long, default_value = "cpu")]
    pub backend: String,
    /// Run at the issues' (GPU) sizes instead of the CI sizes.
    #[arg(long)]
    pub gpu_size: bool,
    /// Only these cases (comma-separated; default: all).
    #[arg(long, value_delimiter = ',')]
    pub case: Vec<String>,
    /// The report to write (its section for this backend and size).
    #[arg(long, default_value = "bench/results/validation.md")]
    pub out: PathBuf,
    /// The command line to record in the report (default: this one).
    #[arg(long)]
    pub command: Option<String>,
}

/// One judged metric.
#[derive(Debug, Clone)]
pub struct Row {
    pub check: &'static Check,
    pub resolution: u32,
    pub value: Option<f64>,
    pub bar: Bar,
    pub pass: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let size = if args.gpu_size { Size::Gpu } else { Size::Ci };
    let names = case_names(&args.case)?;
    let mut backend =
        backend_by_name(&args.backend, &Default::default()).context("opening the backend")?;
    let mut rows = Vec::new();
    for name in &names {
        println!("{name} at the {} size on {}", size.as_str(), args.backend);
        rows.extend(run_case(name, size, backend.as_mut())?);
    }
    let device = backend.name().to_string();
    let command = args
        .command
        .unwrap_or_else(|| std::env::args().collect::<Vec<_>>().join(" "));
    let title = section_title(&device, size, subset(&names));
    let section = section(&title, &device, size, &command, &rows);
    write_section(&args.out, &title, &section)?;
    println!("{}", section);
    let failed: Vec<String> = rows
        .iter()
        .filter(|r| !r.pass)
        .map(|r| format!("{}/{}", r.check.case, r.check.metric))
        .collect();
    if !failed.is_empty() {
        bail!("bars missed: {}", failed.join(", "));
    }
    Ok(())
}

fn case_names(wanted: &[String]) -> anyhow::Result<Vec<&'static str>> {
    if wanted.is_empty() {
        return Ok(validation::RUNS.iter().map(|r| r.case).collect());
    }
    wanted
        .iter()
        .map(|w| {
            validation::run_of(w)
                .map(|r| r.case)
                .with_context(|| format!("unknown case {w:?} (cases: {:?})", cases::NAMES))
        })
        .collect()
}

/// Runs `name` at `size` on `backend` and judges its checks.
pub fn run_case(
    name: &str,
    size: Size,
    backend: &mut dyn aerosph_sph::Backend,
) -> anyhow::Result<Vec<Row>> {
    let run = validation::run_of(name).with_context(|| format!("no validation run {name}"))?;
    let prepared = cases::prepare(name, &run.options(size))
        .with_context(|| format!("building case {name}"))?;
    let resolution = prepared.resolution();
    let out = prepared
        .run(backend)
        .with_context(|| format!("case {name} on {}", backend.name()))?;
    Ok(judge(name, size, resolution, &out))
}

fn judge(name: &str, size: Size, resolution: u32, out: &CaseOutput) -> Vec<Row> {
    validation::checks_of(name)
        .map(|check| {
            let value = out.metrics.get(check.metric).and_then(|v| v.as_f64());
            let bar = check.bar(size);
            Row {
                check,
                resolution,
                value,
                bar,
                pass: bar.holds(value),
            }
        })
        .collect()
}

/// The cases of a run that is not the whole table (its section is its
/// own, so a run of one case leaves the others' rows alone).
fn subset<'a>(names: &'a [&'static str]) -> Option<&'a [&'static str]> {
    (names.len() < validation::RUNS.len()).then_some(names)
}

pub fn section_title(device: &str, size: Size, cases: Option<&[&str]>) -> String {
    let mut t = format!("## {device}, {} size", size.as_str());
    if let Some(c) = cases {
        t.push_str(&format!(": {}", c.join(", ")));
    }
    t
}

/// The section's markdown: title, provenance, the table, the notes.
pub fn section(title: &str, device: &str, size: Size, command: &str, rows: &[Row]) -> String {
    let date = time::OffsetDateTime::now_utc().date();
    let mut s = format!(
        "{title}\n\nDate {date}; command `{command}`; machine: {}.\n\n\
         | case | backend | resolution | metric | reference | bar | result | |\n\
         |---|---|---|---|---|---|---|---|\n",
        machine(device)
    );
    for r in rows {
        let value = r.value.map_or("—".into(), |v| format!("{v:.4e}"));
        let verdict = match (r.bar, r.pass) {
            (Bar::Report, _) => "reported",
            (_, true) => "pass",
            (_, false) => "FAIL",
        };
        s.push_str(&format!(
            "| {} | {device} | {} | {} | {} | {} | {value} | {verdict} |\n",
            r.check.case,
            r.resolution,
            r.check.metric,
            r.check.reference,
            r.bar.describe()
        ));
    }
    let mut notes: Vec<&str> = rows
        .iter()
        .filter(|r| size == Size::Ci && !r.check.note.is_empty())
        .map(|r| r.check.note)
        .collect();
    notes.dedup();
    for n in notes {
        s.push_str(&format!("\n- {n}"));
    }
    s.push('\n');
    s
}

/// The cores, and the card where the run was on one.
fn machine(device: &str) -> String {
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let card = (device == "cuda")
        .then(aerosph_cuda::probe)
        .and_then(Result::ok);
    match card {
        Some(card) => format!("{card}, {cores} cores"),
        None => format!("{cores} cores"),
    }
}

/// Replaces the section titled `title` in the report at `path` (from its
/// title to the next `## `), or appends it; creates the file with its
/// heading when missing.
pub fn write_section(path: &Path, title: &str, section: &str) -> anyhow::Result<()> {
    let old = match std::fs::read_to_string(path) {
        Ok(s) => s,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => HEADING.to_string(),
        Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
    };
    let new = replace_section(&old, title, section);
    std::fs::write(path, new).with_context(|| format!("writing {}", path.display()))
}

const HEADING: &str = "# Validation report\n\n\
    Written by `aerosph-dev validate` (bench/src/validate.rs) from the table in \
    worker/sph/src/validation.rs, which the case tests also assert in CI. \
    Each section is one backend at one size; rerun the command to refresh it.\n";

fn replace_section(old: &str, title: &str, section: &str) -> String {
    let Some(start) = old.find(&format!("{title}\n")) else {
        return format!(
            "{}\n{section}",
            old.trim_end_matches('\n').to_string() + "\n"
        );
    };
    let rest = &old[start + title.len()..];
    let end = rest
        .find("\n## ")
        .map_or(old.len(), |i| start + title.len() + i + 1);
    format!("{}{section}{}", &old[..start], &old[end..])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_section_replaces_its_old_self_and_keeps_the_others() {
        let old = format!("{HEADING}\n## cuda, GPU size\n\ngpu table\n\n## cpu, CI size\n\nold\n");
        let new = replace_section(&old, "## cpu, CI size", "## cpu, CI size\n\nnew\n");
        assert!(new.contains("gpu table") && new.contains("new") && !new.contains("old"));
        let again = replace_section(&new, "## cuda, GPU size", "## cuda, GPU size\n\ng2\n");
        assert!(again.contains("g2") && again.contains("new") && !again.contains("gpu table"));
        let added = replace_section(HEADING, "## cpu, CI size", "## cpu, CI size\n\nx\n");
        assert!(added.starts_with(HEADING.trim_end()) && added.ends_with("x\n"));
    }

    #[test]
    fn the_hydrostatic_case_runs_and_is_judged_against_its_bars() {
        let mut cpu = aerosph_sph::CpuBackend::new();
        let rows = run_case("hydrostatic", Size::Ci, &mut cpu).unwrap();
        assert_eq!(rows.len(), 2);
        assert!(rows.iter().all(|r| r.pass && r.value.is_some()), "{rows:?}");
        let title = section_title("cpu", Size::Ci, Some(&["hydrostatic"]));
        assert_eq!(title, "## cpu, CI size: hydrostatic");
        let md = section(&title, "cpu", Size::Ci, "aerosph-dev validate", &rows);
        let line = md.lines().find(|l| l.contains("max_speed_m_s")).unwrap();
        assert!(line.starts_with("| hydrostatic | cpu | 16 |") && line.ends_with("| pass |"));
        // A value past its bar reads FAIL.
        let mut bad = rows[0].clone();
        bad.value = Some(1.0);
        bad.pass = bad.bar.holds(bad.value);
        assert!(section(&title, "cpu", Size::Ci, "x", &[bad]).contains("| FAIL |"));
    }
}
