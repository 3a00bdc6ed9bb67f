//! The air at a point: velocity and eddy viscosity as Shepard-normalised
//! SPH sums over the fluid neighbours (gas, inflow, outflow; never fixed
//! particles, whose velocities are wall values, not the air's),
//!
//! f(x) = Σⱼ Vⱼ fⱼ W(|x − xⱼ|, hⱼ) / Σⱼ Vⱼ W(|x − xⱼ|, hⱼ),  Vⱼ = mⱼ/ρⱼ,
//!
//! which reproduces a constant field exactly and a linear one to first
//! order (Shepard 1968; the zeroth-order SPH correction, e.g. Bonet & Lok
//! 1999), also next to walls where the plain sum is truncated.
//!
//! The same walk notes how close the nearest fixed particle is (max norm),
//! so that the deposition check of a corrected position a short way off
//! can be skipped when that gap proves no solid within its radius
//! ([`clear_of_solid`]): the answer is [`near_solid`]'s either way.

use super::{GAP_SLACK, UNSEEN_GAP_CELLS};
use crate::grid::CellGrid;
use crate::state::{FIXED, GAS, INFLOW, OUTFLOW, State};
use crate::wendland;

/// What a tracer sees of the air at a point.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AirSample {
    pub vel: [f32; 3],
    /// The SPS eddy viscosity (C_s Δ)²|S| (no laminar part), m²/s.
    pub nu_t: f32,
    /// Σ Vⱼ Wⱼ: near 1 inside the air, 0 where no fluid reaches.
    pub weight: f32,
    /// No fixed particle lies closer than this to the point in the max
    /// norm (a lower bound; 0 where unknown).
    pub solid_gap: f32,
}

#[inline(always)]
fn is_fluid(kind: u8) -> bool {
    kind == GAS || kind == INFLOW || kind == OUTFLOW
}

/// The air at `x` (state cell-sorted by the last SP, `grid` its grid).
/// `cs_delta2` = (C_s Δ)² of the SPS closure. Zero where no fluid
/// neighbour reaches (the weight says so).
pub fn air_at(x: &[f32; 3], state: &State, grid: &CellGrid, cs_delta2: f32) -> AirSample {
    let mut wsum = 0.0f32;
    let mut v = [0.0f32; 3];
    let mut nu = 0.0f32;
    let mut gap = unseen_gap(grid);
    grid.for_point(x, |j| {
        let kind = state.kind[j];
        if kind == FIXED {
            let d = grid.delta(x, &state.pos[j]);
            gap = gap.min(d[0].abs().max(d[1].abs()).max(d[2].abs()));
            return;
        }
        if !is_fluid(kind) {
            return;
        }
        let d = grid.delta(x, &state.pos[j]);
        let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        let h = state.h[j];
        if !wendland::in_support(r2, h) {
            return;
        }
        let w = state.mass[j] / state.rho[j] * wendland::w(r2.sqrt(), h);
        wsum += w;
        for (va, &u) in v.iter_mut().zip(&state.vel[j]) {
            *va += w * u;
        }
        nu += w * cs_delta2 * state.shear_rate[j];
    });
    if wsum <= 0.0 {
        return AirSample {
            solid_gap: gap,
            ..AirSample::default()
        };
    }
    let inv = 1.0 / wsum;
    AirSample {
        vel: [v[0] * inv, v[1] * inv, v[2] * inv],
        nu_t: nu * inv,
        weight: wsum,
        solid_gap: gap,
    }
}

/// The max-norm distance within which a fixed particle the walk around a
/// point did not visit cannot lie.
pub fn unseen_gap(grid: &CellGrid) -> f32 {
    UNSEEN_GAP_CELLS * grid.cell[0].min(grid.cell[1]).min(grid.cell[2])
}

/// Whether a point `moved` (max norm) from where the sample walk proved a
/// max-norm `gap` free of fixed particles is sure to lie farther than
/// `radius` from every one (triangle inequality), so [`near_solid`] would
/// say false.
#[inline]
pub fn clear_of_solid(gap: f32, moved: f32, radius: f32) -> bool {
    gap - moved > (1.0 + GAP_SLACK) * radius
}

/// Whether `x` lies within `radius` of a fixed (solid) particle in the
/// max norm: with `radius` half a spacing, whether it is inside the
/// lattice cell of one, the solid being the union of those cells.
pub fn near_solid(x: &[f32; 3], state: &State, grid: &CellGrid, radius: f32) -> bool {
    let mut hit = false;
    grid.for_point(x, |j| {
        if hit || state.kind[j] != FIXED {
            return;
        }
        let d = grid.delta(x, &state.pos[j]);
        hit = d[0].abs() < radius && d[1].abs() < radius && d[2].abs() < radius;
    });
    hit
}
