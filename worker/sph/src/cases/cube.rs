//! A surface-mounted cube in the tunnel (the job tunnel of
//! [`crate::wind`]): real air, gravity, uniform 10 m/s inflow, no-slip
//! ground and cube, free-slip sides and top. Resolution: spacings per cube
//! edge H (default 5, H = 5 m, so dx = 1 m); domain 2H upstream, 6H
//! downstream, 2H each side, 2.6H high (smaller than COST 732 to keep the
//! default run short). Default t_end = 5 H/U.
//!
//! It reports the recirculation length behind the cube: u is averaged over
//! the snapshots of the second half of the run in slabs one spacing long
//! on the centre plane (|y − y_c| < H/2) near the ground (z < H/3); X_R is
//! the distance from the rear face to the first slab where the mean
//! changes from backflow to forward flow. Martinuzzi & Tropea (1993) find
//! X_R/H ≈ 1.61 at Re ≈ 4e4; at 5 spacings per edge and a few H/U of flow
//! this is a plausibility check, not a validation.

use serde_json::{Map, json};

use super::{CaseOptions, CaseOutput, Profile};
use crate::backend::Backend;
use crate::error::SolverError;
use crate::inflow::WindProfile;
use crate::observer::{Recorder, Snapshot};
use crate::state::GAS;
use crate::wind::{self, GroundWall, WindCaseParams};

pub const EDGE_M: f64 = 5.0;
pub const SPEED_M_S: f64 = 10.0;

pub fn run(opts: &CaseOptions, backend: &mut dyn Backend) -> Result<CaseOutput, SolverError> {
    let res = opts.resolution_or(5, 3, 40)?;
    let h = EDGE_M;
    let dx = h / res as f64;
    let t_end = opts.t_end_or(5.0 * h / SPEED_M_S)?;
    let size = [9.0 * h, 5.0 * h, 2.6 * h];
    let cube_lo = [2.0 * h, 2.0 * h, 0.0];
    let cube_hi = [3.0 * h, 3.0 * h, h];
    let sites = wind::box_tunnel_sites(size, dx, 3, Some((cube_lo, cube_hi)));
    let mut params = WindCaseParams::new(SPEED_M_S, h, dx);
    params.profile = WindProfile::Uniform;
    params.ground = GroundWall::NoSlip;
    params.duration_s = t_end;
    params.snapshot_interval_s = Some((t_end / 20.0).min(0.25));
    let (mut sim, info) = wind::build_from_sites(&sites, &params)?;
    let nbins = ((size[0] - cube_hi[0]) / dx).floor() as usize;
    let mut sums = vec![0.0f64; nbins];
    let mut counts = vec![0u64; nbins];
    let yc = 0.5 * size[1];
    let mut rec = Recorder::new(|snap: &Snapshot| {
        if snap.time < 0.5 * t_end {
            return;
        }
        let s = snap.state;
        for i in 0..s.len() {
            if s.kind[i] != GAS {
                continue;
            }
            let p = s.pos[i];
            if ((p[1] as f64) - yc).abs() >= 0.5 * h || p[2] as f64 >= h / 3.0 {
                continue;
            }
            let b = ((p[0] as f64 - cube_hi[0]) / dx).floor();
            if b < 0.0 || b >= nbins as f64 {
                continue;
            }
            sums[b as usize] += s.vel[i][0] as f64;
            counts[b as usize] += 1;
        }
    });
    let summary = sim.run(backend, t_end, &mut rec)?;
    drop(rec);
    let mut profile = Profile::new(&["x_behind_m", "mean_u_m_s"]);
    let mut backflow_seen = false;
    let mut reattachment = None;
    let mut min_u = f64::INFINITY;
    for b in 0..nbins {
        if counts[b] == 0 {
            continue;
        }
        let x = (b as f64 + 0.5) * dx;
        let u = sums[b] / counts[b] as f64;
        profile.rows.push(vec![x, u]);
        min_u = min_u.min(u);
        if u < 0.0 {
            backflow_seen = true;
        } else if backflow_seen && reattachment.is_none() {
            reattachment = Some(x - 0.5 * dx);
        }
    }
    let mut p = Map::new();
    p.insert("t_end".into(), json!(t_end));
    p.insert("resolution".into(), json!(res));
    p.insert("edge_m".into(), json!(h));
    p.insert("speed_m_s".into(), json!(SPEED_M_S));
    p.insert("spacing_m".into(), json!(dx));
    p.insert("domain_m".into(), json!(size));
    p.insert("flow_throughs".into(), json!(t_end * SPEED_M_S / size[0]));
    let mut metrics = Map::new();
    metrics.insert("backflow_behind_cube".into(), json!(backflow_seen));
    metrics.insert("min_mean_u_behind_m_s".into(), json!(min_u));
    metrics.insert("recirculation_length_m".into(), json!(reattachment));
    metrics.insert(
        "recirculation_length_over_h".into(),
        json!(reattachment.map(|x| x / h)),
    );
    metrics.insert("reference_xr_over_h".into(), json!(1.61));
    metrics.insert("max_mach".into(), json!(summary.last.max_mach));
    metrics.insert("inflow_starved_rows".into(), json!(summary.inflow_starved));
    metrics.insert(
        "particles_fixed".into(),
        json!(info.fixed_layout + info.fixed_walls),
    );
    Ok(CaseOutput {
        case: "cube".into(),
        run: summary,
        params: p,
        metrics,
        profile,
    })
}
