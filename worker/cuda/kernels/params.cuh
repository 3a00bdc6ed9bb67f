// The run's parameters, as src/params.rs PhysArg lays them out (one
// struct passed by value to every stage).
#pragma once

#include "layout.cuh"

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
    float inlet_relax_rate;     // 1/τ of physics/inlet.cuh (0: none)
    float pad;
};

__device__ __forceinline__ float h_of(const P& p, const Phys& ph, int i) {
    return p.h ? p.h[i] : ph.h_const;
}
