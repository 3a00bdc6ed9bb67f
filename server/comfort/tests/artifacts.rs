//! `run` end to end on a synthetic study: the maps decoded pixel by pixel,
//! `study.mcap` read back with the mcap crate, the report's rows.

mod common;

use aerosph_api::Criteria;
use aerosph_comfort::criteria::scheme;
use aerosph_comfort::render::{BUILDING, MapKind, render_map};
use aerosph_comfort::{ReportArea, ReportProbe, StudyInputs, run};
use common::*;
use prost::Message as _;

/// West half calm (ratio 0.2: V5 = 1.7 m/s, sitting), east half windy
/// (ratio 1.5: V5 = 13 m/s, uncomfortable, unsafe for all), a 4 m × 4 m
/// building at the centre; gem = mean, so the gust factor is 1.
fn study() -> StudyInputs {
    let speed = |c: u32, r: u32| {
        let building = (4..6).contains(&c) && (4..6).contains(&r);
        (!building).then_some(if c < 5 { 2.0 } else { 15.0 })
    };
    let mut directions = Vec::new();
    for d in [0.0, 90.0, 180.0, 270.0] {
        let mut f = field(d, [-10.0, -10.0], 2.0, (10, 10), speed);
        f.gem_m_s = Some(f.mean_speed_m_s.clone());
        directions.push(f);
    }
    let square = [[-2.0, -2.0], [2.0, -2.0], [2.0, 2.0], [-2.0, 2.0]];
    StudyInputs {
        title: "Test site".into(),
        climate: climate(
            [0.0, 90.0, 180.0, 270.0]
                .iter()
                .map(|&d| sector(d, 0.25, 5.0, 2.0))
                .collect(),
        ),
        criteria: Criteria::LawsonLddc,
        directions,
        probes: vec![
            ReportProbe {
                name: "bench, west".into(),
                xy_m: [-7.0, 3.0],
            },
            ReportProbe {
                name: "roof".into(),
                xy_m: [0.0, 0.0],
            },
            ReportProbe {
                name: "far".into(),
                xy_m: [50.0, 0.0],
            },
        ],
        areas: vec![ReportArea {
            name: "plaza".into(),
            min_m: [-10.0, -10.0],
            max_m: [10.0, -6.0],
        }],
        outline: (0..4).map(|k| [square[k], square[(k + 1) % 4]]).collect(),
    }
}

fn decode(png_bytes: &[u8]) -> (usize, usize, Vec<u8>) {
    let dec = png::Decoder::new(png_bytes);
    let mut reader = dec.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    buf.truncate(info.buffer_size());
    (info.width as usize, info.height as usize, buf)
}

#[test]
fn run_writes_every_artifact() {
    let out = run(&study()).unwrap();
    let names: Vec<&str> = out.artifacts.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "study.mcap",
            "comfort.png",
            "safety.png",
            "wind_rose.png",
            "report.json",
            "report.csv"
        ]
    );
    let json: serde_json::Value = serde_json::from_slice(&out.artifacts[4].1).unwrap();
    assert_eq!(json, out.report);
    // Measured gusts everywhere: no constant-gust warning.
    assert!(out.warnings.is_empty(), "{:?}", out.warnings);
    for (name, bytes) in &out.artifacts[1..4] {
        let (w, h, _) = decode(bytes);
        assert!(w >= 600 && h >= 500, "{name}: {w} × {h}");
    }
}

#[test]
fn the_maps_show_class_colours_the_building_and_a_legend() {
    let i = study();
    let out = run(&i).unwrap();
    let png_bytes = &out
        .artifacts
        .iter()
        .find(|(n, _)| n == "comfort.png")
        .unwrap()
        .1;
    let lawson = scheme(Criteria::LawsonLddc).unwrap();
    // Rebuild the aggregate to learn the plot's placement; the PNG must be the same.
    let (grid, samples) = aerosph_comfort::grid::common_grid(&i.directions).unwrap();
    let agg = aerosph_comfort::aggregate::aggregate(lawson, &i.climate, grid, samples);
    let map = render_map(&agg, MapKind::Comfort, &i.title, &i.outline, &out.warnings).unwrap();
    assert_eq!(&map.png, png_bytes);
    let (w, h, rgb) = decode(png_bytes);
    assert_eq!((w, h), (map.width, map.height));
    let at = |xy: [f64; 2]| {
        let [x, y] = map.plot.to_px(xy[0], xy[1]);
        let k = (y as usize * w + x as usize) * 3;
        [rgb[k], rgb[k + 1], rgb[k + 2]]
    };
    assert_eq!(at([-6.0, -3.0]), lawson.comfort[0].colour, "west: sitting");
    assert_eq!(
        at([7.0, -3.0]),
        lawson.comfort[4].colour,
        "east: uncomfortable"
    );
    assert_eq!(at([0.5, 0.5]), BUILDING);
    let [x, y, lw, lh] = map.legend;
    let inked = (y..y + lh)
        .flat_map(|yy| (x..x + lw).map(move |xx| (xx as usize, yy as usize)))
        .filter(|&(xx, yy)| rgb[(yy * w + xx) * 3..][..3] != [255, 255, 255])
        .count();
    assert!(inked > 2000, "legend pixels {inked}");
    let safety = render_map(&agg, MapKind::Safety, &i.title, &i.outline, &[]).unwrap();
    let (sw, _, srgb) = decode(&safety.png);
    let px = |xy: [f64; 2]| {
        let [x, y] = safety.plot.to_px(xy[0], xy[1]);
        let k = (y as usize * sw + x as usize) * 3;
        [srgb[k], srgb[k + 1], srgb[k + 2]]
    };
    assert_eq!(px([-6.0, -3.0]), lawson.safety[0].colour);
    assert_eq!(
        px([7.0, -3.0]),
        lawson.safety[2].colour,
        "P(>20) = e^-7.1 > 0.022 %"
    );
}

#[test]
fn study_mcap_reads_back_with_its_channels_and_values() {
    let out = run(&study()).unwrap();
    let bytes = &out.artifacts[0].1;
    let mut topics = Vec::new();
    let mut class = None;
    let mut ratio = None;
    for m in mcap::MessageStream::new(bytes).unwrap() {
        let m = m.unwrap();
        assert_eq!(m.channel.schema.as_ref().unwrap().name, "foxglove.Grid");
        topics.push(m.channel.topic.clone());
        let g = foxglove::messages::Grid::decode(&m.data[..]).unwrap();
        let value = |cell: usize, field: usize| {
            let o = cell * g.cell_stride as usize + 4 * field;
            f32::from_le_bytes(g.data[o..o + 4].try_into().unwrap())
        };
        match m.channel.topic.as_str() {
            "/study/class" => class = Some((value(0, 0), value(9, 0), value(44, 0))),
            "/study/ratio/90" => {
                let names: Vec<&str> = g.fields.iter().map(|f| f.name.as_str()).collect();
                assert_eq!(names, ["ratio", "gust_factor"]);
                ratio = Some((value(0, 0), value(0, 1), value(44, 0)));
            }
            _ => {}
        }
        assert_eq!((g.column_count, g.cell_size.unwrap().x), (10, 2.0));
    }
    assert_eq!(
        topics,
        [
            "/study/ratio/0",
            "/study/ratio/90",
            "/study/ratio/180",
            "/study/ratio/270",
            "/study/v5",
            "/study/class",
            "/study/safety",
            "/study/p_exceed_15",
            "/study/p_exceed_20",
        ]
    );
    // Cell 0 sitting, cell 9 (east) uncomfortable, cell 44 inside the building.
    assert_eq!(class, Some((0.0, 4.0, -1.0)));
    let (r, g, solid) = ratio.unwrap();
    assert_eq!((r, g), (0.2, 1.0));
    assert!(solid.is_nan());
}

#[test]
fn the_report_has_probes_and_areas_with_the_worst_direction() {
    let out = run(&study()).unwrap();
    let rows = out.report["rows"].as_array().unwrap();
    let row = |name: &str| rows.iter().find(|r| r["name"] == name).unwrap();
    let west = row("bench, west");
    assert_eq!(west["class_label"], "sitting");
    let v5 = 0.2 * 5.0 * (-(0.05f64).ln()).sqrt();
    assert!((west["v5_m_s"].as_f64().unwrap() - v5).abs() < 1e-6);
    // Four equal sectors and equal ratios: the first direction contributes as much as any.
    assert_eq!(west["worst_direction_deg"], 0.0);
    assert_eq!(row("roof")["class"], -1);
    assert_eq!(row("far")["cells"], 0);
    let plaza = row("plaza");
    assert_eq!(
        (plaza["class_label"].as_str(), plaza["cells"].as_u64()),
        (Some("uncomfortable"), Some(20))
    );
    assert_eq!(plaza["safety_label"], "unsafe for all");
    let csv = String::from_utf8(out.artifacts[5].1.clone()).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 5);
    assert!(
        lines[1].starts_with("\"bench, west\",probe,1,"),
        "{}",
        lines[1]
    );
    assert!(
        lines[2].starts_with("roof,probe,0,,,,,-1,not judged,"),
        "{}",
        lines[2]
    );
}
