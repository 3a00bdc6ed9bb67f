//! Cheaper versions of the validation cases, each compared with its
//! analytic reference (never with stored output). Each bound says why it is
//! looser than the bar where it is.

use aerosph_sph::CpuBackend;
use aerosph_sph::cases::{self, CaseOptions};

fn metric(out: &cases::CaseOutput, name: &str) -> f64 {
    out.metrics
        .get(name)
        .and_then(|v| v.as_f64())
        .unwrap_or_else(|| panic!("metric {name} missing in {:?}", out.metrics))
}

#[test]
fn sod_shock_tube_matches_exact_riemann_solution() {
    // 100 particles per unit length instead of the default 200: the L1
    // errors fall as resolution^-0.9 between 100 and 200
    // (bench/results/cpu-sod-convergence.md), so the bars (0.01,
    // 0.03, 0.01) at 200 become twice as wide at 100.
    let opts = CaseOptions {
        resolution: Some(100),
        t_end: Some(0.2),
    };
    let out = cases::run("sod", &opts, &mut CpuBackend::new()).unwrap();
    let (r, v, p) = (
        metric(&out, "l1_rho"),
        metric(&out, "l1_vx"),
        metric(&out, "l1_p"),
    );
    assert!(r <= 0.02, "L1 rho {r}");
    assert!(v <= 0.06, "L1 vx {v}");
    assert!(p <= 0.02, "L1 p {p}");
    // Total energy is conserved by the compatible energy equation (only
    // the frozen end buffers break it, and no wave reaches them).
    assert!(metric(&out, "energy_drift_rel").abs() < 1e-3);
    assert_eq!(out.profile.columns, ["x", "rho", "vx", "p", "u"]);
}

#[test]
fn couette_start_up_matches_series_solution() {
    // 20 particles across (default 40) already meets the 2 % bar.
    let opts = CaseOptions {
        resolution: Some(20),
        t_end: Some(0.5),
    };
    let out = cases::run("couette", &opts, &mut CpuBackend::new()).unwrap();
    let err = metric(&out, "max_error_over_u0");
    assert!(err <= 0.02, "max |u - exact| / U0 = {err}");
    let nu_t = out.params["viscous_time"].as_f64().unwrap();
    assert!(nu_t >= 0.05);
}

#[test]
fn hydrostatic_atmosphere_stays_at_rest() {
    // 16 levels of 62.5 m over 1 km (default 50), full 60 s: the issue's
    // own bars (0.05 m/s, 0.5 %) apply unchanged.
    let opts = CaseOptions {
        resolution: Some(16),
        t_end: Some(60.0),
    };
    let out = cases::run("hydrostatic", &opts, &mut CpuBackend::new()).unwrap();
    let v = metric(&out, "max_speed_m_s");
    let d = metric(&out, "max_density_error_rel");
    assert!(v <= 0.05, "max speed {v} m/s");
    assert!(d <= 0.005, "density error {d}");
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
    // 10 spacings per vessel side: the hole is 4 spacings across, so the
    // walls' kernel reach closes much of it; we check the physics bound
    // (no more than the isentropic choked flow, within 10 % numerical
    // error) and that a substantial fraction of it flows.
    let opts = CaseOptions {
        resolution: Some(10),
        t_end: Some(2.0e-3),
    };
    let out = cases::run("orifice", &opts, &mut CpuBackend::new()).unwrap();
    let cd = metric(&out, "discharge_coefficient");
    assert!(cd > 0.2 && cd < 1.1, "C_d {cd}");
    assert!(
        metric(&out, "max_mach") > 1.0,
        "flow into vacuum must go supersonic"
    );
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
