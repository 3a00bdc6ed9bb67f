// SP: cell index, counting sort by cell with prefix sums, cell ranges,
// reorder of the state (seed paper §2.4, Fig. 6).

// Cell of each particle and its rank within that cell. Dead particles go
// to the extra cell n_cells, so they sort to the end and no query sees them.
extern "C" __global__ void sp_count(int n, const float* __restrict__ x,
                                    const float* __restrict__ y,
                                    const float* __restrict__ z,
                                    const u8* __restrict__ kind, Grid g,
                                    u32* __restrict__ cell,
                                    u32* __restrict__ rank,
                                    u32* __restrict__ count) {
    int i = blockIdx.x * blockDim.x + threadIdx.x;
    if (i >= n) return;
    u32 c;
    if (kind[i] == T_DEAD) {
        c = (u32)g.n_cells;
    } else {
        int cx = cell_coord(x[i], g.ox, g.inv_cell, g.nx);
        int cy = cell_coord(y[i], g.oy, g.inv_cell, g.ny);
        int cz = cell_coord(z[i], g.oz, g.inv_cell, g.nz);
        c = (u32)(cx + g.nx * (cy + g.ny * cz));
    }
    cell[i] = c;
    rank[i] = atomicAdd(&count[c], 1u);
}

// Exclusive prefix sum, first level: each block scans SCAN_ITEMS
// consecutive values and writes its total to block_sums.
#define SCAN_THREADS 1024
#define SCAN_PER_THREAD 4
#define SCAN_ITEMS (SCAN_THREADS * SCAN_PER_THREAD)

__device__ __forceinline__ void scan_block_impl(int n, const u32* in, u32* out,
                                                u32* block_sums) {
    __shared__ u32 warp_tot[SCAN_THREADS / 32];
    int base = blockIdx.x * SCAN_ITEMS + threadIdx.x * SCAN_PER_THREAD;
    u32 v[SCAN_PER_THREAD];
    u32 local = 0;
#pragma unroll
    for (int k = 0; k < SCAN_PER_THREAD; ++k) {
        int idx = base + k;
        v[k] = idx < n ? in[idx] : 0u;
        local += v[k];
    }
    int lane = threadIdx.x & 31, warp = threadIdx.x >> 5;
    u32 incl = local;
    for (int o = 1; o < 32; o <<= 1) {
        u32 t = __shfl_up_sync(0xffffffffu, incl, o);
        if (lane >= o) incl += t;
    }
    if (lane == 31) warp_tot[warp] = incl;
    __syncthreads();
    if (warp == 0) {
        u32 w = warp_tot[lane];
        u32 wi = w;
        for (int o = 1; o < 32; o <<= 1) {
            u32 t = __shfl_up_sync(0xffffffffu, wi, o);
            if (lane >= o) wi += t;
        }
        warp_tot[lane] = wi - w;  // exclusive offset of each warp
        if (lane == 31) block_sums[blockIdx.x] = wi;
    }
    __syncthreads();
    u32 run = warp_tot[warp] + incl - local;
#pragma unroll
    for (int k = 0; k < SCAN_PER_THREAD; ++k) {
        int idx = base + k;
        if (idx < n) out[idx] = run;
        run += v[k];
    }
}

extern "C" __global__ void __launch_bounds__(SCAN_THREADS)
scan_blocks(int n, const u32* __restrict__ in, u32* __restrict__ out,
            u32* __restrict__ block_sums) {
    scan_block_impl(n, in, out, block_sums);
}

// The same, in place (for the block sums of a level): each thread reads
// its items into registers before any write, so in == out is sound.
extern "C" __global__ void __launch_bounds__(SCAN_THREADS)
scan_blocks_inplace(int n, u32* data, u32* block_sums) {
    scan_block_impl(n, data, data, block_sums);
}

// Second level: add each block's scanned offset to its items.
extern "C" __global__ void scan_add(int n, u32* __restrict__ out,
                                    const u32* __restrict__ offsets) {
    int i = blockIdx.x * blockDim.x + threadIdx.x;
    if (i >= n) return;
    out[i] += offsets[i / SCAN_ITEMS];
}

// order[new position] = old index: cell start + rank.
extern "C" __global__ void sp_order(int n, const u32* __restrict__ cell,
                                    const u32* __restrict__ rank,
                                    const u32* __restrict__ cell_start,
                                    u32* __restrict__ order) {
    int i = blockIdx.x * blockDim.x + threadIdx.x;
    if (i >= n) return;
    order[cell_start[cell[i]] + rank[i]] = (u32)i;
}

// Reorder: gathers read through the order, writes are coalesced.
extern "C" __global__ void gather_f32(int n, const u32* __restrict__ order,
                                      const float* __restrict__ src,
                                      float* __restrict__ dst) {
    int i = blockIdx.x * blockDim.x + threadIdx.x;
    if (i < n) dst[i] = src[order[i]];
}

extern "C" __global__ void gather_u32(int n, const u32* __restrict__ order,
                                      const u32* __restrict__ src,
                                      u32* __restrict__ dst) {
    int i = blockIdx.x * blockDim.x + threadIdx.x;
    if (i < n) dst[i] = src[order[i]];
}

extern "C" __global__ void gather_u8(int n, const u32* __restrict__ order,
                                     const u8* __restrict__ src,
                                     u8* __restrict__ dst) {
    int i = blockIdx.x * blockDim.x + threadIdx.x;
    if (i < n) dst[i] = src[order[i]];
}
