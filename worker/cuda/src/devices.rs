//! The ventilation devices as `kernels/devices.cu` takes them: the fans
//! by value (`struct Fans`, at most `MAX_FANS`), one aspirator's box per
//! `sink_take` launch, and the sink totals on the device, read only when
//! asked (`Backend::sink_totals`).

use aerosph_sph::devices::{Devices, MAX_FANS, Region, Removed};
use cudarc::driver::{DeviceRepr, ValidAsZeroBits};

/// Threads of the one block of `sink_take` (`SINK_THREADS`).
pub const SINK_THREADS: u32 = 1024;

/// `struct FanBox`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FanBoxArg {
    pub min: [f32; 3],
    pub max: [f32; 3],
    pub vel: [f32; 3],
    pub inv_tau: f32,
}

/// `struct Fans`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FansArg {
    pub f: [FanBoxArg; MAX_FANS],
    pub n: i32,
    pub pad: i32,
}

// SAFETY: f32 and i32 only, the C layout of `struct Fans`.
unsafe impl DeviceRepr for FansArg {}

/// `struct SinkBox`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SinkBoxArg {
    pub min: [f32; 3],
    pub max: [f32; 3],
}

// SAFETY: six f32, the C layout of `struct SinkBox`.
unsafe impl DeviceRepr for SinkBoxArg {}

/// `struct SinkTotal`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SinkTotalArg {
    pub count: u64,
    pub volume: f64,
}

// SAFETY: a u64 and an f64, the C layout of `struct SinkTotal`; zero bits
// are zero totals.
unsafe impl DeviceRepr for SinkTotalArg {}
unsafe impl ValidAsZeroBits for SinkTotalArg {}

/// The fans of `d` as the kernel takes them (validated: at most MAX_FANS).
pub fn fans_arg(d: &Devices) -> FansArg {
    let mut a = FansArg::default();
    for (slot, f) in a.f.iter_mut().zip(&d.fans) {
        *slot = FanBoxArg {
            min: f.region.min,
            max: f.region.max,
            vel: f.velocity,
            inv_tau: f.inv_tau,
        };
    }
    a.n = d.fans.len().min(MAX_FANS) as i32;
    a
}

pub fn sink_box(r: &Region) -> SinkBoxArg {
    SinkBoxArg {
        min: r.min,
        max: r.max,
    }
}

pub fn removed(t: &SinkTotalArg) -> Removed {
    Removed {
        count: t.count,
        volume_m3: t.volume,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_args_have_the_sizes_of_the_c_structs() {
        // tests/host/stages.cpp asserts the same sizes of devices.cu's.
        assert_eq!(std::mem::size_of::<FanBoxArg>(), 40);
        assert_eq!(std::mem::size_of::<FansArg>(), MAX_FANS * 40 + 8);
        assert_eq!(std::mem::size_of::<SinkBoxArg>(), 24);
        assert_eq!(std::mem::size_of::<SinkTotalArg>(), 16);
    }
}
