// Shared by every kernel family (prepended by the Rust loader; NVRTC runs
// with no include path, so nothing here may #include system headers).
// Every formula mirrors aerosph-sph's CPU backend (worker/sph/src/cpu/*.rs),
// operation for operation where the rounding matters, so that the two can be
// compared stage by stage.

typedef unsigned int u32;
typedef unsigned char u8;
typedef unsigned long long u64;

// Particle types, as aerosph_sph::state::ParticleType (u8).
#define T_GAS 0
#define T_FIXED 1
#define T_INFLOW 2
#define T_OUTFLOW 3
#define T_DEAD 4
#define FLAG_SLIP_WALL 1

#define PI_F 3.14159265358979323846f

// The cell grid of SP, exactly as aerosph_sph::grid::CellGrid configures it.
struct Grid {
    float origin[3];
    float cell[3];      // cell edge per axis
    float length[3];    // box length per axis (minimum image)
    int dims[3];
    int periodic[3];
    int n_cells;        // dims product; cell n_cells holds the dead particles
};

// A field stored as one component of an interleaved group of four
// (src/state.rs, `GROUPS`): the fields a neighbour loop reads of the same
// particle share one 16-byte load instead of four scattered 4-byte ones.
// Indexing reads and writes the component as if it were its own array.
template <class T> struct Col4 {
    T* b;
    __device__ __forceinline__ T& operator[](int i) const { return b[4 * i]; }
};

// Device pointers of the state. Vectors are split per component; the
// fields a neighbour reads live in five groups of four, each group one
// float4 array: pos = (x, y, z, mass), vel = (vx, vy, vz, rho),
// th = (p_pert, alpha, sound, u), aux = (fb, nu, rho_pert, id),
// rates = (ax, ay, az, drho); du has an array of its own.
// Storage shared between stages (see src/state.rs for the lifetime of each):
// - for fixed particles ax,ay,az hold wall_vel and drho,du,fb hold
//   wall_vel_visc (their rates are zero by definition);
// - during BC and SP the rate arrays hold the sort's scratch.
struct P {
    Col4<float> x, y, z;
    Col4<float> vx, vy, vz;
    float *hx, *hy, *hz;        // vel_half
    Col4<float> rho;
    float *rho_half;
    Col4<float> u;
    float *u_half;
    Col4<float> mass;
    float *h;                   // h is null when uniform (Phys.h_const)
    u8 *kind, *flags;
    Col4<u32> id;
    Col4<float> alpha;
    float *div_v, *shear, *vort;
    Col4<float> p_pert, rho_pert, sound;
    Col4<float> fb, nu;         // DC → HFC: Balsara factor, ν of each particle
    Col4<float> ax, ay, az, drho;
    float *du;
};

// A neighbour's whole group, from the group's first field (x, vx, p_pert,
// fb or ax), through the read-only cache: only for groups the kernel does
// not write.
__device__ __forceinline__ float4 ld4(const Col4<float>& first, int j) {
    return __ldg(reinterpret_cast<const float4*>(first.b) + j);
}

// Writes a particle's whole group (from the group's first field).
__device__ __forceinline__ void st4(const Col4<float>& first, int i, float4 v) {
    reinterpret_cast<float4*>(first.b)[i] = v;
}

// The same through the ordinary (coherent) path, for groups of which the
// kernel writes other particles' fields.
__device__ __forceinline__ float4 ld4_plain(const Col4<float>& first, int j) {
    return reinterpret_cast<const float4*>(first.b)[j];
}

struct Phys {
    double ref_t0, ref_p0, ref_lapse, ref_g;  // hydrostatic reference
    double ref_ground_z;        // z where T₀ and p₀ hold
    double background_p;        // p₀ without a reference atmosphere
    double r_specific;
    double dt_max;
    int with_ref;
    int summation;              // DensityMode::Summation
    int continuity;             // DensityMode::Continuity
    int balsara;
    int adapt_h;
    int viscous;                // ν_lam > 0 or (C_s Δ)² > 0
    int tunnel;
    int periodic[3];
    float g;
    float delta;                // δ-SPH (0 unless continuity)
    float alpha_min, alpha_max, beta_ratio, decay;
    float alpha_u;              // Price conductivity
    float nu_lam, cs_delta2;
    float h_factor;
    float h_const;              // > 0: every particle has this h
    float cfl, force, viscous_c;
    float inflow_end_x, outflow_start_x;
    float dmin[3], dmax[3];
};

__device__ __forceinline__ float h_of(const P& p, const Phys& ph, int i) {
    return p.h ? p.h[i] : ph.h_const;
}

// Hydrostatic reference p₀(z), ρ₀(z) in f64 (aerosph_sph::air::Atmosphere;
// without one, p₀ is the constant background pressure and ρ₀ = 0).
__device__ __forceinline__ void reference_at(const Phys& ph, float zf, double* p0, double* rho0) {
    if (!ph.with_ref) { *p0 = ph.background_p; *rho0 = 0.0; return; }
    double z = (double)zf - ph.ref_ground_z;
    double g = ph.ref_g;
    double p;
    double t = ph.ref_t0 - ph.ref_lapse * z;
    if (fabs(ph.ref_lapse) < 1e-12 || g == 0.0) {
        p = ph.ref_p0 * exp(-g * z / (ph.r_specific * ph.ref_t0));
    } else {
        p = ph.ref_p0 * pow(t / ph.ref_t0, g / (ph.r_specific * ph.ref_lapse));
    }
    *p0 = p;
    *rho0 = p / (ph.r_specific * t);
}

// Wendland C2 (aerosph_sph::kernel), support 2h.
__device__ __forceinline__ float kernel_w(float r, float h) {
    float q = r / h;
    if (q >= 2.0f) return 0.0f;
    float a = 21.0f / (16.0f * PI_F * h * h * h);
    float t = 1.0f - 0.5f * q;
    float t2 = t * t;
    return a * t2 * t2 * (2.0f * q + 1.0f);
}

__device__ __forceinline__ float kernel_grad_factor(float r, float h) {
    float q = r / h;
    if (q >= 2.0f) return 0.0f;
    float a = 21.0f / (16.0f * PI_F * h * h * h);
    float t = 1.0f - 0.5f * q;
    return -5.0f * a * t * t * t / (h * h);
}

// (dW/dr)/r from 1/h: the force loop's form with one division per pair
// (aerosph_sph::kernel::w_and_grad).
__device__ __forceinline__ float kernel_grad_inv(float r, float inv_h) {
    float q = r * inv_h;
    if (q >= 2.0f) return 0.0f;
    float a = (21.0f / (16.0f * PI_F)) * inv_h * inv_h * inv_h;
    float t = 1.0f - 0.5f * q;
    float t3 = t * t * t;
    return -5.0f * a * t3 * inv_h * inv_h;
}

__device__ __forceinline__ int floor_div_coord(const Grid& g, int a, float x) {
    float t = floorf((x - g.origin[a]) / g.cell[a]);
    long long k = (long long)t;
    long long n = g.dims[a];
    if (g.periodic[a]) {
        long long r = k % n;
        return (int)(r < 0 ? r + n : r);
    }
    return (int)(k < 0 ? 0 : (k > n - 1 ? n - 1 : k));
}

__device__ __forceinline__ int cell_of(const Grid& g, float x, float y, float z) {
    int cx = floor_div_coord(g, 0, x);
    int cy = floor_div_coord(g, 1, y);
    int cz = floor_div_coord(g, 2, z);
    return (cz * g.dims[1] + cy) * g.dims[0] + cx;
}

// Displacement with the minimum image on periodic axes (CellGrid::delta).
__device__ __forceinline__ float min_image(const Grid& g, int a, float d) {
    if (g.periodic[a]) {
        float l = g.length[a];
        if (d > 0.5f * l) d -= l;
        else if (d < -0.5f * l) d += l;
    }
    return d;
}

// The distinct neighbour cells along one axis, as scalars (no local
// array: a dynamically indexed one lives in local memory and spills).
__device__ __forceinline__ int axis_cells3(const Grid& g, int a, int home, int& c0, int& c1, int& c2) {
    int n = g.dims[a];
    int cnt = 0;
    int lo, no;
    if (n == 1) { lo = 0; no = 1; }
    else if (n == 2 && g.periodic[a]) { lo = 0; no = 2; }
    else { lo = -1; no = 3; }
    c0 = c1 = c2 = 0;
    for (int k = 0; k < no; ++k) {
        int t = home + lo + k;
        if (g.periodic[a]) {
            t %= n;
            if (t < 0) t += n;
        } else if (t < 0 || t >= n) {
            continue;
        }
        if (cnt == 0) c0 = t; else if (cnt == 1) c1 = t; else c2 = t;
        ++cnt;
    }
    return cnt;
}

// Cells that cannot hold a neighbour are skipped (1) or walked (0). Either
// way the accepted neighbours and their order are the CPU's: a skipped
// cell lies at least the support away.
#ifndef NBR_TRIM
#define NBR_TRIM 1
#endif

// Squared distance from (the coordinate of) a particle to the cell at
// offset −1 (lo) and +1 (hi) along one axis; 0 where that is not a plain
// slab distance (a clamped coordinate, or two periodic cells, where the
// other cell touches both faces).
__device__ __forceinline__ void face_dist2(const Grid& g, int a, float x, float& lo2, float& hi2) {
    lo2 = 0.0f; hi2 = 0.0f;
    int n = g.dims[a];
    if (n <= 2 && (n == 1 || g.periodic[a])) return;
    float t = (x - g.origin[a]) / g.cell[a];
    float k = floorf(t);
    if (!g.periodic[a] && (k < 0.0f || k > (float)(n - 1))) return;
    float f = t - k;
    float lo = f * g.cell[a], hi = (1.0f - f) * g.cell[a];
    lo2 = lo * lo; hi2 = hi * hi;
}

// The neighbour cells along one axis (as axis_cells3) with the squared
// distance of each: 0 for the home cell.
__device__ __forceinline__ int axis_cells_d(const Grid& g, int a, float x, int home,
                                            int& c0, int& c1, int& c2,
                                            float& e0, float& e1, float& e2) {
    int cnt = axis_cells3(g, a, home, c0, c1, c2);
    float lo2, hi2;
    face_dist2(g, a, x, lo2, hi2);
    int n = g.dims[a];
    // Offsets are −1, 0, +1 in slot order when there are three cells;
    // with fewer (an edge of a non-periodic axis, or n ≤ 2) the slots
    // are told apart by cell index.
    e0 = c0 == home ? 0.0f : (c0 == (home + n - 1) % n ? lo2 : hi2);
    e1 = c1 == home ? 0.0f : (c1 == (home + n - 1) % n ? lo2 : hi2);
    e2 = c2 == home ? 0.0f : (c2 == (home + n - 1) % n ? lo2 : hi2);
    if (n <= 2) { e0 = 0.0f; e1 = 0.0f; e2 = 0.0f; }
    return cnt;
}

// A resumable walk over the candidates of for_neighbours, in the same
// order: rows (z outer, y inner), each row as at most two runs of
// ascending consecutive x cells (offsets −1, 0, 1 taken mod n wrap at
// most once, so a third run cannot occur). Lets a kernel stop after a
// batch of accepted neighbours and continue where it left off. With
// NBR_TRIM, rows and the end cells of runs farther than the support
// (r2max) are left out.
struct NbrCursor {
    int y0, y1, y2, z0, z1, z2;
    int x0, x1, x2;
    float ey0, ey1, ey2, ez0, ez1, ez2, ex0, ex1, ex2;
    int r0a, r0b, r1a, r1b;     // runs as slot ranges of x0..x2
    int nyc, nzc, nruns;
    int run, ky, kz;    // the next range: x run of row (ky, kz)
    u32 j, e;           // next candidate, end of the current range
    float r2max;
};

__device__ __forceinline__ int slot_i(int k, int a, int b, int c) { return k == 0 ? a : (k == 1 ? b : c); }
__device__ __forceinline__ float slot_f(int k, float a, float b, float c) { return k == 0 ? a : (k == 1 ? b : c); }

__device__ __forceinline__ void cursor_init(NbrCursor& c, const Grid& g, float x, float y, float z) {
    int hx = floor_div_coord(g, 0, x);
    int hy = floor_div_coord(g, 1, y);
    int hz = floor_div_coord(g, 2, z);
    int nxc = axis_cells_d(g, 0, x, hx, c.x0, c.x1, c.x2, c.ex0, c.ex1, c.ex2);
    c.nyc = axis_cells_d(g, 1, y, hy, c.y0, c.y1, c.y2, c.ey0, c.ey1, c.ey2);
    c.nzc = axis_cells_d(g, 2, z, hz, c.z0, c.z1, c.z2, c.ez0, c.ez1, c.ez2);
    c.r0a = 0; c.r0b = 0; c.r1a = 0; c.r1b = -1; c.nruns = 1;
    if (nxc >= 2) {
        if (c.x1 == c.x0 + 1) c.r0b = 1;
        else { c.r1a = 1; c.r1b = 1; c.nruns = 2; }
    }
    if (nxc == 3) {
        if (c.nruns == 1 && c.x2 == c.x1 + 1) c.r0b = 2;
        else if (c.nruns == 2 && c.x2 == c.x1 + 1) c.r1b = 2;
        else { c.r1a = 2; c.r1b = 2; c.nruns = 2; }
    }
    c.run = 0; c.ky = 0; c.kz = 0;
    c.j = 0; c.e = 0;
    // The support bound: cells are at least 2 h_max wide on every axis.
    // A 1e-3 margin covers the rounding of the face distances.
    float s = fminf(g.cell[0], fminf(g.cell[1], g.cell[2])) * 1.001f;
    c.r2max = NBR_TRIM ? s * s : 3.0e38f;
}

// The x run `run` of row (ky, kz) as [s, e) of the sorted order; false
// if trimmed away (or empty).
__device__ __forceinline__ bool cursor_range(const NbrCursor& c, const Grid& g, const u32* __restrict__ cell_start,
                                             int run, int ky, int kz, u32& s, u32& e) {
    float eyz = slot_f(ky, c.ey0, c.ey1, c.ey2) + slot_f(kz, c.ez0, c.ez1, c.ez2);
    int a = run == 0 ? c.r0a : c.r1a;
    int b = run == 0 ? c.r0b : c.r1b;
    while (a <= b && eyz + slot_f(a, c.ex0, c.ex1, c.ex2) >= c.r2max) ++a;
    while (b >= a && eyz + slot_f(b, c.ex0, c.ex1, c.ex2) >= c.r2max) --b;
    if (a > b) return false;
    int cy = slot_i(ky, c.y0, c.y1, c.y2);
    int cz = slot_i(kz, c.z0, c.z1, c.z2);
    int row = (cz * g.dims[1] + cy) * g.dims[0];
    s = __ldg(&cell_start[row + slot_i(a, c.x0, c.x1, c.x2)]);
    e = __ldg(&cell_start[row + slot_i(b, c.x0, c.x1, c.x2) + 1]);
    return s < e;
}

// The next candidate index, or false when the walk is done.
__device__ __forceinline__ bool cursor_next(NbrCursor& c, const Grid& g, const u32* __restrict__ cell_start, u32& out) {
    while (c.j >= c.e) {
        if (c.kz >= c.nzc) return false;
        if (!cursor_range(c, g, cell_start, c.run, c.ky, c.kz, c.j, c.e)) c.e = 0;
        // Counters rather than q / n and q % n: an integer division by a
        // variable costs ~20 instructions, on every range of every walk.
        if (++c.run == c.nruns) {
            c.run = 0;
            if (++c.ky == c.nyc) { c.ky = 0; ++c.kz; }
        }
    }
    out = c.j++;
    return true;
}

// The most ranges a walk has: 3 × 3 rows of at most two runs.
#define MAX_RANGES 18

// Writes the walk's non-empty ranges to rs[k * stride], re[k * stride]
// (shared memory) and returns how many: a kernel that walks in batches
// then holds four registers of walk state instead of the cursor's ~30.
__device__ __forceinline__ int cell_ranges(const Grid& g, const u32* __restrict__ cell_start,
                                           float x, float y, float z, u32* rs, u32* re, int stride) {
    NbrCursor c;
    cursor_init(c, g, x, y, z);
    int m = 0;
    for (int kz = 0; kz < c.nzc; ++kz) {
        for (int ky = 0; ky < c.nyc; ++ky) {
            for (int run = 0; run < c.nruns; ++run) {
                u32 s, e;
                if (cursor_range(c, g, cell_start, run, ky, kz, s, e)) {
                    rs[m * stride] = s;
                    re[m * stride] = e;
                    ++m;
                }
            }
        }
    }
    return m;
}

// Calls f(j) for every live particle in the cells around the cell of
// (x, y, z), in CellGrid::for_neighbours' order.
template <class F>
__device__ __forceinline__ void for_neighbours(const Grid& g, const u32* __restrict__ cell_start,
                                               float x, float y, float z, F f) {
    NbrCursor c;
    cursor_init(c, g, x, y, z);
    u32 j;
    while (cursor_next(c, g, cell_start, j)) f((int)j);
}

__device__ __forceinline__ int warp_min_i(int v) {
#if __CUDA_ARCH__ >= 800
    return __reduce_min_sync(0xffffffffu, v);
#else
    for (int o = 16; o > 0; o >>= 1) v = min(v, __shfl_xor_sync(0xffffffffu, v, o));
    return v;
#endif
}

__device__ __forceinline__ int warp_max_i(int v) {
#if __CUDA_ARCH__ >= 800
    return __reduce_max_sync(0xffffffffu, v);
#else
    for (int o = 16; o > 0; o >>= 1) v = max(v, __shfl_xor_sync(0xffffffffu, v, o));
    return v;
#endif
}

// The warp-row walk (hfc_rates and dc_walls on grids with no periodic
// axis). The lanes of a warp whose particles share one cell row (same
// cell y and z; the sorted order keeps them together) walk the union of
// their neighbourhoods together: the same 3 × 3 rows as the per-lane walk
// in the same order, each row's x run widened to cover every lane's
// cells, rows and end cells that no lane's support reaches left out (as
// NBR_TRIM). The warp then loads 32 consecutive candidates at a time with
// one coalesced load into shared memory, and each lane tests all of them
// against its particle with broadcast reads. A lane's accepted candidates
// are those of its own walk, in the same order: the extra ones fail the
// distance test.
//
// 1: HFC and the walls' DC walk by warp rows where no axis is periodic;
// 0: by lane on every grid. On an H200 at 4.33 M on the stadium
// (bench/results/gpu-2026-12-13-h200-rows2) it took HFC from 11.16 to
// 6.25 ms and the walls' DC from 0.97 to 0.62 ms (3.25e8 to 5.38e8
// particle-steps/s), and the CPU/CUDA cross-check passed.
#ifndef ROW_WALK
#define ROW_WALK 1
#endif

// All state but `pending` and `mine` is warp-uniform; every call must be
// made by the whole warp. The lane's own cell and face distances are
// recomputed from its position where needed rather than kept: the cursor
// stays live through the pair loops of its callers, where registers are
// short.
struct RowCursor {
    bool pending;   // this lane's group has not walked yet
    bool mine;      // this lane belongs to the group walking now
    int cy, cz, xmin, xmax;
    int rr;         // the group's next row (of 9; 9: the group is done)
    u32 base, e0;   // the current row's candidates not yet handed out
};

__device__ __forceinline__ void rows_init(RowCursor& c, bool active) {
    c.pending = active;
    c.mine = false;
    c.cy = 0; c.cz = 0; c.xmin = 0; c.xmax = -1;
    c.rr = 9;
    c.base = 0; c.e0 = 0;
}

// Squared distance from coordinate x to its cell's face on side d (−1 or
// +1) along axis a, 0 for d = 0. (face_dist2 of a non-periodic axis: 0
// where the coordinate lies outside the grid, so nothing is trimmed
// there; the row walk runs only where no axis is periodic.)
__device__ __forceinline__ float face_side2(const Grid& g, int a, float x, int d) {
    if (d == 0) return 0.0f;
    float lo2, hi2;
    face_dist2(g, a, x, lo2, hi2);
    return d < 0 ? lo2 : hi2;
}

// Moves to the next non-empty stretch of candidates, [c.base, c.e0) (the
// caller takes 32 at a time, advancing c.base); false when every group
// has walked. c.mine then says whether this lane tests them. (x, y, z):
// this lane's particle.
__device__ __forceinline__ bool rows_next(RowCursor& c, const Grid& g, const u32* __restrict__ cell_start,
                                          float x, float y, float z) {
    const unsigned FULL = 0xffffffffu;
    while (c.base >= c.e0) {
        const int hx = floor_div_coord(g, 0, x);
        if (c.rr == 9) {
            // The next group: the lanes in the first pending lane's row
            // (a warp spans two rows only where the sorted order turns
            // from one row to the next).
            const u32 pend = __ballot_sync(FULL, c.pending);
            if (!pend) return false;
            const int leader = __ffs(pend) - 1;
            const int hy = floor_div_coord(g, 1, y), hz = floor_div_coord(g, 2, z);
            c.cy = __shfl_sync(FULL, hy, leader);
            c.cz = __shfl_sync(FULL, hz, leader);
            c.mine = c.pending && hy == c.cy && hz == c.cz;
            c.pending = c.pending && !c.mine;
            c.xmin = warp_min_i(c.mine ? hx : 0x7fffffff);
            c.xmax = warp_max_i(c.mine ? hx : -1);
            c.rr = 0;
        }
        const int dz = c.rr / 3 - 1, dy = c.rr % 3 - 1;
        ++c.rr;
        const int zc = c.cz + dz, yc = c.cy + dy;
        if (zc < 0 || zc >= g.dims[2] || yc < 0 || yc >= g.dims[1]) continue;
        // The support bound, as cursor_init's.
        const float s = fminf(g.cell[0], fminf(g.cell[1], g.cell[2])) * 1.001f;
        const float r2max = NBR_TRIM ? s * s : 3.0e38f;
        const float eyz = face_side2(g, 2, z, dz) + face_side2(g, 1, y, dy);
        if (!__any_sync(FULL, c.mine && eyz < r2max)) continue;
        float xlo, xhi;
        face_dist2(g, 0, x, xlo, xhi);
        int xs = c.xmin, xe = c.xmax;
        if (xs > 0 && __any_sync(FULL, c.mine && hx == c.xmin && eyz + xlo < r2max)) --xs;
        if (xe < g.dims[0] - 1 && __any_sync(FULL, c.mine && hx == c.xmax && eyz + xhi < r2max)) ++xe;
        const int rowbase = (zc * g.dims[1] + yc) * g.dims[0];
        c.base = __ldg(&cell_start[rowbase + xs]);
        c.e0 = __ldg(&cell_start[rowbase + xe + 1]);
    }
    return true;
}

// The 16-bit names a row-walk caller gives the candidates it lists: a
// chunk number and an offset below 2^ROW_OFF_BITS from that chunk's first
// index. Chunks are registered in a per-warp table as tiles need them: a
// tile that does not fit the newest chunk (it lies beyond its end, or
// before its start: a new group of lanes walks rows from its lowest again)
// starts a new one. The table holds ROW_CHUNKS; when it is full the caller
// must run its lists and reset (rowtags_reset) before tagging more.
#ifndef ROW_OFF_BITS
#define ROW_OFF_BITS 11
#endif
#define ROW_CHUNK (1u << ROW_OFF_BITS)
#ifndef ROW_CHUNKS
#define ROW_CHUNKS (1 << (16 - ROW_OFF_BITS))
#endif

struct RowTags {
    int n;          // chunks registered (warp-uniform)
    u32 first;      // the newest chunk's first index
};

__device__ __forceinline__ void rowtags_reset(RowTags& t) { t.n = 0; t.first = 0; }

// The tag of the tile of 32 candidates from `base` (a candidate's tag is
// tag + its place in the tile), registering a chunk in `table` (this
// warp's) if needed; false if the table is full. Warp-uniform.
__device__ __forceinline__ bool rowtags_tile(RowTags& t, u32* table, int lane, u32 base, u32& tag) {
    if (t.n == 0 || base < t.first || base + 32u > t.first + ROW_CHUNK) {
        if (t.n == ROW_CHUNKS) return false;
        t.first = base;
        if (lane == 0) table[t.n] = base;
        ++t.n;
    }
    tag = ((u32)(t.n - 1) << ROW_OFF_BITS) | (base - t.first);
    return true;
}

// The candidate a listed entry names (after a __syncwarp that makes lane
// 0's table writes visible).
__device__ __forceinline__ u32 rowtags_index(const u32* table, u32 e) {
    return table[e >> ROW_OFF_BITS] + (e & (ROW_CHUNK - 1u));
}

// A row walk whose lanes list what they accept and run the terms over the
// lists (HFC and the walls' DC). Each step the warp loads 32 candidates
// into `tile` (this block's, one float4 per thread: load(j) for a
// candidate, `pad` past the row's end), and the walking lanes test them:
// test(the warp's 32 tile entries, m valid, their first tag, cnt) appends
// the accepted candidates' tags to the lane's list (`list`: this block's,
// entry b of thread t at b * BLOCK + t) and counts them in cnt. When some
// list could overflow within the next tile, the chunk table is full, or
// the walk is done, every lane runs pair(j) over its list, in order, and
// the lists start again. The terms of a candidate thus run once per
// neighbour, in the per-lane walk's order. Called by the whole warp.
template <int LIST, int BLOCK, class Load, class Test, class Pair>
__device__ __forceinline__ void row_walk_lists(const Grid& g, const u32* __restrict__ cell_start,
                                               bool active, float x, float y, float z,
                                               float4* tile, const unsigned short* list, u32* table,
                                               float4 pad, Load load, Test test, Pair pair) {
    const int tid = threadIdx.x, lane = tid & 31;
    RowCursor c;
    rows_init(c, active);
    int cnt = 0;
    RowTags tags;
    rowtags_reset(tags);
    bool done = false;
    while (!done) {
        for (;;) {
            if (!rows_next(c, g, cell_start, x, y, z)) { done = true; break; }
            u32 tag;
            if (!rowtags_tile(tags, table, lane, c.base, tag)) break;
            const u32 j = c.base + (u32)lane;
            const float4 t = j < c.e0 ? load(j) : pad;
            __syncwarp();   // the previous tile's readers are done
            tile[tid] = t;
            __syncwarp();
            if (c.mine) test(&tile[tid & ~31], (int)min(32u, c.e0 - c.base), tag, cnt);
            c.base += 32u;
            if (__any_sync(0xffffffffu, cnt > LIST - 32)) break;
        }
        __syncwarp();   // lane 0's chunk table entries are visible
        for (int b = 0; b < cnt; ++b) pair((int)rowtags_index(table, list[b * BLOCK + tid]));
        cnt = 0;
        rowtags_reset(tags);
        __syncwarp();   // the lists and the table are free again
    }
}

__device__ __forceinline__ double warp_sum_d(double v) {
    for (int o = 16; o > 0; o >>= 1) v += __shfl_down_sync(0xffffffffu, v, o);
    return v;
}

__device__ __forceinline__ u32 warp_sum_u(u32 v) {
    for (int o = 16; o > 0; o >>= 1) v += __shfl_down_sync(0xffffffffu, v, o);
    return v;
}

// US diagnostics: one partial per block (fixed grid, so the f64 sums are
// reduced in a fixed order and are reproducible), reduced by diag_finalize.
#define RED_BLOCKS 1024
#define RED_THREADS 256
struct Partial {
    double sum[8];      // mass, gas_mass, mom x/y/z, kinetic, internal, potential
    double max_speed;
    double max_mach;
    double dt;          // smallest step limit (+inf if none)
    u64 max_index;      // sorted index of the fastest gas particle
    u64 dt_index;       // sorted index of the particle that limits dt
    u64 counts[5];      // by type
};

// What the host reads back after US (mirrored by src/us.rs DiagResult).
struct DiagResult {
    Partial red;
    double dt;          // the step taken: min(red.dt, dt_max, dt_cap)
    double dt_prev;     // the step before (for the closing half kick)
    u32 non_finite;     // first sorted index with a non-finite value, or ~0
    u32 created;        // BC: inserts made
    u32 pad[2];
};
