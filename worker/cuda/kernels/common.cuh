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

// Device pointers of the state. Vectors are split per component. Storage
// shared between stages (see src/state.rs for the lifetime of each):
// - for fixed particles ax,ay,az hold wall_vel and drho,du,fb hold
//   wall_vel_visc (their rates are zero by definition);
// - during BC and SP the rate arrays hold the sort's scratch.
struct P {
    float *x, *y, *z;
    float *vx, *vy, *vz;
    float *hx, *hy, *hz;        // vel_half
    float *rho, *rho_half, *u, *u_half;
    float *mass, *h;            // h is null when uniform (Phys.h_const)
    u8 *kind, *flags;
    u32 *id;
    float *alpha, *div_v, *shear, *vort;
    float *p_pert, *rho_pert, *sound;
    float *fb, *nu;             // DC → HFC: Balsara factor, ν of each particle
    float *ax, *ay, *az, *drho, *du;
};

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

// The distinct neighbour cells along one axis, in CellGrid's order.
__device__ __forceinline__ int axis_cells(const Grid& g, int a, int home, int out[3]) {
    int n = g.dims[a];
    int cnt = 0;
    int offs[3];
    int no;
    if (n == 1) { offs[0] = 0; no = 1; }
    else if (n == 2 && g.periodic[a]) { offs[0] = 0; offs[1] = 1; no = 2; }
    else { offs[0] = -1; offs[1] = 0; offs[2] = 1; no = 3; }
    for (int k = 0; k < no; ++k) {
        int t = home + offs[k];
        if (g.periodic[a]) {
            t %= n;
            if (t < 0) t += n;
        } else if (t < 0 || t >= n) {
            continue;
        }
        out[cnt++] = t;
    }
    return cnt;
}

// Calls f(j) for every live particle in the cells around the cell of
// (x, y, z), in CellGrid::for_neighbours' order. Consecutive x cells of a
// row are one contiguous range of the sorted order.
template <class F>
__device__ __forceinline__ void for_neighbours(const Grid& g, const u32* __restrict__ cell_start,
                                               float x, float y, float z, F f) {
    int hx = floor_div_coord(g, 0, x);
    int hy = floor_div_coord(g, 1, y);
    int hz = floor_div_coord(g, 2, z);
    int ax[3], ay[3], az[3];
    int nxc = axis_cells(g, 0, hx, ax);
    int nyc = axis_cells(g, 1, hy, ay);
    int nzc = axis_cells(g, 2, hz, az);
    int nx = g.dims[0], ny = g.dims[1];
    for (int kz = 0; kz < nzc; ++kz) {
        for (int ky = 0; ky < nyc; ++ky) {
            int row = (az[kz] * ny + ay[ky]) * nx;
            int kx = 0;
            while (kx < nxc) {
                // Merge a run of ascending consecutive cells into one range.
                int first = ax[kx];
                int last = first;
                while (kx + 1 < nxc && ax[kx + 1] == last + 1) { ++kx; last = ax[kx]; }
                ++kx;
                u32 s = cell_start[row + first];
                u32 e = cell_start[row + last + 1];
                for (u32 j = s; j < e; ++j) f((int)j);
            }
        }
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
