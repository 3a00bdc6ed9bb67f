// HFC: accelerations, energy and density rates of gas particles, and the
// velocity-gradient measures (∇·v, |∇×v|, |S|) the switches use next step;
// mirrors aerosph-sph cpu/hfc.rs term by term, over the neighbours in the
// same order.
//
// One thread per particle of the cell-sorted order. Only ~1 candidate in
// 6 of the 27 cells is inside the support, so a loop that tests and then
// evaluates runs the whole pair body for nearly every candidate (some lane
// of the warp always passes). Instead each lane first walks its
// candidates with the cheap distance test and stores up to HFC_BATCH
// accepted indices in shared memory, then evaluates the pair body over
// that batch; lanes of a warp hold batches of about the same size, so the
// body runs ~neighbours times, not ~candidates times. With ROW_WALK=1 the
// candidates come from the warp-row walk instead (below, and walk_rows.cuh),
// where no axis is periodic.

#include "walk_rows.cuh"
#include "physics/conductivity.cuh"
#include "physics/delta_sph.cuh"
#include "physics/eos.cuh"
#include "physics/inlet.cuh"
#include "physics/gravity.cuh"
#include "physics/pressure.cuh"
#include "physics/sps.cuh"
#include "physics/viscosity.cuh"
#include "physics/velocity_gradient.cuh"
#include "physics/wendland.cuh"

// Threads per block (src/launch.rs, passed by src/defines.rs, so that the
// launch and the shared memory below agree).
#ifndef HFC_BLOCK
#error "HFC_BLOCK comes from src/launch.rs (src/defines.rs)"
#endif
// Tuning macros (src/tuning.rs KernelTuning): HFC_BATCH, the accepted
// neighbours held per lane before the pair body runs over them (0: no
// batching, the body runs inline after each accepted test); HFC_MIN_BLOCKS,
// the blocks per SM the compiler must fit (caps registers; 1: no cap; the
// measurements: bench/results/gpu-2026-12-13-h100-groups and
// bench/results/gpu-2026-12-13-h100-rows).
#if !defined(HFC_BATCH) || !defined(HFC_MIN_BLOCKS)
#error "HFC_BATCH and HFC_MIN_BLOCKS come from src/tuning.rs (KernelTuning)"
#endif

// h of a neighbour through the read-only cache (HFC does not write h).
__device__ __forceinline__ float h_ro(const P& p, const Phys& ph, int j) {
    return p.h ? __ldg(&p.h[j]) : ph.h_const;
}

// What the pair terms read of particle i.
struct HfcSelf {
    float xi, yi, zi, vi0, vi1, vi2, hi, rhoi;
    float inv_hi, inv_rhoi;
    float ppi, pfi, ci, ui, alphai, fi, nui, mui, pperti, rpi;
    // An inflow particle: dρ/dt of its moving neighbours alone.
    bool inflow;
};

// Particle i's sums over its neighbours.
struct HfcAcc {
    float a0, a1, a2, drho, du;
    VelGrad grad;
};

// Distance test of a candidate, as the CPU's (r < 2 h_ij, r > 0).
__device__ __forceinline__ bool hfc_accept(const P& p, const Grid& g, const Phys& ph,
                                           const HfcSelf& S, int j) {
    float hij = 0.5f * (S.hi + h_ro(p, ph, j));
    float4 pj = ld4(p.x, j);
    float d0 = min_image(g, 0, S.xi - pj.x);
    float d1 = min_image(g, 1, S.yi - pj.y);
    float d2 = min_image(g, 2, S.zi - pj.z);
    float r2 = d0 * d0 + d1 * d1 + d2 * d2;
    return r2 < 4.0f * hij * hij && r2 != 0.0f;
}

// One accepted neighbour's terms (cpu/hfc.rs, term by term, in its
// order). What it reads of j is four float4 groups (pos, vel, th, aux:
// layout.cuh) and, for walls, the wall velocities in the rate slots. Those
// are plain loads: the rates are written by this kernel for gas particles
// (never for fixed ones, whose slots are read here).
// PERIODIC: the grid may have periodic axes (else the minimum image is
// the plain difference, and its per-axis checks are left out).
template <bool PERIODIC>
__device__ __forceinline__ void hfc_pair(const P& p, const Grid& g, const Phys& ph,
                                         const HfcSelf& S, HfcAcc& A, int j) {
    float hij = 0.5f * (S.hi + h_ro(p, ph, j));
    float4 pj = ld4(p.x, j);      // x, y, z, mass
    float4 vj = ld4(p.vx, j);     // vx, vy, vz, rho
    float4 tj = ld4(p.p_pert, j); // p_pert, alpha, sound, u
    float4 qj = ld4(p.fb, j);     // fb, nu, rho_pert, id (fb: wall_vel_visc_z of a wall)
    float d0 = PERIODIC ? min_image(g, 0, S.xi - pj.x) : S.xi - pj.x;
    float d1 = PERIODIC ? min_image(g, 1, S.yi - pj.y) : S.yi - pj.y;
    float d2 = PERIODIC ? min_image(g, 2, S.zi - pj.z) : S.zi - pj.z;
    float r2 = d0 * d0 + d1 * d1 + d2 * d2;
    float r = pair_sqrt(r2);
    // With one h for all, h_ij = h_i exactly, and so is 1/h_ij.
    float fw = kernel_grad_inv(r, p.h ? pair_rcp(hij) : S.inv_hi);
    float gw0 = d0 * fw, gw1 = d1 * fw, gw2 = d2 * fw;
    float mj = pj.w;
    float rhoj = vj.w;
    // p'/ρ² and m/ρ of j as cpu/hfc.rs precomputes them (pterm, vol).
    float inv_rhoj = pair_rcp(rhoj);
    float vol = mj * inv_rhoj;
    u8 kj = __ldg(&p.kind[j]);
    bool is_wall = kj == T_FIXED;
    // cpu/hfc.rs inflow_density_rate: no wall terms, and only dρ/dt is kept.
    if (S.inflow && is_wall) return;
    float vj0, vj1, vj2;
    // A wall's rate slots: (wall_vel, wall_vel_visc.x), then du, fb.
    float4 wj = is_wall ? ld4_wall_vel(p, j) : make_float4(0.0f, 0.0f, 0.0f, 0.0f);
    if (is_wall) { vj0 = wj.x; vj1 = wj.y; vj2 = wj.z; }
    else { vj0 = vj.x; vj1 = vj.y; vj2 = vj.z; }
    float vij0 = S.vi0 - vj0, vij1 = S.vi1 - vj1, vij2 = S.vi2 - vj2;
    float vdotr = vij0 * d0 + vij1 * d1 + vij2 * d2;
    float vdotg = vij0 * gw0 + vij1 * gw1 + vij2 * gw2;

    float pperj = tj.x;
    float coef = pressure_coef(S.ppi, pperj, inv_rhoj);
    float inv_r2e = pair_inv_r2e(r2, hij);
    pressure_work(mj, S.pfi, vdotg, A.du, A.drho);

    float alphaj = tj.y;
    if (vdotr < 0.0f && (S.alphai > 0.0f || alphaj > 0.0f)) {
        float alpha = is_wall ? S.alphai : 0.5f * (S.alphai + alphaj);
        float fbb = is_wall ? S.fi : 0.5f * (S.fi + qj.x);
        float cij = 0.5f * (S.ci + tj.z);
        float inv_rhoij = pair_rcp(0.5f * (S.rhoi + rhoj));
        float pi_ij = monaghan_pi(alpha, fbb, cij, inv_rhoij, hij, vdotr, inv_r2e, ph.beta_ratio);
        coef += pi_ij;
        monaghan_heating(mj, pi_ij, vdotg, A.du);
    }
    pressure_accel(mj, coef, gw0, gw1, gw2, A.a0, A.a1, A.a2);

    if (!is_wall) {
        if (ph.alpha_u > 0.0f) conductivity(ph.alpha_u, mj, S.rhoi, rhoj, S.pperti, pperj, S.ui, tj.w, fw, r, A.du);
        if (ph.delta > 0.0f) delta_sph(ph.delta, hij, S.ci, tj.z, S.rpi, qj.z, fw, vol, A.drho);
    }

    bool slip_wall = is_wall && (__ldg(&p.flags[j]) & FLAG_SLIP_WALL);
    float vv0, vv1, vv2;
    if (is_wall) { vv0 = wj.w; vv1 = wall_vel_visc_y(p, j); vv2 = qj.x; }
    else { vv0 = vj0; vv1 = vj1; vv2 = vj2; }
    float vvij0 = S.vi0 - vv0, vvij1 = S.vi1 - vv1, vvij2 = S.vi2 - vv2;
    if (ph.viscous && !slip_wall) {
        float muj = is_wall ? S.mui : sps_mu(rhoj, qj.y);
        morris_viscous(vol, S.mui, muj, S.inv_rhoi, fw, r2, inv_r2e, vvij0, vvij1, vvij2, A.a0, A.a1, A.a2,
                       A.du);
    }

    float vg0 = slip_wall ? vij0 : vvij0;
    float vg1 = slip_wall ? vij1 : vvij1;
    float vg2 = slip_wall ? vij2 : vvij2;
    velocity_gradient_pair(vol, vg0, vg1, vg2, gw0, gw1, gw2, A.grad);
}

// Particle i's own values the pair terms read.
__device__ __forceinline__ void hfc_self(const P& p, const Phys& ph, int i, HfcSelf& S) {
    S.xi = p.x[i]; S.yi = p.y[i]; S.zi = p.z[i];
    S.vi0 = p.vx[i]; S.vi1 = p.vy[i]; S.vi2 = p.vz[i];
    S.hi = h_of(p, ph, i);
    S.rhoi = p.rho[i];
    S.inv_hi = 1.0f / S.hi;
    S.inv_rhoi = 1.0f / S.rhoi;
    S.ppi = pressure_over_rho2(p.p_pert[i], S.inv_rhoi);
    const float pfull = (float)eos_pressure((double)S.rhoi, (double)p.u[i]);
    S.pfi = pfull / (S.rhoi * S.rhoi);
    S.ci = p.sound[i];
    S.ui = p.u[i];
    S.alphai = p.alpha[i];
    S.fi = p.fb[i];
    S.nui = p.nu[i];
    S.mui = sps_mu(S.rhoi, S.nui);
    S.pperti = p.p_pert[i];
    S.rpi = p.rho_pert[i];
}

// Writes particle i's rates and gradient measures from its sums.
__device__ __forceinline__ void hfc_store(const P& p, const Phys& ph, int i, const HfcSelf& S, const HfcAcc& A) {
    float a2 = A.a2;
    a2 -= gravity_accel(ph, S.rpi, S.rhoi);
    float div, shear, vort;
    velocity_gradient_measures(A.grad, div, shear, vort);
    st4(p.ax, i, make_float4(A.a0, A.a1, a2, ph.continuity ? A.drho : 0.0f));
    p.du[i] = A.du;
    p.div_v[i] = div;
    p.shear[i] = shear;
    p.vort[i] = vort;
}

// The per-lane walk's shared memory: [slot][thread], so that consecutive
// lanes' slots are in consecutive banks and batch writes and reads are
// conflict-free.
struct LaneWalkSmem {
#if HFC_BATCH > 0
    u32 batch[HFC_BATCH][HFC_BLOCK];
#endif
    // Each lane's candidate ranges.
    u32 rs[MAX_RANGES][HFC_BLOCK], re[MAX_RANGES][HFC_BLOCK];
};

// The walk of any grid (periodic axes included): each lane walks its own
// 27 cells (as row ranges), testing one candidate per step and batching
// the accepted ones before the pair body runs over them.
__device__ __forceinline__ void hfc_walk_lanes(const P& p, const Grid& g, const Phys& ph,
                                               const u32* __restrict__ cell_start, LaneWalkSmem& sm,
                                               bool gas, const HfcSelf& S, HfcAcc& A) {
    const int tid = threadIdx.x;
    int nr = gas ? cell_ranges(g, cell_start, S.xi, S.yi, S.zi, &sm.rs[0][tid], &sm.re[0][tid], HFC_BLOCK) : 0;
#if HFC_BATCH == 0
    // Inline: the pair body right after its test. (j = i has r = 0 and is
    // rejected by the test.)
    for (int q = 0; q < nr; ++q) {
        for (u32 j = sm.rs[q][tid], e = sm.re[q][tid]; j < e; ++j) {
            if (hfc_accept(p, g, ph, S, (int)j)) hfc_pair<true>(p, g, ph, S, A, (int)j);
        }
    }
#else
    int q = 0;
    u32 j = 0, e = 0;
    bool more = gas;
    while (__any_sync(0xffffffffu, more)) {
        int cnt = 0;
        while (more && cnt < HFC_BATCH) {
            if (j >= e) {
                if (q >= nr) { more = false; break; }
                j = sm.rs[q][tid];
                e = sm.re[q][tid];
                ++q;
            }
            if (hfc_accept(p, g, ph, S, (int)j)) sm.batch[cnt++][tid] = j;
            ++j;
        }
        for (int b = 0; b < cnt; ++b) hfc_pair<true>(p, g, ph, S, A, (int)sm.batch[b][tid]);
    }
#endif
}

// ---------------------------------------------------------------------
// HFC over the warp-row walk (RowCursor, walk_rows.cuh), for grids with no
// periodic axis (the stadium's).
//
// Lanes that walk alone waste most of their steps: in the per-lane walk
// each lane runs its own candidate loop (~50 instructions a candidate:
// the range bookkeeping, a 16-byte load, the test), and lanes of a warp
// have walks of different lengths, so a third of the steps are idle
// (bench/results/cpu-warp-model.md). In the
// row walk a candidate costs a lane ~13 instructions (a broadcast read
// and the test) and no lane idles while its group tests.
//
// Each lane keeps its accepted candidates in a list, and the pair body
// runs over the lists once at the end, or earlier where some list could
// overflow. A lane's neighbours come in the per-lane walk's order, so the
// sums match the CPU's term for term. List entries are 16 bits (RowTags).

// Entries a lane's list holds (u16 each). A tuning macro (src/tuning.rs
// KernelTuning).
#ifndef HFC_LIST
#error "HFC_LIST comes from src/tuning.rs (KernelTuning)"
#endif
#define HFC_WARPS (HFC_BLOCK / 32)

struct RowWalkSmem {
    unsigned short list[HFC_LIST][HFC_BLOCK];
    float4 tile[HFC_BLOCK];          // each warp's 32 candidates: x, y, z, h
    u32 chunk[HFC_WARPS][ROW_CHUNKS];  // RowTags' tables
};

// Tests the m candidates of the warp's tile `t` against this lane's
// particle and lists the accepted ones. VAR_H: h per particle (the tile's
// w), else every h is S.hi.
template <bool VAR_H>
__device__ __forceinline__ void hfc_rows_test(unsigned short* list, const HfcSelf& S, const float4* t,
                                              int m, u32 tag, int& cnt) {
    const int tid = threadIdx.x;
    const float lim_u = 4.0f * S.hi * S.hi;
    // The next free slot, stepped by a row of the list (an accepted
    // candidate then costs a store and an add).
    int slot = cnt * HFC_BLOCK + tid;
#pragma unroll 4
    for (int k = 0; k < m; ++k) {
        float4 c = t[k];
        float d0 = S.xi - c.x;
        float d1 = S.yi - c.y;
        float d2 = S.zi - c.z;
        float r2 = d0 * d0 + d1 * d1 + d2 * d2;
        float lim;
        if (VAR_H) {
            float hij = 0.5f * (S.hi + c.w);
            lim = 4.0f * hij * hij;
        } else {
            lim = lim_u;
        }
        // As hfc_accept: r < 2 h_ij and r > 0 (which also leaves out i).
        if (r2 < lim && r2 != 0.0f) {
            list[slot] = (unsigned short)(tag + (u32)k);
            slot += HFC_BLOCK;
        }
    }
    cnt = (slot - tid) / HFC_BLOCK;
}

__device__ __forceinline__ void hfc_walk_rows(const P& p, const Grid& g, const Phys& ph,
                                              const u32* __restrict__ cell_start, RowWalkSmem& sm,
                                              bool gas, const HfcSelf& S, HfcAcc& A) {
    const bool var_h = p.h != nullptr;
    unsigned short* const list = &sm.list[0][0];
    row_walk_lists<HFC_LIST, HFC_BLOCK>(
        g, cell_start, gas, S.xi, S.yi, S.zi, sm.tile, list, sm.chunk[threadIdx.x >> 5],
        make_float4(0.0f, 0.0f, 0.0f, 0.0f),
        [&](u32 j) {
            float4 q = ld4(p.x, (int)j);
            return make_float4(q.x, q.y, q.z, var_h ? __ldg(&p.h[j]) : 0.0f);
        },
        [&](const float4* t, int m, u32 tag, int& cnt) {
            if (var_h) hfc_rows_test<true>(list, S, t, m, tag, cnt);
            else hfc_rows_test<false>(list, S, t, m, tag, cnt);
        },
        [&](int j) { hfc_pair<false>(p, g, ph, S, A, j); });
}

union HfcSmem {
    LaneWalkSmem lanes;
    RowWalkSmem rows;
};

extern "C" __global__ void __launch_bounds__(HFC_BLOCK, HFC_MIN_BLOCKS)
hfc_rates(int n, P p, Grid g, Phys ph, const u32* __restrict__ cell_start) {
    __shared__ HfcSmem sm;
    const int tid = threadIdx.x;
    int i = blockIdx.x * blockDim.x + tid;
    int n_live = (int)cell_start[g.n_cells];
    bool live = i < n && i < n_live;
    u8 ki = live ? p.kind[i] : (u8)T_DEAD;
    // An inflow particle walks too in continuity mode, for its dρ/dt alone
    // (cpu/hfc.rs inflow_density_rate: the inlet imposes velocity, not ρ).
    const bool inflow_rho = live && ki == T_INFLOW && ph.continuity && ph.tunnel &&
                            inlet_reaches_gas(p.x[i], h_of(p, ph, i), ph.inflow_end_x);
    if (live && ki != T_GAS) {
        // Zero rates; a fixed particle's acc/drho/du slots hold its wall
        // velocities and are left alone.
        if (ki != T_FIXED) {
            st4(p.ax, i, make_float4(0.0f, 0.0f, 0.0f, 0.0f));  // ax ay az drho
            p.du[i] = 0.0f;
        }
        p.div_v[i] = 0.0f; p.shear[i] = 0.0f; p.vort[i] = 0.0f;
    }
    const bool gas = live && (ki == T_GAS || inflow_rho);
    // Lanes without work stay in the walks (they are steered by warp
    // votes), reading particle 0 harmlessly.
    if (!__any_sync(0xffffffffu, gas)) return;
    if (!gas) i = 0;
    HfcSelf S;
    hfc_self(p, ph, i, S);
    S.inflow = inflow_rho;
    HfcAcc A = {};
    const bool rows = ROW_WALK && !g.periodic[0] && !g.periodic[1] && !g.periodic[2];
    if (rows) hfc_walk_rows(p, g, ph, cell_start, sm.rows, gas, S, A);
    else hfc_walk_lanes(p, g, ph, cell_start, sm.lanes, gas, S, A);
    if (!gas) return;
    if (inflow_rho) {
        p.drho[i] = A.drho;
        return;
    }
    hfc_store(p, ph, i, S, A);
}
