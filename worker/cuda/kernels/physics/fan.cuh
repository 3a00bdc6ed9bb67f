// Fan: a momentum source relaxing the air in a box toward a set velocity,
//   dv/dt += (U_set − v) / τ,
// τ the fan's relaxation time (aerosph_sph::physics::fan, where τ is
// chosen and justified); the host passes 1/τ.
#pragma once

// Adds the fan's acceleration on velocity (vx, vy, vz) to (ax, ay, az).
__device__ __forceinline__ void fan_accelerate(const float u_set[3], float inv_tau, float vx,
                                               float vy, float vz, float& ax, float& ay,
                                               float& az) {
    ax += (u_set[0] - vx) * inv_tau;
    ay += (u_set[1] - vy) * inv_tau;
    az += (u_set[2] - vz) * inv_tau;
}
