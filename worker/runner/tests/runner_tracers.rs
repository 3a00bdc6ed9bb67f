//! Passive tracers in a real job against the in-process server: a release
//! upwind of a box, a box zone around it and the model's inside. Read back
//! from `result.mcap` with the `mcap` crate: every `/tracers/zones` count
//! equals a direct count of that snapshot's `/tracers` points in the zone,
//! no tracer lies inside the model, the segments carry the same messages,
//! and `summary.json` has one `tracers[]` row per release and zone with
//! the entered count the clouds show.

mod common;

use std::collections::{BTreeMap, BTreeSet};

use aerosph_geometry::samples::cuboid;
use aerosph_runner::tracers::{ZoneRecord, decode_tracer_cloud};
use aerosph_runner::{DeviceOffer, WorkerConfig, run_worker};
use common::{Mock, WORKER_TOKEN};
use foxglove::messages::PointCloud;
use prost::Message as _;
use tokio_util::sync::CancellationToken;

const MIN: [f64; 3] = [-0.4, -0.6, 0.0];
const MAX: [f64; 3] = [0.8, 0.0, 1.0];
const SPACING: f64 = 0.25;
const ZONE: ([f64; 3], [f64; 3]) = ([-1.4, -1.2, 0.0], [-0.5, 0.6, 1.2]);

fn scenario() -> serde_json::Value {
    // Wind from the west (blows +x): the release is upwind of the box.
    serde_json::json!({
        "wind": {"speed_m_s": 5.0, "direction_deg": 270.0, "reference_height_m": 1.0,
                 "profile": {"kind": "uniform"}},
        "resolution": {"particle_spacing_m": SPACING},
        "domain": {"upstream_m": 2.0, "downstream_m": 2.5, "lateral_m": 1.5, "height_m": 2.0},
        "duration_s": 0.2,
        "outputs": {"snapshot_interval_s": 0.05, "slice_heights_m": [0.5], "vertical_slices": [],
                    "point_cloud_stride": 4},
        "backend": "cpu",
        "tracers": {
            "releases": [{"name": "midges", "box_m": {"min": [-1.6, -0.5, 0.3], "max": [-1.2, 0.0, 0.8]},
                          "count": 500, "start_s": 0.0, "end_s": 0.1,
                          "settling_speed_m_s": 0.2, "turbulent_diffusion": true}],
            "zones": [{"name": "front", "box_m": {"min": ZONE.0, "max": ZONE.1}},
                      {"name": "inside", "inside_model": true}]
        }
    })
}

fn messages(bytes: &[u8]) -> Vec<mcap::Message<'static>> {
    mcap::MessageStream::new(bytes)
        .expect("mcap stream")
        .map(|m| m.expect("message"))
        .collect()
}

fn inside(p: [f32; 3], lo: [f64; 3], hi: [f64; 3]) -> bool {
    (0..3).all(|a| p[a] as f64 >= lo[a] && p[a] as f64 <= hi[a])
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn zone_counts_are_the_clouds_counted_and_no_tracer_enters_the_model() {
    let mock = Mock::start().await;
    let dir = tempfile::tempdir().unwrap();
    let mut stl = Vec::new();
    aerosph_geometry::stl::write_binary(&mut stl, &cuboid(MIN, MAX)).unwrap();
    mock.queue_job(stl, scenario());
    let config = WorkerConfig {
        server_url: mock.url(),
        token: Some(WORKER_TOKEN.to_string()),
        offer: DeviceOffer::Cpu,
        work_dir: dir.path().to_path_buf(),
        worker_id: "test/cpu".into(),
        once: true,
        memory_limit: None,
    };
    run_worker(config, CancellationToken::new())
        .await
        .expect("job succeeds");
    let rec = mock.rec();
    assert!(
        rec.failed.is_empty(),
        "{:?}",
        rec.failed.first().map(|f| &f.error)
    );
    let result = messages(&rec.artifacts["result.mcap"]);
    let clouds: BTreeMap<u64, PointCloud> = result
        .iter()
        .filter(|m| m.channel.topic == "/tracers")
        .map(|m| (m.log_time, PointCloud::decode(&*m.data).unwrap()))
        .collect();
    let zones: BTreeMap<u64, ZoneRecord> = result
        .iter()
        .filter(|m| m.channel.topic == "/tracers/zones")
        .map(|m| (m.log_time, serde_json::from_slice(&m.data).unwrap()))
        .collect();
    assert!(clouds.len() >= 4, "{} tracer clouds", clouds.len());
    assert_eq!(
        clouds.keys().collect::<Vec<_>>(),
        zones.keys().collect::<Vec<_>>()
    );
    let mut seen_in_front = 0u64;
    for (t, cloud) in &clouds {
        assert_eq!(cloud.frame_id, "model");
        let pts = decode_tracer_cloud(cloud);
        let z = &zones[t];
        let front = pts.iter().filter(|p| inside(p.0, ZONE.0, ZONE.1)).count() as u64;
        assert_eq!(z.zones[0].zone, "front");
        assert_eq!(z.zones[0].count, front, "t = {t} ns");
        assert_eq!(z.zones[0].by_release, vec![front]);
        // The model is the box, as its fixed particles' lattice cells
        // resolve it (the cells of the sites inside it reach to within
        // half a spacing of its faces): no tracer inside that.
        let m = 0.5 * SPACING;
        let in_model = pts.iter().filter(|p| {
            (0..3).all(|a| (p.0[a] as f64) > MIN[a] + m && (p.0[a] as f64) < MAX[a] - m)
        });
        let bad: Vec<_> = in_model.collect();
        assert!(bad.is_empty(), "t = {t} ns: {bad:?}");
        assert_eq!(z.zones[1].count, 0);
        assert!(
            pts.iter()
                .all(|p| p.1 == 0 && p.2 >= 0.0 && p.2 <= 0.2 + 1e-6)
        );
        seen_in_front = seen_in_front.max(front);
    }
    assert!(
        seen_in_front > 0,
        "no tracer in the front zone at any snapshot"
    );

    // The last segment carries its snapshot's tracers too.
    let last_seg = rec
        .artifacts
        .keys()
        .filter(|k| k.starts_with("snapshots/") && k.ends_with(".mcap"))
        .max()
        .unwrap()
        .clone();
    let seg = messages(&rec.artifacts[&last_seg]);
    assert!(
        seg.iter().any(|m| m.channel.topic == "/tracers"),
        "{last_seg}"
    );

    // summary.json: one row per zone, entered as the clouds show at least.
    let summary: serde_json::Value =
        serde_json::from_slice(&rec.artifacts["summary.json"]).unwrap();
    let rows = summary["tracers"].as_array().expect("tracers rows");
    assert_eq!(rows.len(), 2);
    let front = &rows[0];
    assert_eq!(front["release"], "midges");
    assert_eq!(front["zone"], "front");
    let entered = front["entered"].as_u64().unwrap();
    assert!(
        entered >= seen_in_front && entered <= 500,
        "entered {entered}"
    );
    assert!((front["fraction_entered"].as_f64().unwrap() - entered as f64 / 500.0).abs() < 1e-12);
    assert!(front["first_arrival_s"].as_f64().is_some());
    assert!(front["mean_residence_s"].as_f64().unwrap() > 0.0);
    for k in ["deposited", "left"] {
        assert!(front[k].as_u64().is_some(), "{k}");
    }
    assert_eq!(rows[1]["zone"], "inside");
    assert_eq!(rows[1]["entered"], 0);
    let names: BTreeSet<&str> = rows.iter().map(|r| r["zone"].as_str().unwrap()).collect();
    assert_eq!(names.len(), 2);
}
