//! The scenario's ventilation devices in the solver, and what they did:
//! each box (model frame) becomes the axis-aligned box that holds it in
//! the wind frame (exact for the four axis-aligned wind directions, the
//! hull of the turned box otherwise), each fan's velocity is turned with
//! it and gets its relaxation time (`aerosph_sph::physics::fan`), each
//! aspirator's flow becomes a particle rate (one lattice cell of volume
//! per particle, `aerosph_sph::physics::aspirator`). The fans' mean
//! velocity is measured on the snapshots inside the averaging window;
//! `summary.json` `devices[]` reports set and achieved values per device.

use aerosph_api::{VentilationDevice, VentilationKind};
use aerosph_fields::average::AverageWindow;
use aerosph_geometry::frame::WindFrame;
use aerosph_sph::devices::{Aspirator, DeviceRun, Devices, Fan, Region};
use aerosph_sph::diagnostics::StepDiagnostics;
use aerosph_sph::observer::{Control, Observer, Snapshot, TracerSnapshot};
use aerosph_sph::physics::{aspirator, fan};
use aerosph_sph::resume::Checkpoint;
use aerosph_sph::state::GAS;

/// The wind-frame box that holds the model-frame box `min`–`max`.
pub fn wind_region(frame: &WindFrame, min: [f64; 3], max: [f64; 3]) -> Region {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for k in 0..8 {
        let corner = [
            if k & 1 == 0 { min[0] } else { max[0] },
            if k & 2 == 0 { min[1] } else { max[1] },
            if k & 4 == 0 { min[2] } else { max[2] },
        ];
        let w = frame.to_wind(corner);
        for c in 0..3 {
            lo[c] = lo[c].min(w[c]);
            hi[c] = hi[c].max(w[c]);
        }
    }
    Region {
        min: lo.map(|v| v as f32),
        max: hi.map(|v| v as f32),
    }
}

/// |û| · extent: the box's length along the unit vector û (a fan's
/// through-flow length), and its area seen along û.
fn along(min: [f64; 3], max: [f64; 3], u: [f64; 3]) -> (f64, f64) {
    let e = [max[0] - min[0], max[1] - min[1], max[2] - min[2]];
    let face = [e[1] * e[2], e[0] * e[2], e[0] * e[1]];
    let length = (0..3).map(|c| u[c].abs() * e[c]).sum();
    let area = (0..3).map(|c| u[c].abs() * face[c]).sum();
    (length, area)
}

fn unit(v: [f64; 3]) -> ([f64; 3], f64) {
    let s = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if s > 0.0 {
        ([v[0] / s, v[1] / s, v[2] / s], s)
    } else {
        ([0.0; 3], 0.0)
    }
}

/// The solver's devices of a scenario: `spacing_m` the lattice spacing
/// (a particle's volume is its cube), `dt_s` the expected step.
pub fn solver_devices(
    list: &[VentilationDevice],
    frame: &WindFrame,
    spacing_m: f64,
    dt_s: f64,
) -> DeviceRun {
    let mut d = Devices::default();
    for dev in list {
        let b = &dev.box_m;
        let region = wind_region(frame, b.min, b.max);
        match dev.kind {
            VentilationKind::Fan => {
                let v = dev.velocity_m_s.unwrap_or([0.0; 3]);
                let (u, speed) = unit(v);
                let (length, _) = along(b.min, b.max, u);
                let tau = fan::relaxation_time(length, speed, dt_s);
                d.fans.push(Fan {
                    region,
                    velocity: frame.to_wind(v).map(|x| x as f32),
                    inv_tau: (1.0 / tau) as f32,
                });
            }
            VentilationKind::Aspirator => d.aspirators.push(Aspirator {
                region,
                rate_per_s: aspirator::rate(dev.flow_m3_s.unwrap_or(0.0), spacing_m.powi(3)),
            }),
        }
    }
    DeviceRun::new(d)
}

/// The fans' air: per fan, the sum of the gas velocities inside its
/// (wind-frame) box over the snapshots in the window, and their count.
pub struct FanMeter {
    regions: Vec<Region>,
    window: AverageWindow,
    sums: Vec<([f64; 3], u64)>,
}

impl FanMeter {
    pub fn new(run: &DeviceRun, window: AverageWindow) -> FanMeter {
        let regions: Vec<Region> = run.devices.fans.iter().map(|f| f.region).collect();
        FanMeter {
            sums: vec![([0.0; 3], 0); regions.len()],
            regions,
            window,
        }
    }

    pub fn record(&mut self, snap: &Snapshot) {
        let t = snap.time;
        if self.regions.is_empty() || t < self.window.start_s || t > self.window.end_s {
            return;
        }
        let s = snap.state;
        for (r, (sum, n)) in self.regions.iter().zip(&mut self.sums) {
            for i in 0..s.len() {
                if s.kind[i] == GAS && r.contains(s.pos[i]) {
                    for (acc, v) in sum.iter_mut().zip(s.vel[i]) {
                        *acc += v as f64;
                    }
                    *n += 1;
                }
            }
        }
    }

    /// Fan k's mean velocity, wind frame (None: no sample).
    fn mean(&self, k: usize) -> Option<[f64; 3]> {
        let (s, n) = self.sums.get(k)?;
        (*n > 0).then(|| s.map(|v| v / *n as f64))
    }
}

/// The run's observer with the fans' meter beside it.
pub struct Metered<'a, O: Observer> {
    pub inner: &'a mut O,
    pub meter: &'a mut FanMeter,
}

impl<O: Observer> Observer for Metered<'_, O> {
    fn on_step(&mut self, step: &StepDiagnostics) -> Control {
        self.inner.on_step(step)
    }
    fn on_snapshot(&mut self, snapshot: &Snapshot) {
        self.meter.record(snapshot);
        self.inner.on_snapshot(snapshot);
    }
    fn checkpoint_due(&mut self, control: Control) -> bool {
        self.inner.checkpoint_due(control)
    }
    fn on_checkpoint(&mut self, checkpoint: Checkpoint) {
        self.inner.on_checkpoint(checkpoint);
    }
    // Forwarded too: the trait's default would drop every tracer snapshot.
    fn on_tracers(&mut self, snapshot: &TracerSnapshot) {
        self.inner.on_tracers(snapshot);
    }
}

/// `summary.json` `devices[]`, model frame.
pub fn summary(
    list: &[VentilationDevice],
    frame: &WindFrame,
    run: &DeviceRun,
    meter: &FanMeter,
) -> serde_json::Value {
    let flows = run.achieved_flows();
    let (mut fan_k, mut asp_k) = (0, 0);
    let entries: Vec<serde_json::Value> = list
        .iter()
        .map(|dev| match dev.kind {
            VentilationKind::Fan => {
                let k = fan_k;
                fan_k += 1;
                let v = dev.velocity_m_s.unwrap_or([0.0; 3]);
                let (u, speed) = unit(v);
                let (_, area) = along(dev.box_m.min, dev.box_m.max, u);
                let mean = meter.mean(k).map(|m| frame.to_model(m));
                let achieved = mean.map(|m| area * (m[0] * u[0] + m[1] * u[1] + m[2] * u[2]));
                serde_json::json!({
                    "name": dev.name, "kind": "fan",
                    "set_flow_m3_s": area * speed, "achieved_flow_m3_s": achieved,
                    "set_velocity_m_s": v, "achieved_mean_velocity_m_s": mean,
                })
            }
            VentilationKind::Aspirator => {
                let k = asp_k;
                asp_k += 1;
                serde_json::json!({
                    "name": dev.name, "kind": "aspirator",
                    "set_flow_m3_s": dev.flow_m3_s, "achieved_flow_m3_s": flows.get(k),
                    "set_velocity_m_s": null, "achieved_mean_velocity_m_s": null,
                })
            }
        })
        .collect();
    serde_json::Value::Array(entries)
}

#[cfg(test)]
mod tests {
    use super::*;
    use aerosph_api::DeviceBox;

    #[test]
    fn boxes_and_velocities_turn_into_the_wind_frame() {
        // Wind from the north: the wind frame's +x is the model's −y.
        let frame = WindFrame::from_direction(0.0).unwrap_or_else(|e| panic!("{e}"));
        let r = wind_region(&frame, [1.0, 2.0, 0.0], [3.0, 6.0, 1.0]);
        assert!(
            (r.min[0] + 6.0).abs() < 1e-5 && (r.max[0] + 2.0).abs() < 1e-5,
            "{r:?}"
        );
        assert!(
            (r.min[1] - 1.0).abs() < 1e-5 && (r.max[1] - 3.0).abs() < 1e-5,
            "{r:?}"
        );
        let list = vec![
            VentilationDevice {
                name: "f".into(),
                kind: VentilationKind::Fan,
                box_m: DeviceBox {
                    min: [0.0, 0.0, 0.0],
                    max: [2.0, 8.0, 1.0],
                },
                velocity_m_s: Some([0.0, -4.0, 0.0]),
                flow_m3_s: None,
            },
            VentilationDevice {
                name: "a".into(),
                kind: VentilationKind::Aspirator,
                box_m: DeviceBox {
                    min: [0.0, 0.0, 0.0],
                    max: [1.0, 1.0, 1.0],
                },
                velocity_m_s: None,
                flow_m3_s: Some(2.0),
            },
        ];
        let run = solver_devices(&list, &frame, 0.5, 1e-4);
        let f = run.devices.fans[0];
        // Blowing south = downwind: +x of the wind frame.
        assert!((f.velocity[0] - 4.0).abs() < 1e-5 && f.velocity[1].abs() < 1e-5);
        // 8 m along U at 4 m/s: τ = 0.02 · 2 s.
        assert!(
            (1.0 / f.inv_tau as f64 - 0.04).abs() < 1e-6,
            "{}",
            f.inv_tau
        );
        // 2 m³/s of 0.125 m³ particles.
        assert!((run.devices.aspirators[0].rate_per_s - 16.0).abs() < 1e-12);
        let meter = FanMeter::new(&run, AverageWindow::second_half(1.0));
        let s = summary(&list, &frame, &run, &meter);
        assert_eq!(s[0]["set_flow_m3_s"], 8.0);
        assert_eq!(s[1]["set_flow_m3_s"], 2.0);
        assert!(s[0]["achieved_mean_velocity_m_s"].is_null());
    }
}
