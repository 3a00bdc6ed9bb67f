// Slope-limited linear reconstruction of the dissipative terms' pair
// differences to the pair midpoint (Rosswog 2015, MNRAS 448, 3628; Rosswog
// 2020, MNRAS 498, 4230 (MAGMA2), eqs. 23–25; Frontiere, Raskin & Owen
// 2017, J. Comput. Phys. 332, 160), mirroring aerosph_sph
// physics/reconstruction.rs (the equations are in its doc):
//   v̂_ij·r_ij = v_ij·r_ij − ½ (rᵀS_i r + rᵀS_j r),  S = ½(∇v + ∇vᵀ),
//   û_i − û_j = u_i − u_j − ½ (∇u_i + ∇u_j)·r_ij,
// the two slopes van Leer limited (their harmonic mean, 0 unless of one
// sign), the result of the raw difference's sign and never larger.
// DC forms the slopes, ∇q_i = (1/ρ_i) Σ_j m_j (q_j − q_i) ∇_iW over the
// moving neighbours, REC_SLOPES floats a particle (S: xx yy zz xy xz yz,
// then ∇u), in P.slopes, which is null where the reconstruction is off.
#pragma once

#include "../math.cuh"

#ifndef REC_SLOPES
#error "REC_SLOPES comes from aerosph_sph::physics::reconstruction (src/defines.rs)"
#endif

// Adds neighbour j's m_j (q_j − q_i) ∇_iW: dv = v_j − v_i, du = u_j − u_i.
__device__ __forceinline__ void rec_add(float* s, float mj, float dv0, float dv1, float dv2, float du,
                                        float gw0, float gw1, float gw2) {
    s[0] += mj * dv0 * gw0;
    s[1] += mj * dv1 * gw1;
    s[2] += mj * dv2 * gw2;
    s[3] += mj * 0.5f * (dv0 * gw1 + dv1 * gw0);
    s[4] += mj * 0.5f * (dv0 * gw2 + dv2 * gw0);
    s[5] += mj * 0.5f * (dv1 * gw2 + dv2 * gw1);
    s[6] += mj * du * gw0;
    s[7] += mj * du * gw1;
    s[8] += mj * du * gw2;
}

// rᵀ S r of particle i's velocity slopes.
__device__ __forceinline__ float rec_velocity_slope(const float* __restrict__ slopes, int i, float d0, float d1,
                                                    float d2) {
    const float* s = slopes + REC_SLOPES * i;
    return s[0] * d0 * d0 + s[1] * d1 * d1 + s[2] * d2 * d2 +
           2.0f * (s[3] * d0 * d1 + s[4] * d0 * d2 + s[5] * d1 * d2);
}

// ∇u·r of particle i's energy slope.
__device__ __forceinline__ float rec_energy_slope(const float* __restrict__ slopes, int i, float d0, float d1,
                                                  float d2) {
    const float* s = slopes + REC_SLOPES * i;
    return s[6] * d0 + s[7] * d1 + s[8] * d2;
}

// The reconstructed difference from the raw one and the two slopes.
__device__ __forceinline__ float rec_limited(float delta, float s_i, float s_j) {
    float ss = s_i * s_j;
    if (ss <= 0.0f) return delta;
    float slope = 2.0f * ss / (s_i + s_j);
    if (slope * delta <= 0.0f) return delta;
    return fabsf(slope) >= fabsf(delta) ? 0.0f : delta - slope;
}
