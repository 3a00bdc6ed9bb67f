// DC: summation density (Summation mode, gas), the equation of state with
// the hydrostatic perturbation, and the fixed particles' state extrapolated
// from the moving ones (Adami, Hu & Adams 2012, for p − p₀(z)); mirrors
// aerosph-sph cpu/dc.rs. Also caches what HFC reads of each neighbour and
// would otherwise race with (HFC rewrites ∇·v, |∇×v| and |S| in place):
// the Balsara factor and ν of every moving particle.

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
    double pr = (1.4 - 1.0) * rho * (double)p.u[i];
    double p0, rho0;
    reference_at(ph, zi, &p0, &rho0);
    double c = sqrt(1.4 * fmax(pr, 0.0) / rho);
    float sound = (float)c;
    p.p_pert[i] = (float)(pr - p0);
    p.rho_pert[i] = (float)(rho - rho0);
    p.sound[i] = sound;
    float fb = 1.0f;
    if (ph.balsara) {
        float dv = fabsf(p.div_v[i]);
        float eps = 1e-4f * sound / hi;
        fb = dv / (dv + p.vort[i] + eps);
    }
    p.fb[i] = fb;
    p.nu[i] = ph.nu_lam + ph.cs_delta2 * p.shear[i];
}

// Components of a free-slip wall's unit normal below this are dropped
// (cpu/dc.rs SLIP_NORMAL_SNAP).
#define SLIP_NORMAL_SNAP 0.2f

// A wall's sums over its moving neighbours (cpu/dc.rs).
struct WallAcc {
    float sum_w, sum_p, sum_u;
    float sv0, sv1, sv2;
    float gc0, gc1, gc2;
};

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
    float r = sqrtf(r2);
    float wk = kernel_w(r, hij);
    float hydro = (ph.with_ref ? p.rho_pert[j] : vj.w) * (-ph.g * d2);
    a.sum_w += wk;
    a.sum_p += (tj.x + hydro) * wk;
    a.sum_u += tj.w * wk;
    a.sv0 += vj.x * wk;
    a.sv1 += vj.y * wk;
    a.sv2 += vj.z * wk;
    float f = kernel_grad_factor(r, hij) * pj.w / vj.w;
    a.gc0 += d0 * f;
    a.gc1 += d1 * f;
    a.gc2 += d2 * f;
}

// Threads per block of dc_walls: must match its launch in src/backend.rs.
#define WALL_BLOCK 128
// Entries a wall lane's list holds (u16 each): a wall has moving
// neighbours on one side only, ~half a gas particle's.
#ifndef WALL_LIST
#define WALL_LIST 64
#endif

struct WallRowSmem {
    unsigned short list[WALL_LIST][WALL_BLOCK];
    float4 tile[WALL_BLOCK];    // x, y, z, h of 32 candidates per warp
    u32 chunk[WALL_BLOCK / 32][ROW_CHUNKS];  // RowTags' tables
};

// The walls' walk over the warp-row walk (RowCursor, common.cuh), for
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
    float sum_w = a.sum_w, sum_p = a.sum_p, sum_u = a.sum_u;
    float sv0 = a.sv0, sv1 = a.sv1, sv2 = a.sv2;
    float gc0 = a.gc0, gc1 = a.gc1, gc2 = a.gc2;
    float vw0 = p.vx[w], vw1 = p.vy[w], vw2 = p.vz[w];
    double p0, rho0;
    reference_at(ph, zw, &p0, &rho0);
    float wv0, wv1, wv2, vv0, vv1, vv2;
    if (sum_w > 0.0f) {
        double p_pert = (double)(sum_p / sum_w);
        double u = (double)(sum_u / sum_w);
        double pr = fmax(p0 + p_pert, 0.0);
        double rho = u > 0.0 ? fmax(pr / ((1.4 - 1.0) * u), 1e-12) : (double)p.rho[w];
        double c = sqrt(1.4 * pr / rho);
        float vt0 = sv0 / sum_w, vt1 = sv1 / sum_w, vt2 = sv2 / sum_w;
        if (p.flags[w] & FLAG_SLIP_WALL) {
            // Normal: gradient of the gas colour, pointing into the gas,
            // snapped to the axes (components below SLIP_NORMAL_SNAP dropped).
            float gn = sqrtf(gc0 * gc0 + gc1 * gc1 + gc2 * gc2);
            float n0 = 0.0f, n1 = 0.0f, n2 = 0.0f;
            if (gn > 0.0f) {
                float c0 = gc0 / gn, c1 = gc1 / gn, c2 = gc2 / gn;
                n0 = fabsf(c0) < SLIP_NORMAL_SNAP ? 0.0f : c0;
                n1 = fabsf(c1) < SLIP_NORMAL_SNAP ? 0.0f : c1;
                n2 = fabsf(c2) < SLIP_NORMAL_SNAP ? 0.0f : c2;
            }
            float ln = sqrtf(n0 * n0 + n1 * n1 + n2 * n2);
            float v0 = vt0, v1 = vt1, v2 = vt2;
            if (ln > 0.0f) {
                n0 = n0 / ln; n1 = n1 / ln; n2 = n2 / ln;
                float vn = v0 * n0 + v1 * n1 + v2 * n2;
                float wn = vw0 * n0 + vw1 * n1 + vw2 * n2;
                v0 += (wn - vn) * n0;
                v1 += (wn - vn) * n1;
                v2 += (wn - vn) * n2;
            }
            wv0 = v0; wv1 = v1; wv2 = v2;
            vv0 = v0; vv1 = v1; vv2 = v2;
        } else {
            wv0 = vw0; wv1 = vw1; wv2 = vw2;
            vv0 = 2.0f * vw0 - vt0;
            vv1 = 2.0f * vw1 - vt1;
            vv2 = 2.0f * vw2 - vt2;
        }
        p.p_pert[w] = (float)(pr - p0);
        p.rho[w] = (float)rho;
        p.rho_pert[w] = (float)(rho - rho0);
        p.u[w] = (float)u;
        p.sound[w] = (float)c;
    } else {
        // No gas in reach: the wall rests at the reference state.
        float pr;
        if (ph.with_ref) {
            p.p_pert[w] = 0.0f;
            p.rho_pert[w] = 0.0f;
            pr = (float)p0;
        } else {
            pr = p.p_pert[w] + (float)p0;  // p_pert = p − background
        }
        p.sound[w] = sqrtf(1.4f * fmaxf(pr, 0.0f) / p.rho[w]);
        wv0 = vw0; wv1 = vw1; wv2 = vw2;
        vv0 = vw0; vv1 = vw1; vv2 = vw2;
    }
    // Fixed particles' rate slots carry the wall velocities (src/state.rs).
    p.ax[w] = wv0; p.ay[w] = wv1; p.az[w] = wv2;
    p.drho[w] = vv0; p.du[w] = vv1; p.fb[w] = vv2;
}
