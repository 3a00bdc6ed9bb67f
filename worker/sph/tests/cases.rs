//! Cheaper versions of the validation cases, each compared with its
//! analytic reference (never with stored output), at the CI size of the
//! validation table (`aerosph_sph::validation`, which says why a bar is
//! looser than the where it is; `aerosph-dev validate` reports the
//! same table).

use aerosph_sph::CpuBackend;
use aerosph_sph::cases::{self, CaseOptions};
use aerosph_sph::validation::{self, Size};

/// The case at its CI size on the CPU, every check of the table asserted.
fn run_at_ci_size(case: &str) -> cases::CaseOutput {
    let run = validation::run_of(case).unwrap();
    let out = cases::run(case, &run.options(Size::Ci), &mut CpuBackend::new()).unwrap();
    for c in validation::checks_of(case) {
        let v = out.metrics.get(c.metric).and_then(|v| v.as_f64());
        assert!(
            c.ci.holds(v),
            "{case}: {} = {v:?}, bar {} ({})",
            c.metric,
            c.ci.describe(),
            c.reference
        );
    }
    out
}

#[test]
fn sod_shock_tube_matches_exact_riemann_solution() {
    // L1 of ρ, vx and p against the exact solution; total energy is
    // conserved by the compatible energy equation (only the frozen end
    // buffers break it, and no wave reaches them).
    let out = run_at_ci_size("sod");
    assert_eq!(out.profile.columns, ["x", "rho", "vx", "p", "u"]);
}

#[test]
fn couette_start_up_matches_series_solution() {
    // 20 particles across (default 40) already meets the 2 % bar.
    let out = run_at_ci_size("couette");
    let nu_t = out.params["viscous_time"].as_f64().unwrap();
    assert!(nu_t >= 0.05);
}

#[test]
fn hydrostatic_atmosphere_stays_at_rest() {
    // 16 levels of 62.5 m over 1 km (default 50), full 60 s: the issue's
    // own bars (0.05 m/s, 0.5 %) apply unchanged.
    let out = run_at_ci_size("hydrostatic");
    // The profile carries the ~7 % density fall over 1 km of the analytic
    // atmosphere (lapse 6.5 K/km): ρ(1 km)/ρ(0) = 0.9075.
    let rows = &out.profile.rows;
    let ratio = rows.last().unwrap()[1] / rows[0][1];
    let atm = cases::hydrostatic::atmosphere();
    let exact = atm.density(rows.last().unwrap()[0]) / atm.density(rows[0][0]);
    assert!((ratio - exact).abs() < 1e-3, "{ratio} vs {exact}");
}

#[test]
fn orifice_flow_is_choked_and_below_the_isentropic_limit() {
    // 10 spacings per vessel side: the physics bound (no more than the
    // isentropic choked flow, within 10 % numerical error), a substantial
    // fraction of it flowing, and the flow into vacuum supersonic.
    run_at_ci_size("orifice");
}

#[test]
fn build_gives_each_cases_starting_simulation() {
    // The smallest accepted size of each case; the tunnel cases carry their
    // inflow book (BC's inserts), the closed ones none.
    for (name, res, tunnel) in [
        ("sod", 40, false),
        ("couette", 8, false),
        ("hydrostatic", 8, false),
        ("orifice", 8, false),
        ("uniform-wind", 6, true),
        ("cube", 3, true),
    ] {
        let opts = CaseOptions {
            resolution: Some(res),
            t_end: None,
        };
        let sim = cases::build(name, &opts).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(sim.state.validate().is_ok(), "{name}");
        assert_eq!(sim.inflow.is_some(), tunnel, "{name}");
        assert_eq!(sim.time, 0.0);
        let prepared = cases::prepare(name, &opts).unwrap();
        assert_eq!(prepared.resolution(), res);
        assert_eq!(
            prepared.sim().state,
            sim.state,
            "{name}: two construction paths"
        );
    }
    assert!(cases::build("nope", &CaseOptions::default()).is_err());
    let too_coarse = CaseOptions {
        resolution: Some(2),
        t_end: None,
    };
    assert!(cases::build("orifice", &too_coarse).is_err());
}
