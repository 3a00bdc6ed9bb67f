//! Is there a usable CUDA device here? Answered without ever panicking, so
//! that `--backend auto` can fall back to the CPU with a reason.

use cudarc::driver::{CudaContext, sys};
use std::fmt;

/// What `probe` found: the first CUDA device.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DeviceInfo {
    pub name: String,
    pub memory_bytes: u64,
    /// (major, minor), e.g. (9, 0) for an H100.
    pub compute_capability: (u32, u32),
    pub multiprocessors: u32,
    /// Driver API version, e.g. 13000 for CUDA 13.0.
    pub driver_version: i32,
}

impl DeviceInfo {
    /// The NVRTC target for this device, e.g. `compute_90`.
    pub fn nvrtc_arch(&self) -> String {
        format!(
            "compute_{}{}",
            self.compute_capability.0, self.compute_capability.1
        )
    }
}

impl fmt::Display for DeviceInfo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} ({:.1} GiB, compute capability {}.{}, {} SMs, driver API {})",
            self.name,
            self.memory_bytes as f64 / (1u64 << 30) as f64,
            self.compute_capability.0,
            self.compute_capability.1,
            self.multiprocessors,
            self.driver_version
        )
    }
}

pub use crate::error::CudaUnavailable;

/// Looks for device 0 and for NVRTC. Never panics: a missing or broken
/// driver is an `Err` with the reason.
pub fn probe() -> Result<DeviceInfo, CudaUnavailable> {
    // cudarc's dynamic loader panics on a missing symbol; a driver too old
    // for the symbols we need must still only mean "no CUDA here".
    let quiet = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let outcome = std::panic::catch_unwind(probe_inner);
    std::panic::set_hook(quiet);
    match outcome {
        Ok(r) => r,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown panic".into());
            Err(CudaUnavailable::Panicked(msg))
        }
    }
}

fn probe_inner() -> Result<DeviceInfo, CudaUnavailable> {
    // SAFETY: only tries to dlopen the library by its known names.
    if !unsafe { sys::is_culib_present() } {
        return Err(CudaUnavailable::NoDriver);
    }
    let count = CudaContext::device_count().map_err(|e| CudaUnavailable::Driver(e.to_string()))?;
    if count < 1 {
        return Err(CudaUnavailable::NoDevice);
    }
    let ctx = CudaContext::new(0).map_err(|e| CudaUnavailable::Driver(e.to_string()))?;
    let err = |e: cudarc::driver::DriverError| CudaUnavailable::Driver(e.to_string());
    let name = ctx.name().map_err(err)?;
    let memory_bytes = ctx.total_mem().map_err(err)? as u64;
    let (major, minor) = ctx.compute_capability().map_err(err)?;
    let multiprocessors = ctx
        .attribute(sys::CUdevice_attribute::CU_DEVICE_ATTRIBUTE_MULTIPROCESSOR_COUNT)
        .map_err(err)?;
    let mut driver_version = 0i32;
    // SAFETY: writes one int through a valid pointer.
    unsafe { sys::cuDriverGetVersion(&mut driver_version) }
        .result()
        .map_err(err)?;
    if !crate::compile::nvrtc_present() {
        return Err(CudaUnavailable::NoNvrtc);
    }
    Ok(DeviceInfo {
        name,
        memory_bytes,
        compute_capability: (major.max(0) as u32, minor.max(0) as u32),
        multiprocessors: multiprocessors.max(0) as u32,
        driver_version,
    })
}

/// Free memory of device 0 now, bytes: what a new job may still allocate
/// there (other processes' and this one's allocations excluded). Call it
/// only after [`probe`] found a device.
pub fn free_memory() -> Result<u64, CudaUnavailable> {
    let ctx = CudaContext::new(0).map_err(|e| CudaUnavailable::Driver(e.to_string()))?;
    let (free, _total) = ctx
        .mem_get_info()
        .map_err(|e| CudaUnavailable::Driver(e.to_string()))?;
    Ok(free as u64)
}
