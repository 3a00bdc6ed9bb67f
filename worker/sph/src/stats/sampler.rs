//! The statistics' sampler on the CPU: the air velocity at a point, and
//! the stage that adds one sample at every point to the running sums.
//!
//! v(q) = Σ_j V_j W(|q − x_j|, h_j) v_j / Σ_j V_j W(|q − x_j|, h_j), with
//! V_j = m_j / ρ_j, over the fluid particles (gas, inflow, outflow) of the
//! cells around q: the Shepard-normalised SPH interpolant (Shepard 1968;
//! Monaghan 2005 §2.3), with the solver's Wendland C2 kernel and each
//! particle's own h. The weights are formed in f32 (the solver's
//! precision), the sums in f64, in the neighbour grid's order: what
//! `worker/cuda/kernels/stats.cu` does, term for term.

use rayon::prelude::*;

use super::{SUMS_PER_POINT, StatsSums, add_sample};
use crate::grid::CellGrid;
use crate::state::{GAS, INFLOW, OUTFLOW, State};
use crate::wendland;

/// Whether particles of this type carry the air's velocity.
#[inline]
pub fn is_fluid(kind: u8) -> bool {
    kind == GAS || kind == INFLOW || kind == OUTFLOW
}

/// The interpolated velocity at `q` (wind frame) from the sorted state and
/// the grid of its SP; None where no fluid particle reaches `q`.
pub fn velocity_at(state: &State, grid: &CellGrid, q: &[f32; 3]) -> Option<[f64; 3]> {
    let mut w_sum = 0.0f64;
    let mut v_sum = [0.0f64; 3];
    grid.for_point(q, |j| {
        if !is_fluid(state.kind[j]) {
            return;
        }
        let d = grid.delta(q, &state.pos[j]);
        let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        let h = state.h[j];
        if !wendland::in_support(r2, h) {
            return;
        }
        let w = state.mass[j] / state.rho[j] * wendland::w(r2.sqrt(), h);
        let w = w as f64;
        w_sum += w;
        for (s, v) in v_sum.iter_mut().zip(state.vel[j]) {
            *s += w * v as f64;
        }
    });
    (w_sum > 0.0).then(|| v_sum.map(|s| s / w_sum))
}

/// The sample of one point: (u, v, w, |U|).
pub fn sample_at(state: &State, grid: &CellGrid, q: &[f32; 3]) -> Option<[f64; 4]> {
    let [u, v, w] = velocity_at(state, grid, q)?;
    Some([u, v, w, (u * u + v * v + w * w).sqrt()])
}

/// The CPU's statistics stage: one sample added at every point that a
/// fluid particle reaches (points in parallel; each point's words are its
/// own, so the result does not depend on the thread count).
pub fn accumulate(state: &State, grid: &CellGrid, stats: &mut StatsSums) {
    let points = &stats.points;
    stats
        .sums
        .par_chunks_mut(SUMS_PER_POINT)
        .zip(points.par_iter())
        .for_each(|(words, q)| {
            if let Some(s) = sample_at(state, grid, q) {
                add_sample(words, s);
            }
        });
}
