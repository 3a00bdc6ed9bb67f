//! The CUDA backend of the SPH solver.
