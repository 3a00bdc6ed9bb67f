// DC: summation density (Summation mode, gas), the equation of state with
// the hydrostatic perturbation, and the fixed particles' state extrapolated
// from the moving ones; mirrors aerosph-sph cpu/dc.rs. Also caches what HFC
// reads of each neighbour and would otherwise race with (HFC rewrites
// ∇·v, |∇×v| and |S| in place): the Balsara factor and ν of every moving
// particle.

#include "walk_rows.cuh"
#include "physics/eos.cuh"
#include "physics/sps.cuh"
#include "physics/viscosity.cuh"
#include "physics/wall.cuh"
#include "physics/wendland.cuh"

extern "C" __global__ void dc_eos(int n, P p, Grid g, Phys ph,
                                  const u32* __restrict__ cell_start) {
    int i = blockIdx.x * blockDim.x + threadIdx.x;
    int n_live = (int)cell_start[g.n_cells];
    if (i >= n || i >= n_live) return;
    u8 k = p.kind[i];
    if (k == T_FIXED) return;
    float xi = p.x[i], yi = p.y[i], zi = p.z[i];
    float hi = h_of(p, ph, i);
    if (ph.summation && k == T_GAS) {
        float sum = 0.0f;
        for_neighbours(g, cell_start, xi, yi, zi, [&](int j) {
            float hij = 0.5f * (hi + h_of(p, ph, j));
            // x, y, z, mass in one load (this kernel writes none of them).
            float4 pj = ld4(p.x, j);
            float dx = min_image(g, 0, xi - pj.x);
            float dy = min_image(g, 1, yi - pj.y);
            float dz = min_image(g, 2, zi - pj.z);
            float r2 = dx * dx + dy * dy + dz * dz;
            if (r2 < 4.0f * hij * hij) sum += pj.w * kernel_w(sqrtf(r2), hij);
        });
        p.rho[i] = sum;
    }
    double rho = (double)p.rho[i];
    double pr = eos_pressure(rho, (double)p.u[i]);
    double p0, rho0;
    reference_at(ph, zi, &p0, &rho0);
    double c = eos_sound(fmax(pr, 0.0), rho);
    float sound = (float)c;
    p.p_pert[i] = eos_perturbation(pr, p0);
    p.rho_pert[i] = eos_perturbation(rho, rho0);
    p.sound[i] = sound;
    float fb = 1.0f;
    if (ph.balsara) fb = balsara_factor(p.div_v[i], p.vort[i], sound, hi);
    p.fb[i] = fb;
    p.nu[i] = sps_nu(ph.nu_lam, ph.cs_delta2, p.shear[i]);
}

// The terms of one candidate j of wall w (nothing unless j is a moving
// particle within the support).
__device__ __forceinline__ void wall_pair(const P& p, const Grid& g, const Phys& ph,
                                          float xw, float yw, float zw, float hw, WallAcc& a, int j) {
    u8 kj = p.kind[j];
    if (kj == T_FIXED || kj == T_DEAD) return;
    float hij = 0.5f * (hw + h_of(p, ph, j));
    float4 pj = ld4(p.x, j);    // x, y, z, mass: not written here
    float d0 = min_image(g, 0, xw - pj.x);
    float d1 = min_image(g, 1, yw - pj.y);
    float d2 = min_image(g, 2, zw - pj.z);
    float r2 = d0 * d0 + d1 * d1 + d2 * d2;
    if (r2 >= 4.0f * hij * hij) return;
    // This kernel writes the walls' rho, p_pert, rho_pert, u and sound
    // (in the same groups), so a gas neighbour's are read coherently.
    float4 vj = ld4_plain(p.vx, j);     // vx, vy, vz, rho
    float4 tj = ld4_plain(p.p_pert, j); // p_pert, alpha, sound, u
    wall_accumulate(p, ph, j, sqrtf(r2), hij, d0, d1, d2, pj.w, vj, tj, a);
}

// Threads per block of dc_walls (src/launch.rs, passed by src/defines.rs,
// so that the launch and the shared memory below agree).
#ifndef WALL_BLOCK
#error "WALL_BLOCK comes from src/launch.rs (src/defines.rs)"
#endif
// Entries a wall lane's list holds (u16 each): a wall has moving
// neighbours on one side only, ~half a gas particle's. A tuning macro
// (src/tuning.rs KernelTuning).
#ifndef WALL_LIST
#error "WALL_LIST comes from src/tuning.rs (KernelTuning)"
#endif

struct WallRowSmem {
    unsigned short list[WALL_LIST][WALL_BLOCK];
    float4 tile[WALL_BLOCK];    // x, y, z, h of 32 candidates per warp
    u32 chunk[WALL_BLOCK / 32][ROW_CHUNKS];  // RowTags' tables
};

// The walls' walk over the warp-row walk (RowCursor, walk_rows.cuh), for
// grids with no periodic axis. Fixed particles are a sixth of the
// stadium's and spread over most warps, so in the per-lane walk a few wall
// lanes cost their warp a whole walk each; here the wall lanes of a row
// group test each candidate tile together, list the moving neighbours
// (the tile's h is negative for a fixed or dead candidate, which fails the
// test) and run the terms over the lists, in the per-lane walk's order.
__device__ __forceinline__ void wall_walk_rows(const P& p, const Grid& g, const Phys& ph,
                                               const u32* __restrict__ cell_start, WallRowSmem& sm,
                                               bool wall, float xw, float yw, float zw, float hw, WallAcc& a) {
    unsigned short* const list = &sm.list[0][0];
    row_walk_lists<WALL_LIST, WALL_BLOCK>(
        g, cell_start, wall, xw, yw, zw, sm.tile, list, sm.chunk[threadIdx.x >> 5],
        make_float4(0.0f, 0.0f, 0.0f, -1.0f),
        [&](u32 j) {
            float4 q = ld4(p.x, (int)j);
            u8 kj = p.kind[j];
            bool moving = kj != T_FIXED && kj != T_DEAD;
            return make_float4(q.x, q.y, q.z, moving ? h_of(p, ph, (int)j) : -1.0f);
        },
        [&](const float4* t, int m, u32 tag, int& cnt) {
            int slot = cnt * WALL_BLOCK + (int)threadIdx.x;
#pragma unroll 4
            for (int k = 0; k < m; ++k) {
                float4 q = t[k];
                float hij = 0.5f * (hw + q.w);
                float d0 = xw - q.x, d1 = yw - q.y, d2 = zw - q.z;
                float r2 = d0 * d0 + d1 * d1 + d2 * d2;
                // As wall_pair's test (a candidate that is not moving has
                // h = −1 here).
                if (q.w >= 0.0f && r2 < 4.0f * hij * hij) {
                    list[slot] = (unsigned short)(tag + (u32)k);
                    slot += WALL_BLOCK;
                }
            }
            cnt = (slot - (int)threadIdx.x) / WALL_BLOCK;
        },
        [&](int j) { wall_pair(p, g, ph, xw, yw, zw, hw, a, j); });
}

extern "C" __global__ void __launch_bounds__(WALL_BLOCK)
dc_walls(int n, P p, Grid g, Phys ph, const u32* __restrict__ cell_start) {
    __shared__ WallRowSmem sm;
    int w = blockIdx.x * blockDim.x + threadIdx.x;
    int n_live = (int)cell_start[g.n_cells];
    const bool wall = w < n && w < n_live && p.kind[w] == T_FIXED;
    const bool rows = ROW_WALK && !g.periodic[0] && !g.periodic[1] && !g.periodic[2];
    // The row walk is steered by warp votes: lanes without a wall stay in
    // it (reading particle 0 harmlessly).
    if (!rows && !wall) return;
    if (rows && !__any_sync(0xffffffffu, wall)) return;
    if (!wall) w = 0;
    float xw = p.x[w], yw = p.y[w], zw = p.z[w];
    float hw = h_of(p, ph, w);
    WallAcc a = {};
    if (rows) {
        wall_walk_rows(p, g, ph, cell_start, sm, wall, xw, yw, zw, hw, a);
        if (!wall) return;
    } else {
        for_neighbours(g, cell_start, xw, yw, zw, [&](int j) { wall_pair(p, g, ph, xw, yw, zw, hw, a, j); });
    }
    wall_extrapolate(p, ph, w, zw, a);
}
