// CUDA's device-side vocabulary for compiling the kernels as plain C++ on
// the host (tests/host/*.cpp): qualifiers vanish, shared memory becomes
// static storage, and a warp is 32 threads whose votes and shuffles meet
// at a barrier. Only what the kernels under test use is here.
#pragma once
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <vector>
#include <barrier>
#include <memory>
#include <thread>

#define __device__
#define __forceinline__ inline
#define __global__
#define __launch_bounds__(...)
#define __shared__ static
struct float4 { float x, y, z, w; };
static inline float4 make_float4(float x, float y, float z, float w) { return float4{x, y, z, w}; }
static inline unsigned min(unsigned a, unsigned b) { return a < b ? a : b; }
static inline float __fdividef(float a, float b) { return a / b; }
struct Dim3 { unsigned x, y, z; };
// Set by the host launcher for each emulated thread.
static thread_local Dim3 threadIdx = {0, 0, 0}, blockIdx = {0, 0, 0}, blockDim = {1, 1, 1}, gridDim = {1, 1, 1};
template <class T> static inline T __ldg(const T* p) { return *p; }
static inline int min(int a, int b) { return a < b ? a : b; }
static inline int max(int a, int b) { return a > b ? a : b; }
static inline int __ffs(unsigned x) { return x ? __builtin_ctz(x) + 1 : 0; }

// A warp as 32 threads (the row walk's votes and shuffles need every
// lane's value at the same call): each warp-wide call publishes this
// lane's value, waits for all 32, reads, and waits again before the slots
// are reused. Valid for code that makes these calls warp-uniformly, which
// is the contract of the full-mask *_sync intrinsics on the device too.
struct Warp {
    std::barrier<> bar{32};
    long long slot[32];
};
static thread_local Warp* t_warp = nullptr;
static thread_local int t_lane = 0;
template <class F> static long long warp_exchange(long long v, F read) {
    t_warp->slot[t_lane] = v;
    t_warp->bar.arrive_and_wait();
    long long r = read(t_warp->slot);
    t_warp->bar.arrive_and_wait();
    return r;
}
static inline unsigned __ballot_sync(unsigned, bool p) {
    return (unsigned)warp_exchange(p, [](const long long* s) {
        long long m = 0;
        for (int l = 0; l < 32; ++l) if (s[l]) m |= 1ll << l;
        return m;
    });
}
static inline bool __any_sync(unsigned mask, bool p) { return __ballot_sync(mask, p) != 0; }
static inline void __syncwarp() { t_warp->bar.arrive_and_wait(); }
static inline int __shfl_sync(unsigned, int v, int src) {
    return (int)warp_exchange(v, [src](const long long* s) { return s[src]; });
}
static inline unsigned __shfl_down_sync(unsigned, unsigned v, int o) {
    const int me = t_lane;
    return (unsigned)warp_exchange(v, [me, o](const long long* s) { return me + o < 32 ? s[me + o] : s[me]; });
}
static inline double __shfl_down_sync(unsigned mask, double v, int o) {
    long long bits;
    memcpy(&bits, &v, sizeof bits);
    const int me = t_lane;
    bits = warp_exchange(bits, [me, o](const long long* s) { return me + o < 32 ? s[me + o] : s[me]; });
    memcpy(&v, &bits, sizeof v);
    return v;
}
static inline float __shfl_down_sync(unsigned mask, float v, int o) {
    return (float)__shfl_down_sync(mask, (double)v, o);
}
static inline unsigned __shfl_up_sync(unsigned, unsigned v, int o) {
    const int me = t_lane;
    return (unsigned)warp_exchange(v, [me, o](const long long* s) { return me >= o ? s[me - o] : s[me]; });
}
// The lanes whose value equals this lane's.
static inline unsigned __match_any_sync(unsigned, unsigned v) {
    const int me = t_lane;
    return (unsigned)warp_exchange(v, [me](const long long* s) {
        long long m = 0;
        for (int l = 0; l < 32; ++l) if (s[l] == s[me]) m |= 1ll << l;
        return m;
    });
}
static inline int __popc(unsigned x) { return __builtin_popcount(x); }
static inline unsigned __float_as_uint(float f) { unsigned u; memcpy(&u, &f, sizeof u); return u; }
static inline unsigned atomicAdd(unsigned* p, unsigned v) { return __atomic_fetch_add(p, v, __ATOMIC_RELAXED); }
static inline unsigned atomicMax(unsigned* p, unsigned v) {
    unsigned old = __atomic_load_n(p, __ATOMIC_RELAXED);
    while (old < v && !__atomic_compare_exchange_n(p, &old, v, true, __ATOMIC_RELAXED, __ATOMIC_RELAXED)) {}
    return old;
}
// A block's barrier, for launchers that run whole blocks (null otherwise:
// kernels that never call __syncthreads need none).
static thread_local std::barrier<>* t_block = nullptr;
static inline void __syncthreads() { t_block->arrive_and_wait(); }

static inline int __shfl_xor_sync(unsigned, int v, int o) {
    const int me = t_lane;
    return (int)warp_exchange(v, [me, o](const long long* s) { return s[me ^ o]; });
}

// Host side: runs kernel k over `blocks` blocks of `threads` threads, one
// block at a time (so a kernel's static shared memory is the running
// block's), each block's threads as real threads in warps of 32 with one
// block barrier.
template <class K> static void launch(int blocks, int threads, K k) {
    for (int b = 0; b < blocks; ++b) {
        std::vector<std::unique_ptr<Warp>> warps;
        for (int w = 0; w < threads / 32; ++w) warps.emplace_back(new Warp);
        std::barrier<> block(threads);
        std::vector<std::thread> ts;
        for (int t = 0; t < threads; ++t) {
            ts.emplace_back([&, t, b] {
                threadIdx = {(unsigned)t, 0, 0};
                blockIdx = {(unsigned)b, 0, 0};
                blockDim = {(unsigned)threads, 1, 1};
                gridDim = {(unsigned)blocks, 1, 1};
                t_warp = warps[t / 32].get();
                t_lane = t % 32;
                t_block = &block;
                k();
            });
        }
        for (auto& t : ts) t.join();
    }
}
