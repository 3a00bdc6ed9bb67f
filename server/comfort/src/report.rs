//! The study's report: one row per probe (the common cell holding the
//! point) and per named area (its **worst** judged cell, the one of the
//! highest comfort class, then the highest V5/P(>5): an area meets a
//! criterion only where every point of it does), as `report.json` and
//! `report.csv`.

use crate::aggregate::{Aggregate, CellResult};
use crate::error::InputError;
use serde::Serialize;

/// A point to report, model frame plan coordinates, m.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportProbe {
    pub name: String,
    pub xy_m: [f64; 2],
}

/// A plan box to report, model frame, m.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportArea {
    pub name: String,
    pub min_m: [f64; 2],
    pub max_m: [f64; 2],
}

/// The most probes a report holds (each is one cell).
pub const MAX_PROBES: usize = 1000;
/// The most areas (each visits the cells of its box).
pub const MAX_AREAS: usize = 100;

/// One row of the report. Values are `None` where no judged cell is there.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReportRow {
    pub name: String,
    /// "probe" or "area".
    pub kind: &'static str,
    /// Judged cells the row covers (1 or 0 for a probe).
    pub cells: usize,
    pub v5_m_s: Option<f64>,
    pub p_exceed_5: Option<f64>,
    pub p_exceed_15: Option<f64>,
    pub p_exceed_20: Option<f64>,
    /// Comfort class index (−1 where not judged) and label.
    pub class: i32,
    pub class_label: String,
    pub safety: i32,
    pub safety_label: String,
    /// The direction (degrees) contributing most to exceeding the class
    /// speed: V5 for Lawson, 5 m/s for NEN 8100.
    pub worst_direction_deg: Option<f64>,
}

/// The whole report (`report.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    pub title: String,
    pub criteria: &'static str,
    pub criteria_name: &'static str,
    pub classes: Vec<ClassEntry>,
    pub safety_classes: Vec<ClassEntry>,
    /// Cells judged, per comfort class, and not judged.
    pub cells_per_class: Vec<usize>,
    pub cells_not_judged: usize,
    pub cell_m: f64,
    pub rows: Vec<ReportRow>,
    pub warnings: Vec<String>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClassEntry {
    pub label: &'static str,
    pub range: &'static str,
}

/// Checks the probes and areas (count, finite, areas min < max).
pub fn validate_items(probes: &[ReportProbe], areas: &[ReportArea]) -> Result<(), Vec<InputError>> {
    let mut errors = Vec::new();
    if probes.len() > MAX_PROBES {
        errors.push(InputError::new(
            "probes",
            format!("at most {MAX_PROBES} probes"),
        ));
    }
    if areas.len() > MAX_AREAS {
        errors.push(InputError::new(
            "areas",
            format!("at most {MAX_AREAS} areas"),
        ));
    }
    for (i, p) in probes.iter().enumerate() {
        if !p.xy_m.iter().all(|v| v.is_finite()) {
            errors.push(InputError::new(
                format!("probes[{i}].xy_m"),
                "must be finite",
            ));
        }
    }
    for (i, a) in areas.iter().enumerate() {
        let ok = (0..2)
            .all(|k| a.min_m[k].is_finite() && a.max_m[k].is_finite() && a.min_m[k] < a.max_m[k]);
        if !ok {
            errors.push(InputError::new(
                format!("areas[{i}]"),
                "min_m must be finite and below max_m",
            ));
        }
    }
    if errors.is_empty() {
        Ok(())
    } else {
        Err(errors)
    }
}

/// The report of an aggregation.
pub fn build(
    title: &str,
    agg: &Aggregate,
    probes: &[ReportProbe],
    areas: &[ReportArea],
    warnings: &[String],
) -> Report {
    let s = agg.scheme;
    let entries = |c: &[crate::criteria::Category]| {
        c.iter()
            .map(|c| ClassEntry {
                label: c.label,
                range: c.range,
            })
            .collect()
    };
    let mut per_class = vec![0; s.comfort.len()];
    for c in agg.cells.iter().filter(|c| c.judged()) {
        per_class[c.class as usize] += 1;
    }
    let probe_rows = probes.iter().map(|p| {
        let cell = agg
            .grid
            .cell_at(p.xy_m)
            .map(|i| agg.cells[i])
            .filter(CellResult::judged);
        row(agg, &p.name, "probe", cell, usize::from(cell.is_some()))
    });
    let area_rows = areas.iter().map(|a| {
        let inside: Vec<CellResult> = agg
            .grid
            .cells_in_box(a.min_m, a.max_m)
            .map(|i| agg.cells[i])
            .filter(CellResult::judged)
            .collect();
        let worst = inside.iter().copied().max_by(|x, y| {
            severity(x)
                .partial_cmp(&severity(y))
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        row(agg, &a.name, "area", worst, inside.len())
    });
    Report {
        title: title.to_string(),
        criteria: s.criteria.as_str(),
        criteria_name: s.name,
        classes: entries(s.comfort),
        safety_classes: entries(s.safety),
        cells_not_judged: agg.cells.iter().filter(|c| !c.judged()).count(),
        cells_per_class: per_class,
        cell_m: agg.grid.cell_m,
        rows: probe_rows.chain(area_rows).collect(),
        warnings: warnings.to_vec(),
    }
}

/// How bad a cell is: class, then safety, then V5 (or P(>5) for NEN).
fn severity(c: &CellResult) -> (i32, i32, f64, f64) {
    (c.class, c.safety, c.v5_m_s, c.p_exceed_5)
}

fn row(
    agg: &Aggregate,
    name: &str,
    kind: &'static str,
    cell: Option<CellResult>,
    cells: usize,
) -> ReportRow {
    let c = cell.unwrap_or(CellResult::NOT_JUDGED);
    let label = |cats: &[crate::criteria::Category], k: i32| {
        usize::try_from(k)
            .ok()
            .and_then(|k| cats.get(k))
            .map_or("not judged", |c| c.label)
            .to_string()
    };
    let finite = |v: f64| v.is_finite().then_some(v);
    ReportRow {
        name: name.to_string(),
        kind,
        cells,
        v5_m_s: finite(c.v5_m_s),
        p_exceed_5: finite(c.p_exceed_5),
        p_exceed_15: finite(c.p_exceed_15),
        p_exceed_20: finite(c.p_exceed_20),
        class: c.class,
        class_label: label(agg.scheme.comfort, c.class),
        safety: c.safety,
        safety_label: label(agg.scheme.safety, c.safety),
        worst_direction_deg: c.worst_direction.map(|d| agg.directions[d].direction_deg),
    }
}

/// `report.csv`: a header and one line per row; empty fields where not judged.
pub fn to_csv(report: &Report) -> String {
    let mut out = String::from(
        "name,kind,cells,v5_m_s,p_exceed_5,p_exceed_15,p_exceed_20,class,class_label,safety,safety_label,worst_direction_deg\n",
    );
    let num = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v}"));
    for r in &report.rows {
        let fields = [
            csv_text(&r.name),
            r.kind.to_string(),
            r.cells.to_string(),
            num(r.v5_m_s),
            num(r.p_exceed_5),
            num(r.p_exceed_15),
            num(r.p_exceed_20),
            r.class.to_string(),
            csv_text(&r.class_label),
            r.safety.to_string(),
            csv_text(&r.safety_label),
            num(r.worst_direction_deg),
        ];
        out.push_str(&fields.join(","));
        out.push('\n');
    }
    out
}

/// A CSV field, quoted where it holds a comma, quote or line break.
fn csv_text(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}
