//! The driver's side of the devices: sets them on the backend, works out
//! each step's sink counts from the aspirators' quotas, and reports what
//! the aspirators took.

use serde::{Deserialize, Serialize};

use super::{Devices, Removed, SinkBook};
use crate::backend::Backend;
use crate::error::SolverError;

/// A run's devices and the aspirators' account (part of the driver's
/// state: a resumed run carries it on).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DeviceRun {
    pub devices: Devices,
    pub book: SinkBook,
    /// Simulated seconds over which the aspirators have been owed air.
    pub sink_time_s: f64,
    /// Totals taken before this backend's `set_devices` (a resumed run's
    /// earlier part), added to the backend's own.
    #[serde(default)]
    pub before: Vec<(u64, f64)>,
}

impl DeviceRun {
    pub fn new(devices: Devices) -> DeviceRun {
        let n = devices.aspirators.len();
        DeviceRun {
            devices,
            book: SinkBook::new(n),
            sink_time_s: 0.0,
            before: vec![(0, 0.0); n],
        }
    }

    /// Hands the devices to a freshly uploaded backend; the backend's sink
    /// totals start at zero, so what was taken so far moves to `before`.
    pub fn start(&mut self, backend: &mut dyn Backend) -> Result<(), SolverError> {
        if self.devices.is_empty() {
            return Ok(());
        }
        self.devices.validate()?;
        let n = self.devices.aspirators.len();
        if self.book.quotas.len() != n {
            self.book = SinkBook::new(n);
        }
        self.before = (0..n)
            .map(|k| (self.book.removed[k], self.book.removed_volume_m3[k]))
            .collect();
        backend.set_devices(&self.devices)
    }

    /// The sink stage of a step that follows one of `dt_prev` (none: the
    /// first step, nothing owed yet).
    pub fn sink(
        &mut self,
        backend: &mut dyn Backend,
        dt_prev: Option<f64>,
    ) -> Result<(), SolverError> {
        let Some(dt) = dt_prev else { return Ok(()) };
        if self.devices.aspirators.is_empty() {
            return Ok(());
        }
        let counts: Vec<u32> = self
            .devices
            .aspirators
            .iter()
            .zip(&mut self.book.quotas)
            .map(|(a, q)| {
                let n = q.due(a.rate_per_s, dt);
                // Asked is settled: a shortfall shows in the achieved flow
                // instead of a burst later (and needs no read-back).
                q.took(n, 1.0);
                n
            })
            .collect();
        self.sink_time_s += dt;
        backend.sink(&counts)
    }

    /// Reads the backend's totals into the book (a host read: at the end
    /// and at checkpoints, not every step).
    pub fn collect(&mut self, backend: &mut dyn Backend) -> Result<(), SolverError> {
        if self.devices.aspirators.is_empty() {
            return Ok(());
        }
        let got: Vec<Removed> = backend.sink_totals()?;
        for (k, r) in got.iter().enumerate().take(self.book.removed.len()) {
            let (c0, v0) = self.before.get(k).copied().unwrap_or((0, 0.0));
            self.book.removed[k] = c0 + r.count;
            self.book.removed_volume_m3[k] = v0 + r.volume_m3;
        }
        Ok(())
    }

    /// Each aspirator's achieved volume flow, m³/s (after `collect`).
    pub fn achieved_flows(&self) -> Vec<f64> {
        self.book
            .removed_volume_m3
            .iter()
            .map(|v| {
                if self.sink_time_s > 0.0 {
                    v / self.sink_time_s
                } else {
                    0.0
                }
            })
            .collect()
    }
}
