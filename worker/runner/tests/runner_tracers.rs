//! Passive tracers in a real job against the in-process server: a release
//! upwind of a box, a box zone around it and the model's inside. Read back
//! from `result.mcap` with the `mcap` crate: every `/tracers/zones` count
//! equals a direct count of that snapshot's `/tracers` points in the zone,
//! no tracer lies inside the model, the segments carry the same messages,
//! and `summary.json` has one `tracers[]` row per release and zone with
//! the entered count the clouds show. The products on top: every
//! `/slices/tracers_<slice>` density grid holds, cell by cell, the final
//! cloud's airborne points counted here in that cell's layer, its map
//! `slices/tracers_<slice>.png` is uploaded with the colour range of those
//! counts, and `tracers/zones.json` is the `/tracers/zones` series.

mod common;

use std::collections::{BTreeMap, BTreeSet};

use aerosph_geometry::samples::cuboid;
use aerosph_runner::tracers::{ZoneRecord, ZoneSeries, decode_tracer_cloud};
use aerosph_runner::{DeviceOffer, WorkerConfig, run_worker};
use common::{Mock, WORKER_TOKEN};
use foxglove::messages::{Grid, PointCloud};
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

/// The `tEXt` chunk `key` of a PNG, walked chunk by chunk.
fn png_text(png: &[u8], key: &str) -> Option<String> {
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let mut at = 8;
    while at + 8 <= png.len() {
        let len = u32::from_be_bytes(png[at..at + 4].try_into().unwrap()) as usize;
        let data = &png[at + 8..at + 8 + len];
        if &png[at + 4..at + 8] == b"tEXt" {
            let nul = data.iter().position(|&b| b == 0)?;
            if &data[..nul] == key.as_bytes() {
                return Some(String::from_utf8_lossy(&data[nul + 1..]).into_owned());
            }
        }
        at += 12 + len;
    }
    None
}

/// A horizontal density grid against the airborne points counted here:
/// a point is in cell (a, b) when it lies in the cell's square and within
/// half a cell of the plane (the lower face in, the upper out). Returns
/// the points counted.
fn check_density(g: &Grid, airborne: &[[f32; 3]]) -> u64 {
    let q = g.pose.as_ref().unwrap().orientation.as_ref().unwrap();
    assert!((q.w.abs() - 1.0).abs() < 1e-12, "a plan: {q:?}");
    let o = g.pose.as_ref().unwrap().position.as_ref().unwrap();
    let cs = g.cell_size.as_ref().unwrap().x;
    let cols = g.column_count as usize;
    let rows = g.data.len() / g.row_stride as usize;
    let off = g
        .fields
        .iter()
        .find(|f| f.name == "tracers")
        .unwrap()
        .offset as usize;
    let mut want = vec![0u64; cols * rows];
    for p in airborne {
        let (dx, dy, dz) = (p[0] as f64 - o.x, p[1] as f64 - o.y, p[2] as f64 - o.z);
        let (a, b) = ((dx / cs).floor(), (dy / cs).floor());
        if dz >= -0.5 * cs && dz < 0.5 * cs && a >= 0.0 && b >= 0.0 {
            let (a, b) = (a as usize, b as usize);
            if a < cols && b < rows {
                want[b * cols + a] += 1;
            }
        }
    }
    for (i, w) in want.iter().enumerate() {
        let at = i * g.cell_stride as usize + off;
        let have = f32::from_le_bytes(g.data[at..at + 4].try_into().unwrap());
        assert_eq!(have, *w as f32, "cell {i} ({} of {cols} columns)", i % cols);
    }
    want.iter().sum()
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

    // The density maps: the final cloud's airborne tracers per cell.
    let (last_t, last_cloud) = clouds.iter().next_back().unwrap();
    let airborne: Vec<[f32; 3]> = decode_tracer_cloud(last_cloud)
        .into_iter()
        .filter(|p| p.3 == 1)
        .map(|p| p.0)
        .collect();
    let density: BTreeMap<&str, (u64, Grid)> = result
        .iter()
        .filter_map(|m| {
            let name = m.channel.topic.strip_prefix("/slices/tracers_")?;
            Some((name, (m.log_time, Grid::decode(&*m.data).unwrap())))
        })
        .collect();
    assert_eq!(
        density.keys().copied().collect::<Vec<_>>(),
        ["pedestrian", "z000p5m"]
    );
    let mut counted = 0;
    for (name, (t, g)) in &density {
        assert_eq!(t, last_t, "{name}: the final snapshot's");
        let n = check_density(g, &airborne);
        counted += n;
        let png = &rec.artifacts[&format!("slices/tracers_{name}.png")];
        let top = (0..g.data.len() / 4)
            .map(|k| f32::from_le_bytes(g.data[4 * k..4 * k + 4].try_into().unwrap()))
            .fold(1f32, f32::max);
        assert_eq!(
            png_text(png, "aerosph:colour_range").as_deref(),
            Some(format!("0 {top}").as_str()),
            "{name}"
        );
    }
    assert!(counted > 0, "no airborne tracer in any slice's layer");

    // tracers/zones.json: the /tracers/zones series, message for message.
    let series: ZoneSeries = serde_json::from_slice(&rec.artifacts["tracers/zones.json"]).unwrap();
    assert_eq!(series.releases, ["midges"]);
    assert_eq!(series.zones, ["front", "inside"]);
    assert_eq!(series.records, zones.values().cloned().collect::<Vec<_>>());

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
