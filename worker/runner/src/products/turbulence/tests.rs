use super::*;
use crate::products::{Products, ProductsConfig};
use aerosph_fields::slice::Axis;
use aerosph_fields::{Kind, Particles};
use aerosph_sph::stats::add_sample;
use prost::Message as _;

/// The wind blows toward the model's north-east: yaw 30°.
fn frame() -> FrameTransform {
    FrameTransform {
        yaw_rad: 30f64.to_radians(),
        origin_m: [1.0, -2.0, 0.0],
    }
}

fn config(dir: &std::path::Path) -> ProductsConfig {
    let mut cfg = ProductsConfig::new(
        dir.to_path_buf(),
        1.0,
        0.0,
        frame(),
        vec![4.0],
        vec![(Axis::Y, 0.0)],
        vec![Probe {
            name: "p1".into(),
            position_m: [2.0, 1.0, 1.75],
        }],
        8.0,
        4.0,
        4,
    );
    cfg.bounds = Some(([-10.0, -6.0, 0.0], [12.0, 6.0, 8.0]));
    cfg
}

/// Uniform particles at `speed` along the wind (+x of the wind frame), a
/// 3 × 3 × 4 m block of fixed particles at the model's origin.
fn snapshot(speed: f32) -> Particles {
    let f = frame();
    let mut p = Particles::default();
    for k in -1..9 {
        for j in -7i32..=7 {
            for i in -11i32..=13 {
                let q = [i as f64, j as f64, k as f64];
                let solid = k < 0 || (i.abs() <= 1 && j.abs() <= 1 && k < 4);
                let w = f.point_to_wind(q).map(|x| x as f32);
                let kind = if solid { Kind::Fixed } else { Kind::Gas };
                let v = if solid { [0.0; 3] } else { [speed, 0.0, 0.0] };
                p.push(w, v, 1.2, 1.2, 1.3, 0.0, 288.15, kind);
            }
        }
    }
    p
}

/// u = U + a sin(ωt) along the wind at every point, over whole periods.
fn sine_sums(layout: &StatsLayout, u0: f64, a: f64) -> StatsSums {
    let mut sums = layout.fresh_sums();
    for k in 0..60 {
        let u = u0 + a * (2.0 * std::f64::consts::PI * k as f64 / 20.0).sin();
        for w in sums.sums.chunks_mut(aerosph_sph::stats::SUMS_PER_POINT) {
            add_sample(w, [u, 0.0, 0.0, u]);
        }
    }
    sums
}

#[test]
fn the_points_are_every_cell_centre_then_the_probes_in_the_wind_frame() {
    let dir = tempfile::tempdir().unwrap();
    let products = Products::new(config(dir.path())).unwrap();
    let layout = products.stats_layout().unwrap();
    // z004m, pedestrian (22 × 12 cells each), y000m (22 × 8), one probe.
    assert_eq!(layout.points().len(), 2 * 22 * 12 + 22 * 8 + 1);
    let last = layout.points()[layout.points().len() - 1];
    let back = frame().point_to_model(last.map(|x| x as f64));
    for (a, b) in back.iter().zip([2.0, 1.0, 1.75]) {
        assert!((a - b).abs() < 1e-5, "{back:?}");
    }
    // Without fixed bounds the shapes are not known before the run.
    let mut cfg = config(dir.path());
    cfg.bounds = None;
    assert!(Products::new(cfg).unwrap().stats_layout().is_none());
}

#[test]
fn mean_and_rms_grids_come_from_the_sums_in_model_axes() {
    let dir = tempfile::tempdir().unwrap();
    let mut products = Products::new(config(dir.path())).unwrap();
    for (k, t) in [0.0, 2.0, 4.0].into_iter().enumerate() {
        products.snapshot(k as u64, t, &snapshot(3.0)).unwrap();
    }
    let layout = products.stats_layout().unwrap().clone();
    let (u0, a) = (10.0, 2.0);
    assert!(products.set_stats(sine_sums(&layout, u0, a)));
    // Sums of other points are refused.
    assert!(!products.set_stats(StatsSums::new(vec![[0.0; 3]])));
    let fin = products.finish().unwrap();

    let ped = fin
        .mean_grids
        .iter()
        .find(|g| g.name == "mean_pedestrian")
        .unwrap();
    let rms = fin
        .rms_grids
        .iter()
        .find(|g| g.name == "rms_pedestrian")
        .unwrap();
    assert_eq!(
        (rms.columns, rms.rows, rms.origin),
        (ped.columns, ped.rows, ped.origin)
    );
    let (s, c) = 30f64.to_radians().sin_cos();
    let sigma = a / 2f64.sqrt();
    let close = |x: f32, want: f64, what: &str| {
        assert!(
            (x as f64 - want).abs() <= 1e-5 * want.abs().max(1.0),
            "{what}: {x} vs {want}"
        )
    };
    let (mut fluid, mut solid) = (0, 0);
    for i in 0..ped.cells.len() {
        let get = |g: &Grid, f: &str| g.field(f).unwrap().values[i];
        match ped.cells[i] {
            CellClass::Fluid => {
                fluid += 1;
                // The sums' means, not the snapshots' 3 m/s.
                close(get(ped, "mean_speed"), u0, "mean speed");
                close(get(ped, "mean_ux"), u0 * c, "mean ux");
                close(get(ped, "mean_uy"), u0 * s, "mean uy");
                close(get(ped, "speed_ratio"), u0 / 8.0, "ratio");
                close(get(rms, "urms"), sigma * c, "urms");
                close(get(rms, "vrms"), sigma * s, "vrms");
                close(get(rms, "wrms"), 0.0, "wrms");
                close(get(rms, "ti"), sigma / u0, "ti");
                close(get(rms, "gem"), (u0 + 3.0 * sigma) / 1.85, "gem");
            }
            CellClass::Solid => {
                solid += 1;
                assert_eq!(rms.cells[i], CellClass::Solid);
                assert!(get(ped, "mean_speed").is_nan() && get(rms, "gem").is_nan());
            }
            CellClass::Empty => assert!(get(rms, "ti").is_nan()),
        }
    }
    assert!(
        fluid > 100 && solid > 0,
        "{fluid} fluid, {solid} solid cells"
    );
    let gem = pedestrian_gem(&fin.rms_grids).unwrap();
    assert_eq!(gem.len(), ped.cells.len());

    // The probes' statistics in the summary.
    let p = &fin.summary["probes"][0];
    assert_eq!(p["name"], "p1");
    assert!((p["mean_speed_m_s"].as_f64().unwrap() - u0).abs() < 1e-9);
    assert!((p["rms_speed_m_s"].as_f64().unwrap() - sigma).abs() < 1e-9);
    assert!((p["ti"].as_f64().unwrap() - sigma / u0).abs() < 1e-9);
    assert_eq!(p["stats_samples"], 60);
    assert_eq!(fin.summary["slices"][0]["stats_samples"], 60);
    let ti_png = fin
        .files
        .iter()
        .find(|f| f.name == "slices/rms_pedestrian_ti.png")
        .unwrap();
    assert_eq!(&std::fs::read(&ti_png.path).unwrap()[..4], b"\x89PNG");
}

#[test]
fn the_rms_channels_are_in_the_mcap_with_their_five_fields() {
    let dir = tempfile::tempdir().unwrap();
    let mut products = Products::new(config(dir.path())).unwrap();
    products.snapshot(0, 4.0, &snapshot(3.0)).unwrap();
    let layout = products.stats_layout().unwrap().clone();
    assert!(products.set_stats(sine_sums(&layout, 10.0, 1.0)));
    let fin = products.finish().unwrap();
    let mut bytes = std::io::Cursor::new(Vec::new());
    let metadata = crate::mcap::RunMetadata {
        job_id: "j".into(),
        model_id: "m".into(),
        model_sha256: "0".into(),
        scenario: serde_json::json!({}),
        solver_version: "test".into(),
        backend: "cpu".into(),
        device_name: "cpu".into(),
        worker_id: "w".into(),
        extra: Default::default(),
    };
    let mut w = crate::mcap::RunWriter::new(&mut bytes, &metadata).unwrap();
    Products::write_mean_mcap(&fin, &mut w).unwrap();
    w.finish().unwrap();
    let bytes = bytes.into_inner();
    let mut topics = Vec::new();
    for msg in mcap::MessageStream::new(&bytes).unwrap() {
        let msg = msg.unwrap();
        let g = foxglove::messages::Grid::decode(&msg.data[..]).unwrap();
        let names: Vec<String> = g.fields.iter().map(|f| f.name.clone()).collect();
        if msg.channel.topic.starts_with("/slices/rms_") {
            assert_eq!(names, ["urms", "vrms", "wrms", "ti", "gem"]);
        }
        if msg.channel.topic.starts_with("/slices/mean_") {
            assert_eq!(names[0], "mean_speed");
        }
        topics.push(msg.channel.topic.clone());
    }
    topics.sort();
    assert_eq!(
        topics,
        [
            "/slices/mean_pedestrian",
            "/slices/mean_y000m",
            "/slices/mean_z004m",
            "/slices/rms_pedestrian",
            "/slices/rms_y000m",
            "/slices/rms_z004m"
        ]
    );
}
