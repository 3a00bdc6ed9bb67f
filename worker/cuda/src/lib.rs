//! The CUDA backend of the SPH solver (seed paper §2.4): the stages BC, SP,
//! DC, HFC and US as CUDA kernels in `kernels/*.cu`, compiled by NVRTC at
//! start for the device's architecture (PTX cached on disk by source hash)
//! and launched through cudarc with the driver loaded at run time, so the
//! crate builds and the CPU path runs on machines with no CUDA at all.
//!
//! Every kernel mirrors the CPU backend's stage (aerosph_sph::cpu), so the
//! two can be compared stage by stage on the same uploaded state.

pub mod backend;
pub mod compile;
pub mod defines;
pub mod device;
pub mod devices;
pub mod download;
pub mod error;
pub mod kernels;
pub mod launch;
pub mod params;
pub mod probe;
pub mod sort;
pub mod state;
pub mod stats;
pub mod tracers;
pub mod tuning;

pub use backend::{CudaBackend, StageMs};
pub use download::DownloadStats;
pub use error::CudaError;
pub use probe::{CudaUnavailable, DeviceInfo, free_memory, probe};
pub use tuning::{KernelTuning, TuningError};
