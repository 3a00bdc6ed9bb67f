// Shared by every kernel family (prepended by the Rust loader; NVRTC runs
// with no include path, so nothing here may #include system headers).

typedef unsigned int u32;
typedef unsigned char u8;
typedef unsigned long long u64;

#define BLOCK 256

// Particle types, as aerosph_sph::state::ParticleType (u8).
#define T_GAS 0
#define T_FIXED 1
#define T_INFLOW 2
#define T_OUTFLOW 3
#define T_DEAD 4

// The uniform grid of the neighbour search. Cells are numbered x fastest,
// so the three cells (cx-1..cx+1, cy, cz) are one contiguous run of the
// sorted order: a neighbour query is 9 ranges, not 27.
struct Grid {
    float ox, oy, oz;      // origin (lower corner)
    float inv_cell;        // 1 / cell edge
    int nx, ny, nz;        // cells per axis
    int n_cells;           // nx*ny*nz; index n_cells holds dead particles
};

__device__ __forceinline__ int clampi(int v, int lo, int hi) {
    return v < lo ? lo : (v > hi ? hi : v);
}

__device__ __forceinline__ int cell_coord(float x, float o, float inv, int n) {
    return clampi((int)floorf((x - o) * inv), 0, n - 1);
}

__device__ __forceinline__ double warp_sum_d(double v) {
    for (int o = 16; o > 0; o >>= 1) v += __shfl_down_sync(0xffffffffu, v, o);
    return v;
}

__device__ __forceinline__ float warp_max_f(float v) {
    for (int o = 16; o > 0; o >>= 1) v = fmaxf(v, __shfl_down_sync(0xffffffffu, v, o));
    return v;
}

__device__ __forceinline__ float warp_min_f(float v) {
    for (int o = 16; o > 0; o >>= 1) v = fminf(v, __shfl_down_sync(0xffffffffu, v, o));
    return v;
}

// Non-negative floats order like their bit patterns, so max/min of them
// is an integer atomic.
__device__ __forceinline__ void atomic_max_pos(float* addr, float v) {
    atomicMax((unsigned int*)addr, __float_as_uint(fmaxf(v, 0.0f)));
}
__device__ __forceinline__ void atomic_min_pos(float* addr, float v) {
    atomicMin((unsigned int*)addr, __float_as_uint(fmaxf(v, 0.0f)));
}
