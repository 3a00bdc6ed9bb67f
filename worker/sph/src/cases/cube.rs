//! A surface-mounted cube in the job tunnel: the cube from
//! `aerosph_geometry::samples::cube`, laid out by `layout::build` and run
//! by `tunnel::build` exactly as a job would be. Real air with gravity,
//! uniform 10 m/s inflow, no-slip ground and cube, free-slip sides and top.
//!
//! Size: edge H = 5 m; domain 3H upstream, 5H downstream, 2H each side,
//! 2.5H high (smaller than COST 732 to keep the default run short; the
//! blockage is 8 %; whole multiples of H keep the lattice aligned with
//! the cube's faces at any spacings per edge). Resolution: spacings per
//! edge (default 4, dx = 1.25 m; 5 takes ~280 CPU-s, over the 2-minute
//! budget on two cores).
//! Default t_end = 10 H/U = 5 s; u is averaged over snapshots of the
//! second half of the run.
//!
//! Recirculation length: on the centre plane (|y| < dx) in the first gas
//! layer above the ground (z < dx), the time-averaged u(x) behind the
//! rear face; X_R is where it first changes from backflow to forward flow
//! (linear interpolation between bins one spacing long), measured from
//! the rear face. Martinuzzi & Tropea (1993): X_R/H ≈ 1.61 at Re ≈ 4e4.
//! Front separation: the same floor average ahead of the front face, X_F
//! where its backflow (the horseshoe vortex) gives way to the approaching
//! flow, measured from the front face; the paper's X_F/H ≈ 1.04.
//! Where no backflow forms (so far at 3–5 spacings per edge: the floor
//! velocity behind the cube falls to ~0.02 U but stays positive), X_R is
//! null and `half_recovery_length_over_h` (where the floor u is back to
//! U/2) tracks the wake length instead.
//! At 4–5 spacings per edge the effective Reynolds number is set by the
//! artificial and SPS viscosity, not by air's ν, so this is a plausibility
//! check of the separated flow, not a validation.

use serde_json::{Map, json};

use super::{CaseOptions, CaseOutput, Profile};
use crate::backend::Backend;
use crate::diagnostics::StepDiagnostics;
use crate::error::SolverError;
use crate::observer::{Control, Observer, Snapshot};
use crate::sim::Simulation;
use crate::state::GAS;
use crate::tunnel::{self, GroundWall, TunnelInfo, WindCaseParams, WindProfile};
use aerosph_geometry::domain::{DEFAULT_GROUND_LAYERS, Domain, DomainSpec, Resolution};
use aerosph_geometry::layout::{self, Layout, LayoutParams};
use aerosph_geometry::samples;

pub const EDGE_M: f64 = 5.0;
pub const SPEED_M_S: f64 = 10.0;
/// Martinuzzi & Tropea (1993), Re ≈ 4e4.
pub const REFERENCE_XR_OVER_H: f64 = 1.61;
/// The same: the front separation ahead of the cube, X_F/H ≈ 1.04.
pub const REFERENCE_XF_OVER_H: f64 = 1.04;

/// The cube's layout at `per_edge` spacings per edge.
pub fn cube_layout(per_edge: u32) -> Result<Layout, SolverError> {
    let h = EDGE_M;
    let mesh = samples::cube(h);
    let geo = |e: aerosph_geometry::GeometryError| SolverError::invalid("geometry", e.to_string());
    let bbox = mesh
        .bbox()
        .ok_or_else(|| SolverError::invalid("geometry", "empty cube mesh"))?;
    let spec = DomainSpec {
        upstream_m: Some(3.0 * h),
        downstream_m: Some(5.0 * h),
        lateral_m: Some(2.0 * h),
        height_m: Some(2.5 * h),
        ground_z_m: None,
    };
    let d = Domain::new(
        &bbox,
        0.0,
        &spec,
        Resolution::SpacingM(h / per_edge as f64),
        DEFAULT_GROUND_LAYERS,
    )
    .map_err(geo)?;
    layout::build(&mesh, &LayoutParams::new(d)).map_err(geo)
}

/// Time-averaged u in bins along x behind the cube (or ahead of it), on
/// the centre plane next to the ground.
pub struct WakeAverager {
    /// The face the bins start at: the rear face, or the front one.
    pub rear_x: f64,
    /// +1: bins run downstream of the face; −1: upstream of it.
    pub dir: f64,
    pub dx: f64,
    pub from_t: f64,
    pub sums: Vec<f64>,
    pub counts: Vec<u64>,
    pub snapshots: u64,
    pub max_mach: f64,
}

impl WakeAverager {
    pub fn new(rear_x: f64, length: f64, dx: f64, from_t: f64) -> WakeAverager {
        let n = (length / dx).floor().max(1.0) as usize;
        WakeAverager {
            rear_x,
            dir: 1.0,
            dx,
            from_t,
            sums: vec![0.0; n],
            counts: vec![0; n],
            snapshots: 0,
            max_mach: 0.0,
        }
    }

    /// Bins of `length` upstream of the face at `front_x` (distance ahead
    /// of it), for the front separation.
    pub fn ahead(front_x: f64, length: f64, dx: f64, from_t: f64) -> WakeAverager {
        WakeAverager {
            dir: -1.0,
            ..WakeAverager::new(front_x, length, dx, from_t)
        }
    }

    /// (distance from the face at the bin centre, mean u) per bin.
    pub fn profile(&self) -> Vec<(f64, f64)> {
        (0..self.sums.len())
            .filter(|&b| self.counts[b] > 0)
            .map(|b| {
                (
                    (b as f64 + 0.5) * self.dx,
                    self.sums[b] / self.counts[b] as f64,
                )
            })
            .collect()
    }

    /// First distance behind the deepest deficit where the mean u is back
    /// to `fraction` of `speed`, linearly interpolated.
    pub fn recovery(&self, fraction: f64, speed: f64) -> Option<f64> {
        let p = self.profile();
        let k_min = (0..p.len()).min_by(|&a, &b| p[a].1.total_cmp(&p[b].1))?;
        let target = fraction * speed;
        for k in k_min..p.len().saturating_sub(1) {
            let (x0, u0) = p[k];
            let (x1, u1) = p[k + 1];
            if u0 < target && u1 >= target {
                return Some(x0 + (x1 - x0) * (target - u0) / (u1 - u0));
            }
        }
        None
    }

    /// First backflow → forward-flow crossing, linearly interpolated.
    pub fn reattachment(&self) -> Option<f64> {
        let p = self.profile();
        let first_back = p.iter().position(|&(_, u)| u < 0.0)?;
        for k in first_back..p.len().saturating_sub(1) {
            let (x0, u0) = p[k];
            let (x1, u1) = p[k + 1];
            if u0 < 0.0 && u1 >= 0.0 {
                return Some(x0 + (x1 - x0) * (-u0) / (u1 - u0));
            }
        }
        None
    }
}

/// The wake behind the cube and the floor ahead of it.
struct CubeObserver {
    wake: WakeAverager,
    front: WakeAverager,
}

impl Observer for CubeObserver {
    fn on_step(&mut self, d: &StepDiagnostics) -> Control {
        self.front.on_step(d);
        self.wake.on_step(d)
    }

    fn on_snapshot(&mut self, snap: &Snapshot) {
        self.front.on_snapshot(snap);
        self.wake.on_snapshot(snap);
    }
}

impl Observer for WakeAverager {
    fn on_step(&mut self, d: &StepDiagnostics) -> Control {
        self.max_mach = self.max_mach.max(d.diag.max_mach);
        Control::Continue
    }

    fn on_snapshot(&mut self, snap: &Snapshot) {
        if snap.time < self.from_t {
            return;
        }
        self.snapshots += 1;
        let s = snap.state;
        let n = self.sums.len();
        for i in 0..s.len() {
            if s.kind[i] != GAS {
                continue;
            }
            let p = s.pos[i];
            if (p[1] as f64).abs() >= self.dx || p[2] as f64 >= self.dx {
                continue;
            }
            let b = (self.dir * (p[0] as f64 - self.rear_x) / self.dx).floor();
            if b < 0.0 || b >= n as f64 {
                continue;
            }
            self.sums[b as usize] += s.vel[i][0] as f64;
            self.counts[b as usize] += 1;
        }
    }
}

/// The case's starting point at the options' spacings per edge and end
/// time: the one construction path of `cases::run` and of `cases::build`.
pub struct Setup {
    pub sim: Simulation,
    pub info: TunnelInfo,
    pub params: WindCaseParams,
    pub resolution: u32,
    pub t_end: f64,
    pub domain_min_m: [f64; 3],
    pub domain_max_m: [f64; 3],
    pub fixed_cube: u64,
}

pub fn prepare(opts: &CaseOptions) -> Result<Setup, SolverError> {
    let per_edge = opts.resolution_or(4, 3, 40)?;
    let t_end = opts.t_end_or(10.0 * EDGE_M / SPEED_M_S)?;
    let layout = cube_layout(per_edge)?;
    let params = WindCaseParams {
        profile: WindProfile::Uniform,
        ground: GroundWall::NoSlip,
        duration_s: t_end,
        snapshot_interval_s: Some((t_end / 40.0).min(0.1)),
        ..WindCaseParams::new(SPEED_M_S, EDGE_M, layout.spacing)
    };
    let (sim, info) = tunnel::build_with_info(&layout, &params)?;
    Ok(Setup {
        sim,
        info,
        params,
        resolution: per_edge,
        t_end,
        domain_min_m: layout.domain.min,
        domain_max_m: layout.domain.max,
        fixed_cube: layout.counts.fixed_solid,
    })
}

impl Setup {
    pub fn run(self, backend: &mut dyn Backend) -> Result<CaseOutput, SolverError> {
        let Setup {
            mut sim,
            info,
            params,
            resolution: per_edge,
            t_end,
            domain_min_m,
            domain_max_m,
            fixed_cube,
        } = self;
        let h = EDGE_M;
        let dx = info.spacing_m;
        let est = tunnel::estimate(&info, &params);
        let rear_x = 0.5 * h;
        let wake_len = info.outflow_start_x - rear_x;
        let front_x = -0.5 * h;
        let mut both = CubeObserver {
            wake: WakeAverager::new(rear_x, wake_len, dx, 0.5 * t_end),
            front: WakeAverager::ahead(front_x, front_x - info.inflow_end_x, dx, 0.5 * t_end),
        };
        let summary = sim.run(backend, t_end, &mut both)?;
        let CubeObserver { wake: obs, front } = both;
        let xr = obs.reattachment();
        // Ahead of the cube the floor's backflow (the horseshoe vortex)
        // ends where the approaching flow separates: X_F from the front face.
        let xf = front.reattachment();
        let wake = obs.profile();
        let mut profile = Profile::new(&["x_behind_over_h", "mean_u_m_s"]);
        for &(x, u) in &wake {
            profile.rows.push(vec![x / h, u]);
        }
        let min_u = wake.iter().map(|w| w.1).fold(f64::INFINITY, f64::min);
        let mut p = Map::new();
        p.insert("t_end".into(), json!(t_end));
        p.insert("resolution".into(), json!(per_edge));
        p.insert("edge_m".into(), json!(h));
        p.insert("speed_m_s".into(), json!(SPEED_M_S));
        p.insert("spacing_m".into(), json!(dx));
        p.insert("domain_min_m".into(), json!(domain_min_m));
        p.insert("domain_max_m".into(), json!(domain_max_m));
        p.insert("flow_throughs".into(), json!(est.flow_throughs));
        p.insert("averaging_from_s".into(), json!(0.5 * t_end));
        p.insert(
            "reynolds_air".into(),
            json!(SPEED_M_S * h / crate::air::AIR_KINEMATIC_VISCOSITY),
        );
        let mut metrics = Map::new();
        metrics.insert("recirculation_length_m".into(), json!(xr));
        metrics.insert(
            "recirculation_length_over_h".into(),
            json!(xr.map(|x| x / h)),
        );
        metrics.insert("reference_xr_over_h".into(), json!(REFERENCE_XR_OVER_H));
        metrics.insert("front_separation_over_h".into(), json!(xf.map(|x| x / h)));
        metrics.insert("reference_xf_over_h".into(), json!(REFERENCE_XF_OVER_H));
        metrics.insert("min_mean_u_behind_m_s".into(), json!(min_u));
        let half = obs.recovery(0.5, SPEED_M_S);
        metrics.insert(
            "half_recovery_length_over_h".into(),
            json!(half.map(|x| x / h)),
        );
        metrics.insert("snapshots_averaged".into(), json!(obs.snapshots));
        metrics.insert("max_mach".into(), json!(obs.max_mach));
        metrics.insert("inflow_starved_rows".into(), json!(summary.inflow_starved));
        metrics.insert("fixed_cube".into(), json!(fixed_cube));
        Ok(CaseOutput {
            case: "cube".into(),
            run: summary,
            params: p,
            metrics,
            profile,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::CpuBackend;

    #[test]
    fn cube_in_the_job_tunnel_has_a_wake() {
        // 3 spacings per edge (default 4), the full 10 H/U: too coarse for
        // a backflow bubble (the SPH viscosities dominate), so the checks are
        // the ones that hold at any resolution: the low-Mach flow stays
        // low-Mach, BC never starves, and the cube leaves a velocity
        // deficit on the floor behind it that recovers by 2.5H (the wake
        // bins end at the outflow region, 3H behind the rear face).
        let opts = CaseOptions {
            resolution: Some(3),
            t_end: None,
        };
        let out = prepare(&opts).unwrap().run(&mut CpuBackend::new()).unwrap();
        let m = |k: &str| out.metrics[k].as_f64().unwrap();
        // Free stream Ma 0.03; flow over the cube reaches ~1.6 U; the
        // impulsive start's acoustic waves add ρcU-sized pressure only.
        assert!(m("max_mach") < 0.1, "Ma {}", m("max_mach"));
        assert_eq!(m("inflow_starved_rows"), 0.0);
        let rows = &out.profile.rows;
        let near = rows.iter().find(|r| r[0] < 0.5).unwrap()[1];
        let far = rows.iter().rev().find(|r| r[0] > 2.5).unwrap()[1];
        assert!(near < 0.3 * SPEED_M_S, "u right behind the cube {near}");
        assert!(
            far > 0.4 * SPEED_M_S && far > 2.0 * near,
            "u 2.5H behind {far}"
        );
        // Whether a bubble forms at 3 spacings per edge depends on rounding
        // (seen both ways: none, and X_R/H = 0.18 after a change of summation
        // order), so only its sanity is checked: behind the cube and
        // shorter than the wake bins.
        if let Some(xr) = out.metrics["recirculation_length_over_h"].as_f64() {
            assert!(xr > 0.0 && xr < 5.0, "X_R/H {xr}");
        }
    }
}
