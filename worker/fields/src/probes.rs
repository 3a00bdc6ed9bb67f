//! Probes: the interpolated state at named points, recorded over time.

use serde::{Deserialize, Serialize};

use crate::frame::FrameTransform;
use crate::grid::CellClass;
use crate::interpolate::{self, sample_at_model};
use crate::neighbours::CellIndex;
use crate::particles::Particles;
use crate::slice::KELVIN_OFFSET;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Probe {
    pub name: String,
    /// In the model frame.
    pub position_m: [f64; 3],
}

/// One probe reading; the values are `None` where the probe is inside a
/// solid or outside the domain (`class` says which).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProbeSample {
    pub name: String,
    /// Model frame, m.
    pub position_m: [f64; 3],
    pub sim_time_s: f64,
    pub class: CellClass,
    pub speed_m_s: Option<f64>,
    pub velocity_m_s: Option<[f64; 3]>,
    pub p_pert_pa: Option<f64>,
    pub temperature_c: Option<f64>,
}

/// Velocity in model axes.
pub fn sample_probe(
    p: &Particles,
    index: &CellIndex,
    frame: &FrameTransform,
    probe: &Probe,
    t: f64,
) -> ProbeSample {
    let s = sample_at_model(p, index, frame, probe.position_m);
    let fluid = s.class == CellClass::Fluid;
    let v = s.values;
    ProbeSample {
        name: probe.name.clone(),
        position_m: probe.position_m,
        sim_time_s: t,
        class: s.class,
        speed_m_s: fluid.then(|| s.speed()),
        velocity_m_s: fluid.then_some([v[interpolate::UX], v[interpolate::UY], v[interpolate::UZ]]),
        p_pert_pa: fluid.then_some(v[interpolate::P_PERT]),
        temperature_c: fluid.then(|| v[interpolate::TEMPERATURE_K] - KELVIN_OFFSET),
    }
}

/// The whole time series of one probe, column-oriented (compact JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct ProbeSeries {
    pub name: String,
    pub position_m: [f64; 3],
    pub sim_time_s: Vec<f64>,
    pub speed_m_s: Vec<Option<f64>>,
    pub velocity_m_s: Vec<Option<[f64; 3]>>,
    pub p_pert_pa: Vec<Option<f64>>,
    pub temperature_c: Vec<Option<f64>>,
}

/// Records every probe at every snapshot (serialisable for checkpoints).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ProbeRecorder {
    probes: Vec<Probe>,
    series: Vec<ProbeSeries>,
}

impl ProbeRecorder {
    pub fn new(probes: Vec<Probe>) -> ProbeRecorder {
        let series = probes
            .iter()
            .map(|p| ProbeSeries {
                name: p.name.clone(),
                position_m: p.position_m,
                ..Default::default()
            })
            .collect();
        ProbeRecorder { probes, series }
    }

    pub fn is_empty(&self) -> bool {
        self.probes.is_empty()
    }

    /// Samples every probe and appends to the series; returns this snapshot's readings.
    pub fn record(
        &mut self,
        p: &Particles,
        index: &CellIndex,
        frame: &FrameTransform,
        t: f64,
    ) -> Vec<ProbeSample> {
        let samples: Vec<ProbeSample> = self
            .probes
            .iter()
            .map(|probe| sample_probe(p, index, frame, probe, t))
            .collect();
        for (series, s) in self.series.iter_mut().zip(&samples) {
            series.sim_time_s.push(t);
            series.speed_m_s.push(s.speed_m_s);
            series.velocity_m_s.push(s.velocity_m_s);
            series.p_pert_pa.push(s.p_pert_pa);
            series.temperature_c.push(s.temperature_c);
        }
        samples
    }

    pub fn series(&self) -> &[ProbeSeries] {
        &self.series
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::Kind;

    #[test]
    fn records_series_and_masks_solid_probe() {
        let mut p = Particles::default();
        for k in 0..6 {
            for j in 0..6 {
                for i in 0..6 {
                    let solid = k == 0;
                    let kind = if solid { Kind::Fixed } else { Kind::Gas };
                    let v = if solid {
                        [0.0; 3]
                    } else {
                        [k as f32, 0.0, 0.0]
                    };
                    p.push(
                        [i as f32, j as f32, k as f32],
                        v,
                        1.2,
                        1.2,
                        1.2,
                        5.0,
                        293.15,
                        kind,
                    );
                }
            }
        }
        let index = CellIndex::build(&p);
        let mut rec = ProbeRecorder::new(vec![
            Probe {
                name: "air".into(),
                position_m: [2.5, 2.5, 3.25],
            },
            Probe {
                name: "ground".into(),
                position_m: [2.5, 2.5, 0.0],
            },
        ]);
        // Wind frame turned a quarter: wind-frame +x is model +y.
        let frame = FrameTransform {
            yaw_rad: std::f64::consts::FRAC_PI_2,
            origin_m: [0.0; 3],
        };
        let model = |w: [f64; 3]| frame.point_to_model(w);
        rec.probes[0].position_m = model([2.5, 2.5, 3.25]);
        rec.probes[1].position_m = model([2.5, 2.5, 0.0]);
        let s = rec.record(&p, &index, &frame, 1.0);
        rec.record(&p, &index, &frame, 2.0);
        let v = s[0].velocity_m_s.unwrap();
        assert!(v[0].abs() < 1e-5 && (v[1] - 3.25).abs() < 1e-5, "{v:?}");
        assert!((s[0].speed_m_s.unwrap() - 3.25).abs() < 1e-5);
        assert!((s[0].temperature_c.unwrap() - 20.0).abs() < 1e-4);
        assert_eq!(s[1].class, CellClass::Solid);
        assert_eq!(s[1].speed_m_s, None);
        assert_eq!(rec.series()[0].sim_time_s, vec![1.0, 2.0]);
        let json = serde_json::to_value(rec.series()).unwrap();
        assert_eq!(json[1]["speed_m_s"], serde_json::json!([null, null]));
    }
}
