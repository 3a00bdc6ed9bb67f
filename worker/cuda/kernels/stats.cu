// Turbulence statistics: one sample of the air velocity at every sample
// point, added to the point's running sums on the device
// (aerosph_sph::stats and stats/sampler.rs on the CPU, term for term).
//
// v(q) = Σ_j V_j W(|q − x_j|, h_j) v_j / Σ_j V_j W(|q − x_j|, h_j),
// V_j = m_j / ρ_j, over fluid particles (gas, inflow, outflow) of the 27
// cells around q in the CPU's order (z, y, x outer to inner): Shepard's
// normalised SPH interpolant with the solver's Wendland C2 kernel. Weights
// in f32 as the solver's, sums in f64. A point nobody reaches gets no
// sample. The words of a point (STATS_WORDS of them) are
// n, shift K (u, v, w, |U|), Σ(q − K), Σ(q − K)², Σ(u − Ku)(v − Kv): the
// shifted sums of Chan, Golub & LeVeque (1983), K = the first sample.
// One thread a point; it owns its words, so the result needs no atomics
// and is the same for any launch.

#include "walk_lane.cuh"
#include "physics/wendland.cuh"
#include "params.cuh"

#if !defined(STATS_WORDS) || !defined(STATS_N) || !defined(STATS_SHIFT) || !defined(STATS_SUM) || !defined(STATS_SUM_SQ) || !defined(STATS_SUM_UV)
#error "STATS_* come from aerosph_sph::stats (src/defines.rs)"
#endif

__device__ __forceinline__ bool stats_fluid(u8 k) {
    return k == T_GAS || k == T_INFLOW || k == T_OUTFLOW;
}

// The interpolated velocity at q; false where no fluid particle reaches it.
__device__ __forceinline__ bool stats_velocity(const P& p, const Grid& g, const Phys& ph,
                                               const u32* __restrict__ cell_start,
                                               float qx, float qy, float qz, double v[3]) {
    int hx = floor_div_coord(g, 0, qx), hy = floor_div_coord(g, 1, qy), hz = floor_div_coord(g, 2, qz);
    int x0, x1, x2, y0, y1, y2, z0, z1, z2;
    int nxc = axis_cells3(g, 0, hx, x0, x1, x2);
    int nyc = axis_cells3(g, 1, hy, y0, y1, y2);
    int nzc = axis_cells3(g, 2, hz, z0, z1, z2);
    double w_sum = 0.0, su = 0.0, sv = 0.0, sw = 0.0;
    for (int kz = 0; kz < nzc; ++kz) {
        int cz = kz == 0 ? z0 : (kz == 1 ? z1 : z2);
        for (int ky = 0; ky < nyc; ++ky) {
            int cy = ky == 0 ? y0 : (ky == 1 ? y1 : y2);
            int row = (cz * g.dims[1] + cy) * g.dims[0];
            for (int kx = 0; kx < nxc; ++kx) {
                int c = row + (kx == 0 ? x0 : (kx == 1 ? x1 : x2));
                u32 e = cell_start[c + 1];
                for (u32 j = cell_start[c]; j < e; ++j) {
                    if (!stats_fluid(p.kind[j])) continue;
                    float dx = min_image(g, 0, qx - p.x[j]);
                    float dy = min_image(g, 1, qy - p.y[j]);
                    float dz = min_image(g, 2, qz - p.z[j]);
                    float r2 = dx * dx + dy * dy + dz * dz;
                    float h = h_of(p, ph, (int)j);
                    if (!(r2 < 4.0f * h * h)) continue;
                    float w = p.mass[j] / p.rho[j] * kernel_w(sqrtf(r2), h);
                    double wd = (double)w;
                    w_sum += wd;
                    su += wd * (double)p.vx[j];
                    sv += wd * (double)p.vy[j];
                    sw += wd * (double)p.vz[j];
                }
            }
        }
    }
    if (!(w_sum > 0.0)) return false;
    v[0] = su / w_sum;
    v[1] = sv / w_sum;
    v[2] = sw / w_sum;
    return true;
}

extern "C" __global__ void stats_accumulate(int n_points, P p, Grid g, Phys ph,
                                            const u32* __restrict__ cell_start,
                                            const float* __restrict__ points,
                                            double* __restrict__ sums) {
    int i = blockIdx.x * blockDim.x + threadIdx.x;
    if (i >= n_points) return;
    double v[3];
    if (!stats_velocity(p, g, ph, cell_start, points[3 * i], points[3 * i + 1], points[3 * i + 2], v)) return;
    double q[4] = {v[0], v[1], v[2], sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])};
    double* w = sums + (long long)STATS_WORDS * i;
    if (w[STATS_N] == 0.0) {
        for (int k = 0; k < 4; ++k) w[STATS_SHIFT + k] = q[k];
    }
    double d[4];
    for (int k = 0; k < 4; ++k) d[k] = q[k] - w[STATS_SHIFT + k];
    for (int k = 0; k < 4; ++k) {
        w[STATS_SUM + k] += d[k];
        w[STATS_SUM_SQ + k] += d[k] * d[k];
    }
    w[STATS_SUM_UV] += d[0] * d[1];
    w[STATS_N] += 1.0;
}
