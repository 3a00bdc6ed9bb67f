// The tunnel's inlet density (aerosph_sph::physics::inlet): an inflow
// particle's density follows continuity over its moving neighbours
// (hfc.cu, walls left out) and is relaxed toward ρ₀(z) at 1/τ =
// U_max / (2h) (Phys.inlet_relax_rate):
//   dρᵢ/dt = Σⱼ mⱼ (vᵢ − vⱼ)·∇ᵢWᵢⱼ (+ δ-SPH) − (ρᵢ − ρ₀(zᵢ)) / τ.
// Why and its source: the module doc of inlet.rs.
#pragma once

#ifndef INLET_GAS_REACH_H
#error "INLET_GAS_REACH_H comes from aerosph_sph::physics::inlet (src/defines.rs)"
#endif

// inlet.rs reaches_gas: an inflow particle farther upstream of the gas
// than two supports has a zero rate without its walk.
__device__ __forceinline__ bool inlet_reaches_gas(float x, float h, float inflow_end_x) {
    return x >= inflow_end_x - INLET_GAS_REACH_H * h;
}

__device__ __forceinline__ float inlet_density_step(float rho, float drho, float rho0, float rate, float dt) {
    return rho + dt * (drho - (rho - rho0) * rate);
}
