// The ventilation devices (aerosph_sph::devices; CPU: cpu/devices.rs):
// fan_apply adds the fans' acceleration after hfc_rates; sink_take, before
// BC, turns the first `count` gas particles (lowest indices, as the CPU)
// inside an aspirator's box dead. Boxes travel as kernel parameters.

#include "layout.cuh"
#include "reductions.cuh"
#include "physics/fan.cuh"

#if !defined(MAX_FANS) || !defined(SINK_THREADS)
#error "MAX_FANS and SINK_THREADS come from aerosph_sph::devices and src/devices.rs (src/defines.rs)"
#endif

struct FanBox {
    float min[3], max[3];
    float vel[3];
    float inv_tau;
};

struct Fans {
    FanBox f[MAX_FANS];
    int n, pad;
};

struct SinkBox {
    float min[3], max[3];
};

struct SinkTotal {
    u64 count;
    double volume;      // Σ m/ρ of the particles taken, m³
};

// min ≤ p < max on every axis (aerosph_sph::devices::Region::contains).
__device__ __forceinline__ bool in_box(const float mn[3], const float mx[3], float x, float y,
                                       float z) {
    return x >= mn[0] && x < mx[0] && y >= mn[1] && y < mx[1] && z >= mn[2] && z < mx[2];
}

extern "C" __global__ void fan_apply(int n, P p, Fans fans) {
    int i = blockIdx.x * blockDim.x + threadIdx.x;
    if (i >= n || p.kind[i] != T_GAS) return;
    const float x = p.x[i], y = p.y[i], z = p.z[i];
    const float vx = p.vx[i], vy = p.vy[i], vz = p.vz[i];
    float ax = p.ax[i], ay = p.ay[i], az = p.az[i];
    for (int k = 0; k < fans.n; ++k) {
        const FanBox& f = fans.f[k];
        if (in_box(f.min, f.max, x, y, z)) fan_accelerate(f.vel, f.inv_tau, vx, vy, vz, ax, ay, az);
    }
    p.ax[i] = ax;
    p.ay[i] = ay;
    p.az[i] = az;
}

// One block of SINK_THREADS walks the particles a tile at a time; each
// candidate's rank in index order is the count before its tile, its
// warp's offset in the tile and its lane's in the warp's ballot, so the
// ones taken are the CPU's. Stops at the tile that fills the count.
extern "C" __global__ void sink_take(int n, P p, SinkBox b, u32 count,
                                     SinkTotal* __restrict__ total) {
    const int nw = SINK_THREADS / 32;
    __shared__ u32 warp_n[SINK_THREADS / 32];
    __shared__ double warp_v[SINK_THREADS / 32];
    const int lane = threadIdx.x & 31, w = threadIdx.x >> 5;
    u32 taken = 0;
    double vol = 0.0;
    for (int base = 0; base < n && taken < count; base += SINK_THREADS) {
        const int i = base + (int)threadIdx.x;
        const bool cand = i < n && p.kind[i] == T_GAS && in_box(b.min, b.max, p.x[i], p.y[i], p.z[i]);
        const u32 ballot = __ballot_sync(0xffffffffu, cand);
        if (lane == 0) warp_n[w] = (u32)__popc(ballot);
        __syncthreads();
        u32 rank = taken + (u32)__popc(ballot & ((1u << lane) - 1u));
        u32 tile = 0;
        for (int k = 0; k < nw; ++k) {
            if (k < w) rank += warp_n[k];
            tile += warp_n[k];
        }
        if (cand && rank < count) {
            p.kind[i] = T_DEAD;
            vol += (double)p.mass[i] / (double)p.rho[i];
        }
        taken += tile;
        __syncthreads();    // warp_n is rewritten by the next tile
    }
    vol = warp_sum_d(vol);
    if (lane == 0) warp_v[w] = vol;
    __syncthreads();
    if (threadIdx.x == 0) {
        double s = 0.0;
        for (int k = 0; k < nw; ++k) s += warp_v[k];
        total->count += taken < count ? taken : count;
        total->volume += s;
    }
}
