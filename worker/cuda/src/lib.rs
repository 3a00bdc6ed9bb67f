//! The CUDA backend of the SPH solver (seed paper §2.4): the stages BC, SP,
//! DC, HFC and US as CUDA kernels in `kernels/*.cu`, compiled by NVRTC at
//! start for the device's architecture (PTX cached on disk by source hash)
//! and launched through cudarc with the driver loaded at run time, so the
//! crate builds and the CPU path runs on machines with no CUDA at all.

pub mod compile;
pub mod device;
pub mod error;
pub mod kernels;
pub mod launch;
pub mod probe;
pub mod sort;

pub use error::CudaError;
pub use probe::{CudaUnavailable, DeviceInfo, probe};
