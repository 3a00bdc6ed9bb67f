// Artificial conductivity (Price 2008, J. Comput. Phys. 227, 10040) on
// the perturbation pressure (cpu/hfc.rs):
//   du_i/dt += Σ_j m_j α_u v_sig (u_i − u_j) / ρ̄ F r,  v_sig = √(|p'_i − p'_j| / ρ̄),
// F = (dW/dr)/r. Parameter: α_u = Phys.alpha_u.
#pragma once

#include "../math.cuh"

__device__ __forceinline__ void conductivity(float alpha_u, float m_j, float rho_i, float rho_j, float p_pert_i,
                                             float p_pert_j, float u_i, float u_j, float fw, float r, float& du) {
    float inv_rhoij = pair_rcp(0.5f * (rho_i + rho_j));
    float vsig = pair_sqrt(fabsf(p_pert_i - p_pert_j) * inv_rhoij);
    du += m_j * alpha_u * vsig * (u_i - u_j) * inv_rhoij * fw * r;
}
