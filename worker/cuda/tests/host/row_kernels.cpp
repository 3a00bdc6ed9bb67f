// Host run of the real dc_walls and hfc_rates kernels (kernels/dc.cu and
// kernels/hfc.cu compiled as plain C++, each block of 128 threads run as
// 128 threads in 4 emulated warps), on a random state of gas, wall, inflow
// and outflow particles in a non-periodic grid. Built twice by
// tests/host_row_kernels.rs, with -DROW_WALK=0 and -DROW_WALK=1: the two
// walks sum every particle's neighbours in the same order, so every
// output must agree to the bit. Writes every device array after the two
// kernels to argv[1], and a summary line to stdout.
#include "cuda_shim.h"

#include <memory>

#include "../../kernels/dc.cu"
#include "../../kernels/hfc.cu"

static unsigned long long rng = 0x2545f4914f6cdd1dull;
static double uni() {
    rng ^= rng << 13; rng ^= rng >> 7; rng ^= rng << 17;
    return (double)(rng >> 11) / 9007199254740992.0;
}

int main(int argc, char** argv) {
    if (argc != 2) { fprintf(stderr, "usage: row_kernels OUT\n"); return 2; }
    const float h = 0.1f;
    Grid g;
    const int dims[3] = {9, 7, 6};
    for (int a = 0; a < 3; ++a) {
        g.origin[a] = -0.3f * (float)a;
        g.cell[a] = 2.0f * h;
        g.dims[a] = dims[a];
        g.periodic[a] = 0;
        g.length[a] = g.cell[a] * (float)dims[a];
    }
    g.n_cells = dims[0] * dims[1] * dims[2];
    const int n = 3000;
    // Positions: uniform, with a denser clump, and a few just outside the
    // box (clamped into edge cells by the grid).
    std::vector<float> px(n), py(n), pz(n);
    std::vector<u8> pk(n);
    for (int i = 0; i < n; ++i) {
        float* c[3] = {&px[i], &py[i], &pz[i]};
        bool clump = uni() < 0.3;
        for (int a = 0; a < 3; ++a) {
            double t = clump ? 0.4 + 0.2 * uni() : uni();
            double x = g.origin[a] + t * g.length[a];
            if (uni() < 0.01) x = g.origin[a] - 0.02 * uni();
            *c[a] = (float)x;
        }
        double r = uni();
        pk[i] = r < 0.78 ? T_GAS : r < 0.94 ? T_FIXED : r < 0.97 ? T_INFLOW : T_OUTFLOW;
    }
    // Counting sort by cell, as SP; every particle is live.
    std::vector<u32> cell(n), start(g.n_cells + 2, 0);
    for (int i = 0; i < n; ++i) { cell[i] = cell_of(g, px[i], py[i], pz[i]); start[cell[i] + 1]++; }
    for (int c = 0; c < g.n_cells; ++c) start[c + 1] += start[c];
    start[g.n_cells + 1] = start[g.n_cells];
    std::vector<u32> fill(start.begin(), start.begin() + g.n_cells);
    std::vector<int> order(n);
    for (int i = 0; i < n; ++i) order[fill[cell[i]]++] = i;

    // The device arrays: five groups of four, and the singles.
    std::vector<float> pos(4 * n), vel(4 * n), th(4 * n), aux(4 * n), rates(4 * n);
    std::vector<float> hx(n), hy(n), hz(n), rho_half(n), u_half(n), div_v(n), shear(n), vort(n), du(n);
    std::vector<u8> kind(n), flags(n);
    for (int k = 0; k < n; ++k) {
        int i = order[k];
        pos[4 * k] = px[i]; pos[4 * k + 1] = py[i]; pos[4 * k + 2] = pz[i];
        pos[4 * k + 3] = (float)(1.2e-3 * (0.9 + 0.2 * uni()));         // mass
        for (int a = 0; a < 3; ++a) vel[4 * k + a] = (float)(10.0 * (uni() - 0.5));
        float rho = (float)(1.2 * (0.97 + 0.06 * uni()));
        vel[4 * k + 3] = rho;
        float u = (float)(2.1e5 * (0.99 + 0.02 * uni()));
        th[4 * k] = (float)(200.0 * (uni() - 0.5));                    // p_pert
        th[4 * k + 1] = (float)(uni() < 0.5 ? 0.0 : uni());            // alpha
        th[4 * k + 2] = (float)sqrt(1.4 * 0.4 * u);                     // sound
        th[4 * k + 3] = u;
        aux[4 * k] = (float)uni();                                      // fb
        aux[4 * k + 1] = (float)(1.5e-5 * (1.0 + uni()));               // nu
        aux[4 * k + 2] = (float)(0.01 * (uni() - 0.5));                 // rho_pert
        u32 id = (u32)i;
        memcpy(&aux[4 * k + 3], &id, 4);
        kind[k] = pk[i];
        flags[k] = pk[i] == T_FIXED && uni() < 0.3 ? FLAG_SLIP_WALL : 0;
        for (int a = 0; a < 4; ++a) rates[4 * k + a] = (float)(uni() - 0.5);  // walls' velocities
        du[k] = (float)(uni() - 0.5);
        div_v[k] = (float)(uni() - 0.5); shear[k] = (float)uni(); vort[k] = (float)uni();
        hx[k] = hy[k] = hz[k] = rho_half[k] = u_half[k] = 0.0f;
    }
    P p;
    p.x = {&pos[0]}; p.y = {&pos[1]}; p.z = {&pos[2]}; p.mass = {&pos[3]};
    p.vx = {&vel[0]}; p.vy = {&vel[1]}; p.vz = {&vel[2]}; p.rho = {&vel[3]};
    p.p_pert = {&th[0]}; p.alpha = {&th[1]}; p.sound = {&th[2]}; p.u = {&th[3]};
    p.fb = {&aux[0]}; p.nu = {&aux[1]}; p.rho_pert = {&aux[2]}; p.id = {(u32*)&aux[3]};
    p.ax = {&rates[0]}; p.ay = {&rates[1]}; p.az = {&rates[2]}; p.drho = {&rates[3]};
    p.hx = hx.data(); p.hy = hy.data(); p.hz = hz.data();
    p.rho_half = rho_half.data(); p.u_half = u_half.data();
    p.h = nullptr;
    p.kind = kind.data(); p.flags = flags.data();
    p.div_v = div_v.data(); p.shear = shear.data(); p.vort = vort.data(); p.du = du.data();

    Phys ph;
    memset(&ph, 0, sizeof ph);
    ph.ref_t0 = 288.15; ph.ref_p0 = 101325.0; ph.ref_lapse = 0.0065; ph.ref_g = 9.81;
    ph.ref_ground_z = 0.0; ph.background_p = 101325.0; ph.r_specific = 287.05;
    ph.dt_max = 1e-3; ph.with_ref = 1; ph.continuity = 1; ph.balsara = 1; ph.viscous = 1;
    ph.g = 9.81f; ph.delta = 0.1f; ph.alpha_min = 0.1f; ph.alpha_max = 1.0f; ph.beta_ratio = 2.0f;
    ph.decay = 0.1f; ph.alpha_u = 0.1f; ph.nu_lam = 1.5e-5f; ph.cs_delta2 = 1e-4f;
    ph.h_factor = 1.3f; ph.h_const = h; ph.cfl = 0.25f; ph.force = 0.25f; ph.viscous_c = 0.125f;

    launch((n + WALL_BLOCK - 1) / WALL_BLOCK, WALL_BLOCK, [&] { dc_walls(n, p, g, ph, start.data()); });
    launch((n + HFC_BLOCK - 1) / HFC_BLOCK, HFC_BLOCK, [&] { hfc_rates(n, p, g, ph, start.data()); });

    int gas = 0, moved = 0, walls = 0;
    for (int k = 0; k < n; ++k) {
        if (kind[k] == T_GAS) { ++gas; if (rates[4 * k] != 0.0f && div_v[k] != 0.0f) ++moved; }
        if (kind[k] == T_FIXED) ++walls;
    }
    FILE* f = fopen(argv[1], "wb");
    if (!f) { perror(argv[1]); return 2; }
    for (auto* v : {&pos, &vel, &th, &aux, &rates}) fwrite(v->data(), 4, v->size(), f);
    for (auto* v : {&du, &div_v, &shear, &vort}) fwrite(v->data(), 4, v->size(), f);
    fclose(f);
    printf("ROW_WALK=%d: %d particles, %d gas (%d with rates), %d walls\n", ROW_WALK, n, gas, moved, walls);
    return 0;
}
