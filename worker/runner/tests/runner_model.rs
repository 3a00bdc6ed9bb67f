//! The building in every result, and maps on one colour scale: a real job
//! (a box off the origin, wind from 30°, so the wind frame is no axis
//! permutation) against the in-process server. `result.mcap` and each
//! segment carry the model as a `foxglove.SceneUpdate` on `/model`, read
//! back both with the `mcap` crate and with the independent Python reader
//! (`tests/e2e/read_mcap.py`); its triangles are the STL's and sit where
//! the point cloud has its hole; `snapshots/model.vtp` parses; every speed
//! map of the job records the same colour range as `summary.json`; the
//! box, lower than three spacings, draws the coarse-model warning.

mod common;

use aerosph_geometry::samples::cuboid;
use aerosph_runner::{DeviceOffer, WorkerConfig, run_worker};
use common::{Mock, WORKER_TOKEN};
use foxglove::messages::{PointCloud, SceneUpdate};
use prost::Message as _;
use tokio_util::sync::CancellationToken;

const MIN: [f64; 3] = [-0.4, -0.6, 0.0];
const MAX: [f64; 3] = [0.8, 0.0, 1.0];
/// 1 m of model height is 2.9 spacings: the coarse-model warning's case.
const SPACING: f64 = 0.34;

fn scenario() -> serde_json::Value {
    serde_json::json!({
        "wind": {"speed_m_s": 5.0, "direction_deg": 30.0, "reference_height_m": 1.0,
                 "profile": {"kind": "uniform"}},
        "resolution": {"particle_spacing_m": SPACING},
        "domain": {"upstream_m": 2.0, "downstream_m": 2.5, "lateral_m": 1.5, "height_m": 2.0},
        "duration_s": 0.02,
        "outputs": {"snapshot_interval_s": 0.02,
                    "slice_heights_m": [0.5], "vertical_slices": [{"axis": "y", "offset_m": -0.3}],
                    "point_cloud_stride": 1},
        "backend": "cpu"
    })
}

fn messages(bytes: &[u8]) -> Vec<mcap::Message<'static>> {
    mcap::MessageStream::new(bytes)
        .expect("mcap stream")
        .map(|m| m.expect("message"))
        .collect()
}

/// The one `/model` scene of a file: checks its channel and decodes it.
fn scene(bytes: &[u8]) -> (u64, SceneUpdate) {
    let msgs: Vec<_> = messages(bytes)
        .into_iter()
        .filter(|m| m.channel.topic == "/model")
        .collect();
    assert_eq!(msgs.len(), 1, "one /model message");
    let schema = msgs[0].channel.schema.as_ref().expect("a schema");
    assert_eq!(schema.name, "foxglove.SceneUpdate");
    assert_eq!(msgs[0].channel.message_encoding, "protobuf");
    (
        msgs[0].log_time,
        SceneUpdate::decode(&*msgs[0].data).unwrap(),
    )
}

/// The scene's triangle corners.
fn corners(s: &SceneUpdate) -> Vec<[f64; 3]> {
    let t = &s.entities[0].triangles[0];
    t.indices
        .iter()
        .map(|&i| {
            let p = t.points[i as usize];
            [p.x, p.y, p.z]
        })
        .collect()
}

fn png_text(bytes: &[u8], key: &str) -> Option<String> {
    let reader = png::Decoder::new(bytes).read_info().expect("PNG header");
    reader
        .info()
        .uncompressed_latin1_text
        .iter()
        .find(|t| t.keyword == key)
        .map(|t| t.text.clone())
}

/// The Python reader's JSON for `bytes`, or `None` (SKIPPED) outside CI
/// when tests/.venv is missing.
fn python_reader(bytes: &[u8]) -> Option<serde_json::Value> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let python = std::env::var("E2E_PY")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|_| root.join("tests/.venv/bin/python"));
    if !python.exists() {
        let ci = std::env::var("CI").is_ok_and(|v| v == "true" || v == "1");
        assert!(
            !ci,
            "{} missing in CI (tests/run.sh installs it)",
            python.display()
        );
        eprintln!("SKIPPED the Python reader: {} missing", python.display());
        return None;
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("result.mcap");
    std::fs::write(&path, bytes).unwrap();
    let out = std::process::Command::new(&python)
        .arg(root.join("tests/e2e/read_mcap.py"))
        .arg(&path)
        .output()
        .expect("python runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(serde_json::from_slice(&out.stdout).expect("one JSON line"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn results_carry_the_model_in_place_and_maps_share_one_scale() {
    let mock = Mock::start().await;
    let dir = tempfile::tempdir().unwrap();
    let model = cuboid(MIN, MAX);
    let mut stl = Vec::new();
    aerosph_geometry::stl::write_binary(&mut stl, &model).unwrap();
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
    let result = &rec.artifacts["result.mcap"];

    // The scene: the STL's 12 triangles (f32 in the file), vertex for
    // vertex, in the model frame.
    let f32_exact = |v: [f64; 3]| v.map(|c| c as f32 as f64);
    let (t0, s) = scene(result);
    assert_eq!(t0, 0, "written at the start");
    let e = &s.entities[0];
    assert_eq!(e.frame_id, "model");
    let pts = corners(&s);
    assert_eq!(pts.len(), 3 * model.len());
    for (k, tri) in model.triangles.iter().enumerate() {
        for j in 0..3 {
            assert_eq!(pts[3 * k + j], f32_exact(tri.vertices[j]));
        }
    }

    // The same frame as the points: the initial cloud's gas avoids the box
    // and comes within a spacing and a half of it.
    let cloud = messages(result)
        .into_iter()
        .find(|m| m.channel.topic == "/particles")
        .map(|m| PointCloud::decode(&*m.data).unwrap())
        .unwrap();
    assert_eq!(cloud.frame_id, e.frame_id);
    let gas = aerosph_runner::mcap::decode_point_cloud(&cloud).unwrap();
    let mut nearest = f64::INFINITY;
    for p in &gas {
        let q = p.position.map(f64::from);
        let outside = (0..3)
            .map(|a| (MIN[a] - q[a]).max(q[a] - MAX[a]).max(0.0))
            .map(|d| d * d)
            .sum::<f64>()
            .sqrt();
        let inside = (0..3).all(|a| q[a] > MIN[a] + 0.05 && q[a] < MAX[a] - 0.05);
        assert!(!inside, "gas particle {q:?} inside the model's box");
        if q[2] > 0.2 && q[2] < 0.8 {
            nearest = nearest.min(outside);
        }
    }
    assert!(
        nearest < 1.5 * SPACING,
        "nearest gas {nearest} m from the box"
    );

    // Every segment opens with the model, at its own start.
    for name in ["snapshots/000000.mcap", "snapshots/000001.mcap"] {
        let (t, seg) = scene(&rec.artifacts[name]);
        assert_eq!(corners(&seg).len(), 36, "{name}");
        let first = messages(&rec.artifacts[name])
            .iter()
            .map(|m| m.log_time)
            .min()
            .unwrap();
        assert_eq!(t, first, "{name}");
    }

    // The independent reader sees the same scene.
    if let Some(py) = python_reader(result) {
        assert_eq!(py["schemas"]["/model"], "foxglove.SceneUpdate");
        assert_eq!(py["topics"]["/model"], 1);
        let sc = &py["scenes"]["/model"];
        assert_eq!(sc["triangles"], 12);
        assert_eq!(sc["frames"], serde_json::json!(["model"]));
        assert_eq!(
            sc["bbox"],
            serde_json::json!([f32_exact(MIN), f32_exact(MAX)])
        );
    }

    // model.vtp: the triangles as VTK polygons.
    let vtp = &rec.artifacts["snapshots/model.vtp"];
    let at = vtp
        .windows(13)
        .position(|w| w == b"<AppendedData")
        .expect("appended data");
    let mut head = String::from_utf8(vtp[..at].to_vec()).unwrap();
    head.push_str("</VTKFile>");
    let doc = roxmltree::Document::parse(&head).expect("model.vtp header is XML");
    let piece = doc.descendants().find(|n| n.has_tag_name("Piece")).unwrap();
    assert_eq!(piece.attribute("NumberOfPolys"), Some("12"));
    assert_eq!(piece.attribute("NumberOfPoints"), Some("8"));

    // The box's 1 m height spans 2.9 spacings of 0.34 m (its wind-frame
    // width and depth, 1.34 and 1.12 m, more than 3): the run says it cannot
    // resolve the shape, in summary.json and in the job's log.
    let summary = &rec.completed[0].summary;
    let codes: Vec<&str> = summary["warnings"]
        .as_array()
        .expect("summary.json warnings")
        .iter()
        .filter_map(|w| w["code"].as_str())
        .collect();
    assert_eq!(codes, ["coarse_model"], "{}", summary["warnings"]);
    let logged = rec.heartbeats.iter().flat_map(|h| &h.log);
    assert!(
        logged
            .filter(|l| l.starts_with("warning (coarse_model)"))
            .count()
            == 1,
        "the log says it once"
    );

    // One colour scale for every speed map of the job, as summary.json says.
    let scale = &summary["fields"]["colour_scale"];
    let top = scale["speed_m_s"][1].as_f64().unwrap();
    // Uniform 5 m/s inflow with 1.5× headroom, rounded up: 8 m/s.
    assert_eq!(top, 8.0);
    let mut speed_maps = 0;
    for (name, bytes) in rec.artifacts.iter().filter(|(n, _)| n.ends_with(".png")) {
        if let Ok(out) = std::env::var("AEROSPH_TEST_IMAGES") {
            // To look at the maps: AEROSPH_TEST_IMAGES=<dir>.
            let path = std::path::Path::new(&out).join(name.replace('/', "_"));
            std::fs::write(path, bytes).unwrap();
        }
        let range = png_text(bytes, "aerosph:colour_range").expect("range recorded");
        if name.starts_with("slices/rms_") {
            // The statistics maps (urms, TI, gem) have scales of their own.
        } else if name.ends_with("speed_ratio.png") {
            assert_eq!(range, format!("0 {}", top / 5.0), "{name}");
        } else {
            assert_eq!(range, format!("0 {top}"), "{name}");
            speed_maps += 1;
        }
        assert!(
            png_text(bytes, "aerosph:max").is_some(),
            "{name} marks its maximum"
        );
    }
    // z = 0.5 m, the pedestrian plane and y = -0.3 m, snapshot and mean
    // (the two snapshots, 0.02 s apart, share their one-decimal names).
    assert_eq!(
        speed_maps,
        6,
        "{:?}",
        rec.artifacts.keys().collect::<Vec<_>>()
    );
}
