//! The validation table: each case's metrics with their reference and bar,
//! at two sizes. The CI size is what the case tests run on the CPU (bars
//! widened only where a measured convergence rate says by how much); the
//! GPU size is the issues' resolution with the issues' bars. The case tests
//! read their bars from here and `aerosph-dev validate` runs the table and
//! writes `bench/results/validation.md`, so the report and CI cannot drift.

use crate::cases::{CaseOptions, cube, uniform_wind};

/// Which column of the table a run uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Size {
    /// The case tests' sizes (CPU, minutes on 2 cores).
    Ci,
    /// The issues' sizes (meant for the GPU).
    Gpu,
}

impl Size {
    pub fn as_str(self) -> &'static str {
        match self {
            Size::Ci => "CI",
            Size::Gpu => "GPU",
        }
    }
}

/// One case at its two sizes.
#[derive(Debug, Clone, Copy)]
pub struct Run {
    pub case: &'static str,
    pub ci: CaseOptions,
    pub gpu: CaseOptions,
}

impl Run {
    pub fn options(&self, size: Size) -> CaseOptions {
        match size {
            Size::Ci => self.ci,
            Size::Gpu => self.gpu,
        }
    }
}

/// What a metric's value must satisfy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Bar {
    /// |value| ≤ bound.
    AtMost(f64),
    /// lo < value < hi.
    Between(f64, f64),
    /// |value − target| ≤ rel · |target|.
    Near { target: f64, rel: f64 },
    /// Reported only: this size cannot resolve what the metric measures
    /// (the reason is the check's `note`).
    Report,
}

impl Bar {
    /// Whether `value` meets the bar (`None`, a metric the run could not
    /// give, meets only `Report`).
    pub fn holds(&self, value: Option<f64>) -> bool {
        match (*self, value) {
            (Bar::Report, _) => true,
            (_, None) => false,
            (Bar::AtMost(b), Some(v)) => v.abs() <= b,
            (Bar::Between(lo, hi), Some(v)) => v > lo && v < hi,
            (Bar::Near { target, rel }, Some(v)) => (v - target).abs() <= rel * target.abs(),
        }
    }

    pub fn describe(&self) -> String {
        match *self {
            Bar::AtMost(b) => format!("≤ {b}"),
            Bar::Between(lo, hi) => format!("{lo} < · < {hi}"),
            Bar::Near { target, rel } => format!("{target} ± {:.0} %", 100.0 * rel),
            Bar::Report => "reported".into(),
        }
    }
}

/// One metric of one case.
#[derive(Debug, Clone, Copy)]
pub struct Check {
    pub case: &'static str,
    pub metric: &'static str,
    /// What the value is compared with, and where that comes from.
    pub reference: &'static str,
    pub ci: Bar,
    pub gpu: Bar,
    /// Why the CI bar differs from the GPU bar, where it does.
    pub note: &'static str,
}

impl Check {
    pub fn bar(&self, size: Size) -> Bar {
        match size {
            Size::Ci => self.ci,
            Size::Gpu => self.gpu,
        }
    }
}

const fn at(resolution: u32, t_end: f64) -> CaseOptions {
    CaseOptions {
        resolution: Some(resolution),
        t_end: Some(t_end),
    }
}

const fn at_default_time(resolution: u32) -> CaseOptions {
    CaseOptions {
        resolution: Some(resolution),
        t_end: None,
    }
}

/// The cases and their sizes (the resolution is each case's own unit:
/// particles per unit length, across the channel, levels, per vessel side,
/// cells across the tunnel, spacings per cube edge).
pub const RUNS: &[Run] = &[
    Run {
        case: "sod",
        ci: at(100, 0.2),
        gpu: at(200, 0.2),
    },
    Run {
        case: "couette",
        ci: at(20, 0.5),
        gpu: at_default_time(40),
    },
    Run {
        case: "hydrostatic",
        ci: at(16, 60.0),
        gpu: at(50, 60.0),
    },
    Run {
        case: "orifice",
        ci: at(10, 2.0e-3),
        gpu: at_default_time(28),
    },
    Run {
        case: "uniform-wind",
        ci: at_default_time(6),
        gpu: at_default_time(16),
    },
    Run {
        case: "cube",
        ci: at_default_time(3),
        gpu: at_default_time(20),
    },
];

const SOD_NOTE: &str = "CI at 100 per unit length: L1 falls as N^-0.9 from 100 to 200 \
     (bench/results/cpu-sod-convergence.md), so the bars at 200 double";

/// Every check, grouped by case in [`RUNS`]' order.
pub const CHECKS: &[Check] = &[
    Check {
        case: "sod",
        metric: "l1_rho",
        reference: "exact Riemann solution (Toro), t = 0.2",
        ci: Bar::AtMost(0.02),
        gpu: Bar::AtMost(0.01),
        note: SOD_NOTE,
    },
    Check {
        case: "sod",
        metric: "l1_vx",
        reference: "exact Riemann solution (Toro), t = 0.2",
        ci: Bar::AtMost(0.06),
        gpu: Bar::AtMost(0.03),
        note: SOD_NOTE,
    },
    Check {
        case: "sod",
        metric: "l1_p",
        reference: "exact Riemann solution (Toro), t = 0.2",
        ci: Bar::AtMost(0.02),
        gpu: Bar::AtMost(0.01),
        note: SOD_NOTE,
    },
    Check {
        case: "sod",
        metric: "energy_drift_rel",
        reference: "total energy conserved (no wave reaches the frozen ends)",
        ci: Bar::AtMost(1e-3),
        gpu: Bar::AtMost(1e-3),
        note: "",
    },
    Check {
        case: "couette",
        metric: "max_error_over_u0",
        reference: "start-up Couette series solution",
        ci: Bar::AtMost(0.02),
        gpu: Bar::AtMost(0.02),
        note: "",
    },
    Check {
        case: "hydrostatic",
        metric: "max_speed_m_s",
        reference: "air at rest (ISA lapse 6.5 K/km), 60 s",
        ci: Bar::AtMost(0.05),
        gpu: Bar::AtMost(0.05),
        note: "",
    },
    Check {
        case: "hydrostatic",
        metric: "max_density_error_rel",
        reference: "analytic hydrostatic density profile",
        ci: Bar::AtMost(0.005),
        gpu: Bar::AtMost(0.005),
        note: "",
    },
    Check {
        case: "orifice",
        metric: "discharge_coefficient",
        reference: "isentropic choked mass flow (C_d ≤ 1)",
        ci: Bar::Between(0.2, 1.1),
        gpu: Bar::Between(0.5, 1.0),
        note: "CI at 10 spacings a side: the hole is 4 spacings across and the walls' \
               kernel reach closes much of it",
    },
    Check {
        case: "orifice",
        metric: "max_mach",
        reference: "flow into vacuum goes supersonic",
        ci: Bar::Between(1.0, f64::INFINITY),
        gpu: Bar::Between(1.0, f64::INFINITY),
        note: "",
    },
    Check {
        case: "uniform-wind",
        metric: "rms_dev_max_over_u",
        reference: "the inflow state (exact), 3 flow-throughs",
        ci: Bar::AtMost(0.05),
        gpu: Bar::AtMost(0.05),
        note: "",
    },
    Check {
        case: "uniform-wind",
        metric: "mean_u_m_s",
        reference: "the inflow speed U",
        ci: Bar::Near {
            target: uniform_wind::SPEED_M_S,
            rel: 0.01,
        },
        gpu: Bar::Near {
            target: uniform_wind::SPEED_M_S,
            rel: 0.01,
        },
        note: "",
    },
    Check {
        case: "uniform-wind",
        metric: "mass_drift_max_rel",
        reference: "mass conserved apart from the in/outflow",
        ci: Bar::AtMost(0.01),
        gpu: Bar::AtMost(0.01),
        note: "",
    },
    Check {
        case: "uniform-wind",
        metric: "total_count_range",
        reference: "particle count constant (BC recycles the dead)",
        ci: Bar::AtMost(0.0),
        gpu: Bar::AtMost(0.0),
        note: "",
    },
    Check {
        case: "uniform-wind",
        metric: "inflow_starved_rows",
        reference: "BC never short of dead particles",
        ci: Bar::AtMost(0.0),
        gpu: Bar::AtMost(0.0),
        note: "",
    },
    Check {
        case: "cube",
        metric: "recirculation_length_over_h",
        reference: "X_R/H = 1.61, Martinuzzi & Tropea 1993 (Re_H = 4e4)",
        ci: Bar::Report,
        gpu: Bar::Near {
            target: cube::REFERENCE_XR_OVER_H,
            rel: 0.15,
        },
        note: "CI at 3 spacings per edge: too coarse for a backflow bubble (the SPH \
               viscosities dominate); the issue's bar applies at ≥ 20",
    },
    Check {
        case: "cube",
        metric: "front_separation_over_h",
        reference: "X_F/H = 1.04, Martinuzzi & Tropea 1993 (Re_H = 4e4)",
        ci: Bar::Report,
        gpu: Bar::Report,
        note: "the issue asks it reported; no bar",
    },
    Check {
        case: "cube",
        metric: "max_mach",
        reference: "low-Mach flow (free stream Ma 0.03)",
        ci: Bar::AtMost(0.1),
        gpu: Bar::AtMost(0.1),
        note: "",
    },
    Check {
        case: "cube",
        metric: "inflow_starved_rows",
        reference: "BC never short of dead particles",
        ci: Bar::AtMost(0.0),
        gpu: Bar::AtMost(0.0),
        note: "",
    },
];

/// The run of `case`, if it is in the table.
pub fn run_of(case: &str) -> Option<&'static Run> {
    RUNS.iter().find(|r| r.case == case)
}

/// The checks of `case`.
pub fn checks_of(case: &str) -> impl Iterator<Item = &'static Check> + '_ {
    CHECKS.iter().filter(move |c| c.case == case)
}

/// The bar of (`case`, `metric`) at `size`; panics on a pair not in the
/// table (a test's typo, not input).
pub fn bar(case: &str, metric: &str, size: Size) -> Bar {
    checks_of(case)
        .find(|c| c.metric == metric)
        .unwrap_or_else(|| panic!("no validation check {case}/{metric}"))
        .bar(size)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_case_has_a_run_and_every_check_a_case() {
        for name in crate::cases::NAMES {
            assert!(run_of(name).is_some(), "{name} has no run");
            assert!(checks_of(name).count() > 0, "{name} has no checks");
        }
        for c in CHECKS {
            assert!(run_of(c.case).is_some(), "{}/{}", c.case, c.metric);
            if c.ci != c.gpu {
                assert!(!c.note.is_empty(), "{}/{} says why", c.case, c.metric);
            }
        }
    }

    #[test]
    fn bars_judge_values() {
        assert!(Bar::AtMost(0.01).holds(Some(-0.01)));
        assert!(!Bar::AtMost(0.01).holds(Some(0.0101)));
        assert!(!Bar::AtMost(0.01).holds(None));
        assert!(Bar::Between(1.0, f64::INFINITY).holds(Some(1.3)));
        assert!(!Bar::Between(1.0, 2.0).holds(Some(1.0)));
        let near = Bar::Near {
            target: 1.61,
            rel: 0.15,
        };
        assert!(near.holds(Some(1.4)) && !near.holds(Some(1.3)));
        assert!(Bar::Report.holds(None));
        assert_eq!(near.describe(), "1.61 ± 15 %");
    }
}
