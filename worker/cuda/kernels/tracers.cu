// Passive tracers on the device, kept there between snapshots; mirrors
// aerosph-sph tracers/{rng,release,sample,advance}.rs line by line (Heun
// split around US: tr_sample between HFC and US, tr_predict after US).
// One thread per tracer (sample: in the order of their positions); each
// sums the air's cells around its point in CellGrid::for_point's order, so
// the Shepard sums round as on the CPU: by the warp-row walk where no axis
// is periodic (walk_rows.cuh, the lanes of a warp sharing each tile of
// candidates), else by the lane walk from the point.

#include "walk_lane.cuh"
#include "walk_rows.cuh"
#include "params.cuh"
#include "physics/wendland.cuh"

#if !defined(TR_WAITING) || !defined(TR_ACTIVE) || !defined(TR_DEPOSITED) || !defined(TR_LEFT)
#error "TR_* status codes come from aerosph_sph::tracers::status (src/defines.rs)"
#endif
#if !defined(TR_HEADING_PERIOD) || !defined(TR_STREAM_RELEASE) || !defined(TR_STREAM_WALK) || !defined(TR_STREAM_HEADING)
#error "TR_HEADING_PERIOD and TR_STREAM_* come from aerosph_sph::tracers (src/defines.rs)"
#endif
#if !defined(TR_UNSEEN_GAP_CELLS) || !defined(TR_GAP_SLACK)
#error "TR_UNSEEN_GAP_CELLS and TR_GAP_SLACK come from aerosph_sph::tracers (src/defines.rs)"
#endif
#if !defined(TR_BLOCK) || !defined(TR_LIST)
#error "TR_BLOCK and TR_LIST come from src/launch.rs (src/defines.rs)"
#endif

typedef unsigned short u16;

// One release (src/tracers.rs ReleaseArg).
struct TrRelease {
    double start_s, end_s;
    float min[3], max[3];
    float to_wind[2];
    float settling, active;
    u32 count, offset;
    int diffusion;
    int pad;
};

// The tracers' arrays: positions and slopes split per component.
struct TrState {
    float *x, *y, *z;
    float *sx, *sy, *sz;      // start (xₙ)
    float *kx, *ky, *kz;      // slope (k₁)
    float *age;
    u16 *release;
    u8 *status;
};

// What every tracer of a stage shares (src/tracers.rs TrStepArg).
struct TrStep {
    double time;
    double dt;                // the pending predictor's dt (0: none)
    u64 step;
    u32 seed;
    float deposit_radius;
};

__device__ __forceinline__ u32 tr_mix(u32 x) {
    x ^= x >> 16;
    x *= 0x7feb352du;
    x ^= x >> 15;
    x *= 0x846ca68bu;
    x ^= x >> 16;
    return x;
}

__device__ __forceinline__ u32 tr_hash(u32 seed, u32 id, u64 step, u32 stream) {
    u32 a = tr_mix(seed ^ 0x9e3779b9u);
    u32 b = tr_mix(a ^ id);
    u32 c = tr_mix(b ^ (u32)step);
    return tr_mix(c ^ (stream * 0x85ebca6bu));
}

__device__ __forceinline__ float tr_uniform(u32 h) {
    return (float)(h >> 8) * (1.0f / 16777216.0f);
}

__device__ __forceinline__ void tr_normal_pair(u32 h1, u32 h2, float& a, float& b) {
    float u1 = (float)((h1 >> 8) + 1u) * (1.0f / 16777216.0f);
    float r = sqrtf(-2.0f * logf(u1));
    float th = 2.0f * PI_F * tr_uniform(h2);
    a = r * cosf(th);
    b = r * sinf(th);
}

// Settling plus the active flight of the tracer's current leg.
__device__ __forceinline__ void tr_own_velocity(const TrRelease& r, u32 seed, u32 id, float age,
                                                float& wx, float& wy, float& wz) {
    wx = 0.0f; wy = 0.0f; wz = -r.settling;
    if (r.active > 0.0f) {
        u64 leg = (u64)floorf(age / TR_HEADING_PERIOD);
        float cz = 2.0f * tr_uniform(tr_hash(seed, id, leg, TR_STREAM_HEADING)) - 1.0f;
        float phi = 2.0f * PI_F * tr_uniform(tr_hash(seed, id, leg, TR_STREAM_HEADING + 1));
        float sz = sqrtf(fmaxf(1.0f - cz * cz, 0.0f));
        wx += r.active * sz * cosf(phi);
        wy += r.active * sz * sinf(phi);
        wz += r.active * cz;
    }
}

// The Shepard sums of the air at a point (tracers/sample.rs air_at) and
// the max-norm gap to the nearest fixed particle the walk met.
struct TrAir {
    float wsum, ax, ay, az, an;
    float gap;
};

__device__ __forceinline__ void tr_air_init(const Grid& g, TrAir& a) {
    a.wsum = 0.0f; a.ax = 0.0f; a.ay = 0.0f; a.az = 0.0f; a.an = 0.0f;
    a.gap = TR_UNSEEN_GAP_CELLS * fminf(g.cell[0], fminf(g.cell[1], g.cell[2]));
}

__device__ __forceinline__ void tr_air_gap(TrAir& a, float dx, float dy, float dz) {
    a.gap = fminf(a.gap, fmaxf(fabsf(dx), fmaxf(fabsf(dy), fabsf(dz))));
}

// Fluid neighbour j of the point, within its support (checked).
__device__ __forceinline__ void tr_air_add(const P& p, const Phys& ph, int j, float r2, float h, TrAir& a) {
    float w = p.mass[j] / p.rho[j] * kernel_w(sqrtf(r2), h);
    a.wsum += w;
    a.ax += w * p.vx[j];
    a.ay += w * p.vy[j];
    a.az += w * p.vz[j];
    a.an += w * ph.cs_delta2 * p.shear[j];
}

// The lane walk (any grid): fluid neighbours only.
__device__ __forceinline__ void tr_air_lane(const P& p, const Grid& g, const Phys& ph,
                                            const u32* __restrict__ cell_start,
                                            float x, float y, float z, TrAir& a) {
    for_neighbours(g, cell_start, x, y, z, [&](int j) {
        u8 k = p.kind[j];
        bool fixed = k == T_FIXED;
        if (!fixed && k != T_GAS && k != T_INFLOW && k != T_OUTFLOW) return;
        float dx = min_image(g, 0, x - p.x[j]);
        float dy = min_image(g, 1, y - p.y[j]);
        float dz = min_image(g, 2, z - p.z[j]);
        if (fixed) { tr_air_gap(a, dx, dy, dz); return; }
        float r2 = dx * dx + dy * dy + dz * dz;
        float h = h_of(p, ph, j);
        if (!(r2 < 4.0f * h * h)) return;
        tr_air_add(p, ph, j, r2, h, a);
    });
}

struct TrRowSmem {
    unsigned short list[TR_LIST][TR_BLOCK];
    float4 tile[TR_BLOCK];    // x, y, z, h of 32 candidates per warp
    u32 chunk[TR_BLOCK / 32][ROW_CHUNKS];  // RowTags' tables
};

// The row walk (grids with no periodic axis; min_image is the plain
// difference there): the tile's w is h for a fluid candidate, −1 for a
// fixed one (its gap is taken in the test), −2 else. The lists hold the
// fluid neighbours in support, summed in the lane walk's order. Called by
// the whole warp; `walk` says whether this lane's point is sampled.
__device__ __forceinline__ void tr_air_rows(const P& p, const Grid& g, const Phys& ph,
                                            const u32* __restrict__ cell_start, TrRowSmem& sm,
                                            bool walk, float x, float y, float z, TrAir& a) {
    unsigned short* const list = &sm.list[0][0];
    row_walk_lists<TR_LIST, TR_BLOCK>(
        g, cell_start, walk, x, y, z, sm.tile, list, sm.chunk[threadIdx.x >> 5],
        make_float4(0.0f, 0.0f, 0.0f, -2.0f),
        [&](u32 j) {
            float4 q = make_float4(p.x[j], p.y[j], p.z[j], -2.0f);
            u8 k = p.kind[j];
            if (k == T_GAS || k == T_INFLOW || k == T_OUTFLOW) q.w = h_of(p, ph, (int)j);
            else if (k == T_FIXED) q.w = -1.0f;
            return q;
        },
        [&](const float4* t, int m, u32 tag, int& cnt) {
            int slot = cnt * TR_BLOCK + (int)threadIdx.x;
            for (int k = 0; k < m; ++k) {
                float4 q = t[k];
                float dx = x - q.x, dy = y - q.y, dz = z - q.z;
                if (q.w == -1.0f) { tr_air_gap(a, dx, dy, dz); continue; }
                float r2 = dx * dx + dy * dy + dz * dz;
                if (q.w > 0.0f && r2 < 4.0f * q.w * q.w) {
                    list[slot] = (unsigned short)(tag + (u32)k);
                    slot += TR_BLOCK;
                }
            }
            cnt = (slot - (int)threadIdx.x) / TR_BLOCK;
        },
        [&](int j) {
            float dx = x - p.x[j], dy = y - p.y[j], dz = z - p.z[j];
            tr_air_add(p, ph, j, dx * dx + dy * dy + dz * dz, h_of(p, ph, j), a);
        });
}

// The air's velocity and ν_t from the sums (zero where no fluid reached).
__device__ __forceinline__ void tr_air_close(const TrAir& a, float& vx, float& vy, float& vz, float& nu) {
    if (a.wsum <= 0.0f) { vx = 0.0f; vy = 0.0f; vz = 0.0f; nu = 0.0f; return; }
    float inv = 1.0f / a.wsum;
    vx = a.ax * inv; vy = a.ay * inv; vz = a.az * inv; nu = a.an * inv;
}

// The cells along axis a that [x − r, x + r] meets: the first (wrapped
// on a periodic axis, clamped as cells hold the particles beyond the grid
// otherwise) and how many.
__device__ __forceinline__ int tr_axis_span(const Grid& g, int a, float x, float r, int& lo) {
    long long k0 = (long long)floorf((x - r - g.origin[a]) / g.cell[a]);
    long long k1 = (long long)floorf((x + r - g.origin[a]) / g.cell[a]);
    long long n = g.dims[a];
    if (g.periodic[a]) {
        long long m = k0 % n;
        lo = (int)(m < 0 ? m + n : m);
        return (int)(k1 - k0 + 1 < n ? k1 - k0 + 1 : n);
    }
    k0 = k0 < 0 ? 0 : (k0 > n - 1 ? n - 1 : k0);
    k1 = k1 < 0 ? 0 : (k1 > n - 1 ? n - 1 : k1);
    lo = (int)k0;
    return (int)(k1 - k0 + 1);
}

// Whether a fixed particle lies within the box of half-width `radius`
// around the point (sample.rs near_solid). Walks only the cells that box
// meets (the radius is under a cell): the answer is the 27-cell walk's,
// at a fraction of the reads.
__device__ __forceinline__ bool tr_near_solid(const P& p, const Grid& g,
                                              const u32* __restrict__ cell_start,
                                              float x, float y, float z, float radius) {
    int x0, y0, z0;
    int nx = tr_axis_span(g, 0, x, radius, x0);
    int ny = tr_axis_span(g, 1, y, radius, y0);
    int nz = tr_axis_span(g, 2, z, radius, z0);
    for (int kz = 0; kz < nz; ++kz) {
        int cz = (z0 + kz) % g.dims[2];
        for (int ky = 0; ky < ny; ++ky) {
            int cy = (y0 + ky) % g.dims[1];
            for (int kx = 0; kx < nx; ++kx) {
                int c = (cz * g.dims[1] + cy) * g.dims[0] + (x0 + kx) % g.dims[0];
                u32 e = __ldg(&cell_start[c + 1]);
                for (u32 j = __ldg(&cell_start[c]); j < e; ++j) {
                    if (p.kind[j] != T_FIXED) continue;
                    float dx = min_image(g, 0, x - p.x[j]);
                    float dy = min_image(g, 1, y - p.y[j]);
                    float dz = min_image(g, 2, z - p.z[j]);
                    if (fabsf(dx) < radius && fabsf(dy) < radius && fabsf(dz) < radius) return true;
                }
            }
        }
    }
    return false;
}

// advance.rs classify: wraps periodic axes in place. `clear`: the sample
// walk proved c farther than the radius from every fixed particle.
__device__ __forceinline__ u8 tr_classify(const P& p, const Grid& g, const Phys& ph, const TrStep& s,
                                          const u32* __restrict__ cell_start, float* c, bool clear) {
    for (int a = 0; a < 3; ++a) {
        if (ph.periodic[a]) {
            float l = ph.dmax[a] - ph.dmin[a];
            float t = fmodf(c[a] - ph.dmin[a], l);
            if (t < 0.0f) t += l;
            c[a] = ph.dmin[a] + t;
        } else if ((a < 2 && (c[a] < ph.dmin[a] || c[a] > ph.dmax[a])) || (a == 2 && c[a] > ph.dmax[a])) {
            return TR_LEFT;
        }
    }
    if (ph.tunnel && c[0] >= ph.outflow_start_x) return TR_LEFT;
    if ((!ph.periodic[2] && c[2] < ph.dmin[2]) ||
        (!clear && tr_near_solid(p, g, cell_start, c[0], c[1], c[2], s.deposit_radius)))
        return TR_DEPOSITED;
    return TR_ACTIVE;
}

__device__ __forceinline__ double tr_release_time(const TrRelease& r, u32 k) {
    if (r.count == 0) return r.start_s;
    return r.start_s + (r.end_s - r.start_s) * ((double)k + 0.5) / (double)r.count;
}

// Thread k takes tracer order[k] (src/tracers.rs sample_order: by
// the air's cell in row order, so a warp's walks share their rows).
extern "C" __global__ void __launch_bounds__(TR_BLOCK)
tr_sample(int n, TrState t, const TrRelease* __restrict__ rel, TrStep s,
          P p, Grid g, Phys ph, const u32* __restrict__ cell_start,
          const u32* __restrict__ order) {
    __shared__ TrRowSmem sm;
    const int k = blockIdx.x * blockDim.x + threadIdx.x;
    const bool rows = ROW_WALK && !g.periodic[0] && !g.periodic[1] && !g.periodic[2];
    int i = k < n ? (int)order[k] : 0;
    bool walk = false, correct = false;
    TrRelease r;
    if (k < n) {
        r = rel[t.release[i]];
        u8 st = t.status[i];
        correct = st == TR_ACTIVE && s.dt > 0.0;
        if (st == TR_WAITING && tr_release_time(r, (u32)i - r.offset) <= s.time) {
            walk = true;
            t.age[i] = 0.0f;
        } else {
            walk = st == TR_ACTIVE;
        }
    }
    // The row walk is steered by warp votes: lanes with nothing to sample
    // stay in it without a point of their own.
    if (!rows && !walk) return;
    if (rows && !__any_sync(0xffffffffu, walk)) return;
    const float x0 = walk ? t.x[i] : 0.0f, y0 = walk ? t.y[i] : 0.0f, z0 = walk ? t.z[i] : 0.0f;
    TrAir air;
    tr_air_init(g, air);
    if (rows) tr_air_rows(p, g, ph, cell_start, sm, walk, x0, y0, z0, air);
    else tr_air_lane(p, g, ph, cell_start, x0, y0, z0, air);
    if (!walk) return;
    float vx, vy, vz, nu;
    tr_air_close(air, vx, vy, vz, nu);
    float c[3] = {x0, y0, z0};
    if (correct) {
        float dt = (float)s.dt;
        float age = t.age[i];
        float wx, wy, wz;
        tr_own_velocity(r, s.seed, (u32)i, age, wx, wy, wz);
        float kick[3] = {0.0f, 0.0f, 0.0f};
        if (r.diffusion && nu > 0.0f) {
            float sd = sqrtf(2.0f * nu * dt);
            float a, b, cc, unused;
            tr_normal_pair(tr_hash(s.seed, (u32)i, s.step, TR_STREAM_WALK),
                           tr_hash(s.seed, (u32)i, s.step, TR_STREAM_WALK + 1), a, b);
            tr_normal_pair(tr_hash(s.seed, (u32)i, s.step, TR_STREAM_WALK + 2),
                           tr_hash(s.seed, (u32)i, s.step, TR_STREAM_WALK + 3), cc, unused);
            kick[0] = sd * a; kick[1] = sd * b; kick[2] = sd * cc;
        }
        c[0] = t.sx[i] + 0.5f * dt * (t.kx[i] + vx) + dt * wx + kick[0];
        c[1] = t.sy[i] + 0.5f * dt * (t.ky[i] + vy) + dt * wy + kick[1];
        c[2] = t.sz[i] + 0.5f * dt * (t.kz[i] + vz) + dt * wz + kick[2];
        t.age[i] = age + dt;
    }
    // sample.rs clear_of_solid, on the move before classify wraps c.
    float moved = fmaxf(fabsf(c[0] - x0), fmaxf(fabsf(c[1] - y0), fabsf(c[2] - z0)));
    bool clear = air.gap - moved > (1.0f + TR_GAP_SLACK) * s.deposit_radius;
    u8 next = tr_classify(p, g, ph, s, cell_start, c, clear);
    t.status[i] = next;
    if (next == TR_ACTIVE) {
        t.x[i] = c[0]; t.y[i] = c[1]; t.z[i] = c[2];
        t.sx[i] = c[0]; t.sy[i] = c[1]; t.sz[i] = c[2];
        t.kx[i] = vx; t.ky[i] = vy; t.kz[i] = vz;
    } else if (next == TR_DEPOSITED) {
        t.x[i] = t.sx[i]; t.y[i] = t.sy[i]; t.z[i] = t.sz[i];
    } else {
        t.x[i] = c[0]; t.y[i] = c[1]; t.z[i] = c[2];
    }
    if (!correct && next == TR_DEPOSITED) {
        t.sx[i] = t.x[i]; t.sy[i] = t.y[i]; t.sz[i] = t.z[i];
    }
}

extern "C" __global__ void tr_predict(int n, TrState t, const TrRelease* __restrict__ rel, u32 seed,
                                      float dt) {
    int i = blockIdx.x * blockDim.x + threadIdx.x;
    if (i >= n || t.status[i] != TR_ACTIVE) return;
    const TrRelease r = rel[t.release[i]];
    float wx, wy, wz;
    tr_own_velocity(r, seed, (u32)i, t.age[i], wx, wy, wz);
    t.x[i] = t.sx[i] + dt * (t.kx[i] + wx);
    t.y[i] = t.sy[i] + dt * (t.ky[i] + wy);
    t.z[i] = t.sz[i] + dt * (t.kz[i] + wz);
}
