//! Does a claimed job fit this worker's free memory? Checked before the
//! layout is built (its allocation is the first large one), so a job too
//! large for the machine fails permanently with a clear message instead of
//! the allocator aborting the worker, the lease expiring, and the next
//! worker dying the same way.
//!
//! The particle count is the job's `estimate` (the server's plan, from the
//! same geometry and tunnel code the worker runs); the bytes per particle
//! are the measured figures the estimate uses. A CUDA job needs device
//! memory for the run and host memory for at least its host copy of the
//! state. Free memory is `/proc/meminfo` `MemAvailable` and the device's
//! free memory, each capped by `--memory-limit` (an ops and test knob).

use aerosph_api::Device;
use aerosph_api::estimate::{CPU_BYTES_PER_PARTICLE, CUDA_BYTES_PER_PARTICLE};

/// Host bytes per particle of a CUDA job, a lower bound: the host `State`'s
/// arrays (25 of them, 142 B) and the layout's site (12 B). Its peak is
/// higher, so the check refuses only what surely cannot run.
pub const CUDA_HOST_BYTES_PER_PARTICLE: f64 = 154.0;

/// The memory a job needs, bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Need {
    pub host: u64,
    /// 0 for a CPU job.
    pub device: u64,
}

/// The memory free for a job now, bytes; `None` where it cannot be read
/// (that side is then not checked).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Free {
    pub host: Option<u64>,
    pub device: Option<u64>,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MemoryError {
    #[error(
        "the job needs about {} of host memory for {particles} particles on the {backend} \
         backend, but this worker has {} free (MemAvailable, or --memory-limit); use a coarser \
         resolution.particle_spacing_m or fewer resolution.target_particles",
        gb(*need), gb(*free)
    )]
    Host {
        particles: u64,
        backend: &'static str,
        need: u64,
        free: u64,
    },
    #[error(
        "the job needs about {} of GPU memory for {particles} particles, but the device has {} \
         free (or --memory-limit); use a coarser resolution.particle_spacing_m or fewer \
         resolution.target_particles",
        gb(*need), gb(*free)
    )]
    Device {
        particles: u64,
        need: u64,
        free: u64,
    },
}

/// Bytes for a person: GB, or MB below one GB.
fn gb(bytes: u64) -> String {
    if bytes >= 1_000_000_000 {
        format!("{:.2} GB", bytes as f64 / 1e9)
    } else {
        format!("{:.1} MB", bytes as f64 / 1e6)
    }
}

fn bytes(particles: u64, per_particle: f64) -> u64 {
    (particles as f64 * per_particle)
        .ceil()
        .min(u64::MAX as f64) as u64
}

/// What `particles` need on `backend`.
pub fn need(particles: u64, backend: Device) -> Need {
    match backend {
        Device::Cuda => Need {
            host: bytes(particles, CUDA_HOST_BYTES_PER_PARTICLE),
            device: bytes(particles, CUDA_BYTES_PER_PARTICLE),
        },
        Device::Cpu | Device::Auto => Need {
            host: bytes(particles, CPU_BYTES_PER_PARTICLE),
            device: 0,
        },
    }
}

/// Refuses a job whose `need` exceeds what is `free`.
pub fn check(particles: u64, backend: Device, free: Free) -> Result<(), MemoryError> {
    let n = need(particles, backend);
    if let Some(f) = free.host
        && n.host > f
    {
        return Err(MemoryError::Host {
            particles,
            backend: backend.as_str(),
            need: n.host,
            free: f,
        });
    }
    if let Some(f) = free.device
        && n.device > f
    {
        return Err(MemoryError::Device {
            particles,
            need: n.device,
            free: f,
        });
    }
    Ok(())
}

/// `MemAvailable` of a `/proc/meminfo` text, bytes.
pub fn mem_available(meminfo: &str) -> Option<u64> {
    meminfo
        .lines()
        .find(|l| l.starts_with("MemAvailable:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|kb| kb.parse::<u64>().ok())
        .map(|kb| kb.saturating_mul(1024))
}

fn capped(v: Option<u64>, limit: Option<u64>) -> Option<u64> {
    match (v, limit) {
        (Some(v), Some(l)) => Some(v.min(l)),
        (v, l) => v.or(l),
    }
}

/// What is free now for a job on `backend`, each side capped by `limit`.
/// Reads the device (a CUDA call): run it off the async threads.
pub fn free_now(backend: Device, limit: Option<u64>) -> Free {
    let host = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|s| mem_available(&s));
    let device = match backend {
        Device::Cuda => aerosph_cuda::free_memory().ok(),
        Device::Cpu | Device::Auto => None,
    };
    Free {
        host: capped(host, limit),
        device: if backend == Device::Cuda {
            capped(device, limit)
        } else {
            None
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GB: u64 = 1_000_000_000;

    #[test]
    fn a_cpu_job_is_refused_beyond_the_free_host_memory() {
        // 5e8 particles at 461 B: 230.5 GB.
        let free = Free {
            host: Some(64 * GB),
            device: None,
        };
        let e = check(500_000_000, Device::Cpu, free).unwrap_err();
        assert_eq!(
            e,
            MemoryError::Host {
                particles: 500_000_000,
                backend: "cpu",
                need: 230_500_000_000,
                free: 64 * GB
            }
        );
        let msg = e.to_string();
        assert!(
            msg.contains("230.50 GB") && msg.contains("64.00 GB"),
            "{msg}"
        );
        assert!(msg.contains("resolution."), "{msg}");
        // 1e8 particles (46.1 GB) fit; so does anything where nothing is known.
        assert!(check(100_000_000, Device::Cpu, free).is_ok());
        assert!(check(u64::MAX, Device::Cpu, Free::default()).is_ok());
    }

    #[test]
    fn a_cuda_job_needs_both_device_and_host_memory() {
        let free = Free {
            host: Some(256 * GB),
            device: Some(80 * GB),
        };
        // 5e8 particles: 59.3 GB on the device, 77 GB on the host.
        assert!(check(500_000_000, Device::Cuda, free).is_ok());
        // 1e9: 118.6 GB on the device.
        assert!(matches!(
            check(1_000_000_000, Device::Cuda, free),
            Err(MemoryError::Device {
                need: 118_600_000_000,
                ..
            })
        ));
        // A small host refuses 5e8 even with device memory to spare.
        let small_host = Free {
            host: Some(32 * GB),
            ..free
        };
        assert!(matches!(
            check(500_000_000, Device::Cuda, small_host),
            Err(MemoryError::Host {
                backend: "cuda",
                ..
            })
        ));
    }

    #[test]
    fn mem_available_and_the_limit() {
        let meminfo = "MemTotal:       16384000 kB\nMemFree:         1000000 kB\n\
                       MemAvailable:    8000000 kB\nBuffers:          1000 kB\n";
        assert_eq!(mem_available(meminfo), Some(8_192_000_000));
        assert_eq!(mem_available("MemTotal: 1 kB\n"), None);
        assert_eq!(capped(Some(10), Some(3)), Some(3));
        assert_eq!(capped(None, Some(3)), Some(3));
        assert_eq!(capped(Some(10), None), Some(10));
        // The limit caps this machine's real free memory.
        let f = free_now(Device::Cpu, Some(1000));
        assert_eq!(f.host, Some(1000));
        assert_eq!(f.device, None);
    }
}
