// The state's device layout: scalar types, the particle-type and flag
// codes, the interleaved groups and the pointer block P (src/state.rs is
// the host side). NVRTC runs with no include path: src/kernels.rs inlines
// every `#include "..."` of the kernel sources, so nothing here may
// #include system headers.
#pragma once

typedef unsigned int u32;
typedef unsigned char u8;
typedef unsigned long long u64;

// Particle types (aerosph_sph::state::ParticleType, u8) and the bits of
// State::flags, passed by src/defines.rs from the Rust definitions.
#if !defined(T_GAS) || !defined(T_FIXED) || !defined(T_INFLOW) || !defined(T_OUTFLOW) || !defined(T_DEAD)
#error "T_GAS, T_FIXED, T_INFLOW, T_OUTFLOW and T_DEAD come from aerosph_sph::state (src/defines.rs)"
#endif
#ifndef FLAG_SLIP_WALL
#error "FLAG_SLIP_WALL comes from aerosph_sph::state::flags (src/defines.rs)"
#endif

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
//   wall_vel_visc (their rates are zero by definition): read and write
//   them only through the wall_vel* accessors below;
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

// A fixed particle's wall velocities in its rate slots: wall_vel (the
// velocity the pressure terms see) in ax, ay, az and wall_vel_visc (the
// mirrored velocity the viscous terms see) in drho, du, fb.
__device__ __forceinline__ float& wall_vel_x(const P& p, int w) { return p.ax[w]; }
__device__ __forceinline__ float& wall_vel_y(const P& p, int w) { return p.ay[w]; }
__device__ __forceinline__ float& wall_vel_z(const P& p, int w) { return p.az[w]; }
__device__ __forceinline__ float& wall_vel_visc_x(const P& p, int w) { return p.drho[w]; }
__device__ __forceinline__ float& wall_vel_visc_y(const P& p, int w) { return p.du[w]; }
__device__ __forceinline__ float& wall_vel_visc_z(const P& p, int w) { return p.fb[w]; }

// A wall's rates group in one load: (wall_vel, wall_vel_visc.x), coherent
// (HFC writes the gas particles' rates in the same arrays).
__device__ __forceinline__ float4 ld4_wall_vel(const P& p, int w) { return ld4_plain(p.ax, w); }
