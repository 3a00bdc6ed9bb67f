// US: kick-drift-kick integration, diagnostics, the adaptive step, the
// viscosity switch, smoothing lengths and the type transitions; mirrors
// aerosph-sph cpu/us.rs. Two launches with diag_finalize between them:
// the opening kick needs the step, a minimum over all particles. The step
// never leaves the device: the next launch reads it from DiagResult.

#include "reductions.cuh"
#include "params.cuh"
#include "physics/eos.cuh"
#include "physics/inlet.cuh"
#include "physics/sps.cuh"
#include "physics/switch.cuh"
#include "physics/timestep.cuh"

// Closing half kick of the previous step (when there is one), then this
// particle's share of the diagnostics and of the step limits.
extern "C" __global__ void __launch_bounds__(RED_THREADS)
us_close_reduce(int n, P p, Phys ph, int closing, const DiagResult* __restrict__ res,
                Partial* __restrict__ partials) {
    __shared__ double s_sum[8][RED_THREADS / 32];
    __shared__ double s_max[RED_THREADS / 32];
    __shared__ double s_mach[RED_THREADS / 32];
    __shared__ double s_dt[RED_THREADS / 32];
    __shared__ u64 s_idx[RED_THREADS / 32];
    __shared__ u64 s_dti[RED_THREADS / 32];
    __shared__ u64 s_cnt[5][RED_THREADS / 32];
    float half = closing ? (float)(0.5 * res->dt) : 0.0f;  // the previous step
    double g = (double)ph.g;
    double sum[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    double max_speed = 0.0, max_mach = 0.0, dtmin = __longlong_as_double(0x7ff0000000000000LL);
    u64 max_index = 0, dt_index = 0;
    u64 cnt[5] = {0, 0, 0, 0, 0};
    for (int i = blockIdx.x * blockDim.x + threadIdx.x; i < n; i += gridDim.x * blockDim.x) {
        u8 k = p.kind[i];
        if (closing && k == T_GAS) {
            p.vx[i] = p.hx[i] + half * p.ax[i];
            p.vy[i] = p.hy[i] + half * p.ay[i];
            p.vz[i] = p.hz[i] + half * p.az[i];
            p.u[i] = p.u_half[i] + half * p.du[i];
            if (ph.continuity) p.rho[i] = p.rho_half[i] + half * p.drho[i];
        }
        // Indexed by type (cnt in local memory): comparing against each
        // type keeps it in registers but is slower
        // (bench/results/gpu-2026-12-13-h100-us-counts).
        cnt[k < 5 ? k : 4] += 1;
        if (k == T_FIXED || k == T_DEAD) continue;
        double m = (double)p.mass[i];
        float v0 = p.vx[i], v1 = p.vy[i], v2 = p.vz[i];
        double v2s = (double)v0 * (double)v0 + (double)v1 * (double)v1 + (double)v2 * (double)v2;
        sum[0] += m;
        sum[2] += m * (double)v0;
        sum[3] += m * (double)v1;
        sum[4] += m * (double)v2;
        sum[5] += 0.5 * m * v2s;
        sum[6] += m * (double)p.u[i];
        sum[7] += m * g * (double)p.z[i];
        if (k != T_GAS) continue;
        sum[1] += m;
        double speed = sqrt(v2s);
        if (speed > max_speed) { max_speed = speed; max_index = (u64)i; }
        double c = (double)p.sound[i];
        if (c > 0.0) max_mach = fmax(max_mach, speed / c);
        double h = (double)h_of(p, ph, i);
        double a0 = p.ax[i], a1 = p.ay[i], a2 = p.az[i];
        double amag = sqrt(a0 * a0 + a1 * a1 + a2 * a2);
        double nu = (double)sps_nu(ph.nu_lam, ph.cs_delta2, p.shear[i]);
        double dt = timestep_limit(ph, h, c, (double)p.alpha[i], speed, amag, nu);
        if (dt < dtmin) { dtmin = dt; dt_index = (u64)i; }
    }
    // Warp, then block: fixed shapes, so the order of the sums is fixed.
    int lane = threadIdx.x & 31, warp = threadIdx.x >> 5;
    for (int o = 16; o > 0; o >>= 1) {
        for (int q = 0; q < 8; ++q) sum[q] += __shfl_down_sync(0xffffffffu, sum[q], o);
        double ms = __shfl_down_sync(0xffffffffu, max_speed, o);
        u64 mi = __shfl_down_sync(0xffffffffu, max_index, o);
        if (ms > max_speed || (ms == max_speed && ms > 0.0 && mi < max_index)) { max_speed = ms; max_index = mi; }
        max_mach = fmax(max_mach, __shfl_down_sync(0xffffffffu, max_mach, o));
        double od = __shfl_down_sync(0xffffffffu, dtmin, o);
        u64 oi = __shfl_down_sync(0xffffffffu, dt_index, o);
        if (od < dtmin || (od == dtmin && oi < dt_index)) { dtmin = od; dt_index = oi; }
        for (int q = 0; q < 5; ++q) cnt[q] += __shfl_down_sync(0xffffffffu, cnt[q], o);
    }
    if (lane == 0) {
        for (int q = 0; q < 8; ++q) s_sum[q][warp] = sum[q];
        s_max[warp] = max_speed; s_idx[warp] = max_index;
        s_mach[warp] = max_mach; s_dt[warp] = dtmin; s_dti[warp] = dt_index;
        for (int q = 0; q < 5; ++q) s_cnt[q][warp] = cnt[q];
    }
    __syncthreads();
    if (threadIdx.x == 0) {
        Partial out;
        for (int q = 0; q < 8; ++q) out.sum[q] = 0.0;
        out.max_speed = 0.0; out.max_index = 0; out.max_mach = 0.0;
        out.dt = __longlong_as_double(0x7ff0000000000000LL);
        out.dt_index = 0;
        for (int q = 0; q < 5; ++q) out.counts[q] = 0;
        for (int w = 0; w < RED_THREADS / 32; ++w) {
            for (int q = 0; q < 8; ++q) out.sum[q] += s_sum[q][w];
            if (s_max[w] > out.max_speed) { out.max_speed = s_max[w]; out.max_index = s_idx[w]; }
            out.max_mach = fmax(out.max_mach, s_mach[w]);
            if (s_dt[w] < out.dt) { out.dt = s_dt[w]; out.dt_index = s_dti[w]; }
            for (int q = 0; q < 5; ++q) out.counts[q] += s_cnt[q][w];
        }
        partials[blockIdx.x] = out;
    }
}

// Opening half kick with the new step, drift, predicted velocity, switch,
// smoothing length, non-finite check, type transitions and periodic wrap.
extern "C" __global__ void us_open(int n, P p, Phys ph, DiagResult* __restrict__ res) {
    int i = blockIdx.x * blockDim.x + threadIdx.x;
    if (i >= n) return;
    u8 k = p.kind[i];
    if (k != T_GAS && k != T_INFLOW && k != T_OUTFLOW) return;
    float dtf = (float)res->dt;
    float half = 0.5f * dtf;
    float x0 = p.x[i], x1 = p.y[i], x2 = p.z[i];
    if (k == T_GAS) {
        float a0 = p.ax[i], a1 = p.ay[i], a2 = p.az[i];
        float vh0 = p.vx[i] + half * a0;
        float vh1 = p.vy[i] + half * a1;
        float vh2 = p.vz[i] + half * a2;
        p.hx[i] = vh0; p.hy[i] = vh1; p.hz[i] = vh2;
        x0 += dtf * vh0; x1 += dtf * vh1; x2 += dtf * vh2;
        float v0 = vh0 + half * a0, v1 = vh1 + half * a1, v2 = vh2 + half * a2;
        float dui = p.du[i];
        float uh = p.u[i] + half * dui;
        p.u_half[i] = uh;
        float u = fmaxf(uh + half * dui, 0.0f);
        p.u[i] = u;
        float rho = p.rho[i];
        if (ph.continuity) {
            float dr = p.drho[i];
            float rh = rho + half * dr;
            p.rho_half[i] = rh;
            rho = rh + half * dr;
            p.rho[i] = rho;
        }
        float hi = h_of(p, ph, i);
        if (ph.alpha_max > 0.0f) {
            p.alpha[i] = switch_alpha(ph, p.alpha[i], hi, p.sound[i], p.div_v[i], dtf);
        } else {
            p.alpha[i] = 0.0f;
        }
        if (ph.adapt_h && rho > 0.0f && p.h) {
            hi = ph.h_factor * cbrtf(p.mass[i] / rho);
            p.h[i] = hi;
        }
        bool ok = isfinite(x0) && isfinite(x1) && isfinite(x2) && isfinite(v0) &&
                  isfinite(v1) && isfinite(v2) && isfinite(rho) && rho > 0.0f &&
                  isfinite(u) && isfinite(hi);
        if (!ok) atomicMin(&res->non_finite, (u32)i);
        if (ph.tunnel && x0 >= ph.outflow_start_x) {
            k = T_OUTFLOW;
            v0 = vh0; v1 = vh1; v2 = vh2;
        }
        p.vx[i] = v0; p.vy[i] = v1; p.vz[i] = v2;
    } else {
        if (k == T_INFLOW && ph.continuity) {
            // cpu/us.rs inflow_density (physics/inlet.cuh).
            float rho = p.rho[i];
            float rho0 = rho;
            if (ph.with_ref) {
                double p0, r0;
                reference_at(ph, x2, &p0, &r0);
                rho0 = (float)r0;
            }
            rho = inlet_density_step(rho, p.drho[i], rho0, ph.inlet_relax_rate, dtf);
            p.rho[i] = rho;
            p.rho_half[i] = rho;
        }
        float v0 = p.vx[i], v1 = p.vy[i], v2 = p.vz[i];
        x0 += dtf * v0; x1 += dtf * v1; x2 += dtf * v2;
        if (k == T_INFLOW && ph.tunnel && x0 >= ph.inflow_end_x) {
            k = T_GAS;
            p.hx[i] = v0; p.hy[i] = v1; p.hz[i] = v2;
            p.alpha[i] = ph.alpha_min;
        }
    }
    u8 kind_now = k;
    float xs[3] = {x0, x1, x2};
#pragma unroll
    for (int c = 0; c < 3; ++c) {
        float xc = xs[c];
        if (ph.periodic[c]) {
            float l = ph.dmax[c] - ph.dmin[c];
            if (xc >= ph.dmax[c]) xs[c] = xc - l;
            else if (xc < ph.dmin[c]) xs[c] = xc + l;
        } else if (kind_now != T_INFLOW && (xc > ph.dmax[c] || xc < ph.dmin[c])) {
            k = T_DEAD;
        }
    }
    p.x[i] = xs[0]; p.y[i] = xs[1]; p.z[i] = xs[2];
    p.kind[i] = k;
}
