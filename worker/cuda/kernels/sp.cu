// SP: cell index, counting sort by cell with prefix sums, cell ranges,
// reorder of the state (seed paper §2.4, Fig. 6).

// Cell of each particle; live particles get their rank inside the cell
// from the histogram's atomics (made stable afterwards by sp_stable_cells),
// dead ones a flag whose prefix sum gives their rank in index order. Dead
// particles go to the extra cell n_cells, so they sort to the end and no
// neighbour query sees them.
extern "C" __global__ void sp_count(int n, P p, Grid g, u32* __restrict__ cell,
                                    u32* __restrict__ rank,
                                    u32* __restrict__ dead_flag,
                                    u32* __restrict__ count) {
    int i = blockIdx.x * blockDim.x + threadIdx.x;
    if (i >= n) return;
    u32 c;
    if (p.kind[i] == T_DEAD) {
        c = (u32)g.n_cells;
        dead_flag[i] = 1u;
        atomicAdd(&count[c], 1u);
    } else {
        c = (u32)cell_of(g, p.x[i], p.y[i], p.z[i]);
        dead_flag[i] = 0u;
        rank[i] = atomicAdd(&count[c], 1u);
    }
    cell[i] = c;
}

// Largest h over the live particles (the cell edge is 2 h_max), when h
// varies between particles.
extern "C" __global__ void sp_hmax(int n, const u8* __restrict__ kind, const float* __restrict__ h,
                                   u32* __restrict__ hmax_bits) {
    __shared__ float s_max[32];
    int i = blockIdx.x * blockDim.x + threadIdx.x;
    float v = 0.0f;
    for (; i < n; i += gridDim.x * blockDim.x)
        if (kind[i] != T_DEAD) v = fmaxf(v, h[i]);
    for (int o = 16; o > 0; o >>= 1) v = fmaxf(v, __shfl_down_sync(0xffffffffu, v, o));
    if ((threadIdx.x & 31) == 0) s_max[threadIdx.x >> 5] = v;
    __syncthreads();
    if (threadIdx.x == 0) {
        float m = 0.0f;
        for (int w = 0; w < (int)(blockDim.x >> 5); ++w) m = fmaxf(m, s_max[w]);
        atomicMax(hmax_bits, __float_as_uint(m));
    }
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

// order[new position] = old index: cell start + rank (dead particles:
// their number among the dead before them, so they keep index order).
extern "C" __global__ void sp_order(int n, const u32* __restrict__ cell,
                                    const u32* __restrict__ rank,
                                    const u32* __restrict__ dead_before,
                                    const u32* __restrict__ cell_start, int n_cells,
                                    u32* __restrict__ order) {
    int i = blockIdx.x * blockDim.x + threadIdx.x;
    if (i >= n) return;
    u32 c = cell[i];
    u32 r = (c == (u32)n_cells) ? dead_before[i] : rank[i];
    order[cell_start[c] + r] = (u32)i;
}

// The CPU's counting sort is stable (index order inside a cell); the
// atomics are not. Sorting each cell's few entries restores the CPU's
// order exactly, so both backends sum neighbours in the same order.
extern "C" __global__ void sp_stable_cells(int n_cells, const u32* __restrict__ cell_start,
                                           u32* __restrict__ order) {
    int c = blockIdx.x * blockDim.x + threadIdx.x;
    if (c >= n_cells) return;
    u32 s = cell_start[c], e = cell_start[c + 1];
    for (u32 a = s + 1; a < e; ++a) {
        u32 v = order[a];
        u32 b = a;
        while (b > s && order[b - 1] > v) {
            order[b] = order[b - 1];
            --b;
        }
        order[b] = v;
    }
}

// Reorder: gathers read through the order, writes are coalesced.
extern "C" __global__ void gather_f32(int n, const u32* __restrict__ order,
                                      const float* __restrict__ src,
                                      float* __restrict__ dst) {
    int i = blockIdx.x * blockDim.x + threadIdx.x;
    if (i < n) dst[i] = src[order[i]];
}

// kind and flags travel together through one 32-bit scratch word.
extern "C" __global__ void gather_kind_flags(int n, const u32* __restrict__ order,
                                             const u8* __restrict__ kind,
                                             const u8* __restrict__ flags,
                                             u32* __restrict__ packed) {
    int i = blockIdx.x * blockDim.x + threadIdx.x;
    if (i >= n) return;
    u32 o = order[i];
    packed[i] = (u32)kind[o] | ((u32)flags[o] << 8);
}

extern "C" __global__ void unpack_kind_flags(int n, const u32* __restrict__ packed,
                                             u8* __restrict__ kind, u8* __restrict__ flags) {
    int i = blockIdx.x * blockDim.x + threadIdx.x;
    if (i >= n) return;
    u32 v = packed[i];
    kind[i] = (u8)(v & 0xffu);
    flags[i] = (u8)(v >> 8);
}

// Reorder of a group of four (common.cuh, Col4): one 16-byte gather
// through the order into a scratch group that is swapped in.
extern "C" __global__ void gather_group(int n, const u32* __restrict__ order,
                                        const float4* __restrict__ src,
                                        float4* __restrict__ dst) {
    int i = blockIdx.x * blockDim.x + threadIdx.x;
    if (i < n) dst[i] = src[order[i]];
}
