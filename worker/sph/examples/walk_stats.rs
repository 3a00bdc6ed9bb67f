//! How much of the neighbour walk is wasted, over one case's run: at six
//! points of its run, the spread of h, the cell grid that h_max gives, and
//! the candidates walked per particle against the neighbours found.
//!
//!     cargo run --release -p aerosph-sph --example walk_stats -- orifice
//!
//! Cells are 2 h_max wide for every particle, so one particle with a large
//! h (the orifice's vacuum jet) widens every particle's walk; this shows by
//! how much. It runs on the CPU backend.

use aerosph_sph::CpuBackend;
use aerosph_sph::cases::{self, CaseOptions};
use aerosph_sph::grid::CellGrid;
use aerosph_sph::observer::NullObserver;
use aerosph_sph::state::DEAD;

const POINTS: usize = 6;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let name = std::env::args()
        .nth(1)
        .ok_or("usage: walk_stats CASE (sod, couette, hydrostatic, orifice, uniform-wind, cube)")?;
    let opts = CaseOptions {
        resolution: None,
        t_end: None,
    };
    let prepared = cases::prepare(&name, &opts)?;
    let t_end = prepared.t_end();
    let mut sim = prepared.into_sim();
    sim.snapshot_interval = None;
    let mut backend = CpuBackend::new();
    println!(
        "case {name}: {} particles, t_end {t_end} s",
        sim.state.len()
    );
    println!("       t   step   live   h p50   h p99   h max  cells      candidates  neighbours");
    for k in 1..=POINTS {
        sim.run(
            &mut backend,
            t_end * k as f64 / POINTS as f64,
            &mut NullObserver,
        )?;
        let mut st = sim.state.clone();
        let mut hs: Vec<f32> = (0..st.len())
            .filter(|&i| st.kind[i] != DEAD)
            .map(|i| st.h[i])
            .collect();
        hs.sort_by(f32::total_cmp);
        let h_max = *hs.last().ok_or("no live particles")?;
        let mut grid = CellGrid::default();
        grid.configure(&sim.config.domain, 2.0 * h_max)?;
        let perm = grid.sort(&st.pos, &st.kind);
        st.permute(&perm);
        let n = grid.live_count();
        let (mut candidates, mut neighbours) = (0u64, 0u64);
        for i in 0..n {
            grid.for_neighbours(i, |j| {
                candidates += 1;
                let hij = 0.5 * (st.h[i] + st.h[j]);
                let d = grid.delta(&st.pos[i], &st.pos[j]);
                if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < 4.0 * hij * hij {
                    neighbours += 1;
                }
            });
        }
        println!(
            "{:8.2e} {:6} {:6} {:7.4} {:7.4} {:7.4} {:>6} {:>15.0} {:>11.0}",
            sim.time,
            sim.step,
            n,
            hs[hs.len() / 2],
            hs[hs.len() * 99 / 100],
            h_max,
            format!("{}x{}x{}", grid.dims[0], grid.dims[1], grid.dims[2]),
            candidates as f64 / n as f64,
            neighbours as f64 / n as f64,
        );
    }
    Ok(())
}
