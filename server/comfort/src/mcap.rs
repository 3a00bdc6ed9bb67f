//! `study.mcap`: the aggregation as `foxglove.Grid` messages for Foxglove,
//! one message per channel (API.md): `/study/ratio/<direction>` (fields
//! `ratio`, `gust_factor`), `/study/v5` (Lawson) or `/study/p_exceed_5`
//! (NEN 8100), `/study/class` (−1 where not judged), `/study/safety`,
//! `/study/p_exceed_15`, `/study/p_exceed_20`. Values are little-endian
//! FLOAT32, NaN where a value does not exist; the grid's pose is its
//! corner (0, 0) in the model frame `model`.

use crate::aggregate::Aggregate;
use crate::criteria::Measure;
use crate::error::ComfortError;
use crate::grid::Sample;
use foxglove::Encode;
use foxglove::messages::packed_element_field::NumericType;
use foxglove::messages::{Grid, PackedElementField, Pose, Quaternion, Timestamp, Vector2, Vector3};
use std::collections::BTreeMap;
use std::io::{Cursor, Write};

/// The frame the grids are posed in.
pub const FRAME_ID: &str = "model";

/// The topic of a direction's ratios: `/study/ratio/270` or `/study/ratio/22.5`.
pub fn ratio_topic(direction_deg: f64) -> String {
    format!("/study/ratio/{direction_deg}")
}

/// Writes the study's grids to `w` as one MCAP file.
pub fn write_study_mcap(w: &mut impl Write, agg: &Aggregate) -> Result<(), ComfortError> {
    let err = |e: mcap::McapError| ComfortError::Mcap(e.to_string());
    let mut out = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .library(concat!("aerosph-comfort/", env!("CARGO_PKG_VERSION")))
        .create(Cursor::new(Vec::new()))
        .map_err(err)?;
    let schema = Grid::get_schema()
        .ok_or_else(|| ComfortError::Mcap("foxglove.Grid has no schema".into()))?;
    let schema_id = out
        .add_schema(&schema.name, &schema.encoding, &schema.data)
        .map_err(err)?;
    for (topic, grid) in grids(agg) {
        let mut data = Vec::new();
        grid.encode(&mut data)
            .map_err(|e| ComfortError::Mcap(e.to_string()))?;
        let channel = out
            .add_channel(
                schema_id,
                &topic,
                &Grid::get_message_encoding(),
                &BTreeMap::new(),
            )
            .map_err(err)?;
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: 0,
            log_time: 0,
            publish_time: 0,
        };
        out.write_to_known_channel(&header, &data).map_err(err)?;
    }
    out.finish().map_err(err)?;
    let bytes = out.into_inner().into_inner();
    w.write_all(&bytes)
        .map_err(|e| ComfortError::Mcap(e.to_string()))
}

/// Every channel's topic and grid.
fn grids(agg: &Aggregate) -> Vec<(String, Grid)> {
    let mut out = Vec::new();
    for d in &agg.directions {
        let (ratio, gust): (Vec<f32>, Vec<f32>) = d
            .cells
            .iter()
            .map(|s| match s {
                Sample::Fluid { ratio, gust_factor } => (*ratio as f32, *gust_factor as f32),
                _ => (f32::NAN, f32::NAN),
            })
            .unzip();
        out.push((
            ratio_topic(d.direction_deg),
            grid(agg, &[("ratio", ratio), ("gust_factor", gust)]),
        ));
    }
    let field = |name: &'static str, f: &dyn Fn(&crate::aggregate::CellResult) -> f64| {
        (
            format!("/study/{name}"),
            grid(
                agg,
                &[(name, agg.cells.iter().map(|c| f(c) as f32).collect())],
            ),
        )
    };
    out.push(match agg.scheme.measure {
        Measure::V5 => field("v5", &|c| c.v5_m_s),
        Measure::PExceed5 => field("p_exceed_5", &|c| c.p_exceed_5),
    });
    out.push(field("class", &|c| f64::from(c.class)));
    out.push(field("safety", &|c| f64::from(c.safety)));
    out.push(field("p_exceed_15", &|c| c.p_exceed_15));
    out.push(field("p_exceed_20", &|c| c.p_exceed_20));
    out
}

/// A Grid of the common grid with interleaved FLOAT32 fields.
fn grid(agg: &Aggregate, fields: &[(&str, Vec<f32>)]) -> Grid {
    let g = &agg.grid;
    let mut data = Vec::with_capacity(g.len() * fields.len() * 4);
    for i in 0..g.len() {
        for (_, v) in fields {
            data.extend_from_slice(&v[i].to_le_bytes());
        }
    }
    let stride = 4 * fields.len() as u32;
    Grid {
        // One study, no time: every grid at t = 0, like its log time.
        timestamp: Some(Timestamp::new(0, 0)),
        frame_id: FRAME_ID.to_string(),
        pose: Some(Pose {
            position: Some(Vector3 {
                x: g.origin_m[0],
                y: g.origin_m[1],
                z: g.z_m,
            }),
            orientation: Some(Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            }),
        }),
        column_count: g.columns as u32,
        cell_size: Some(Vector2 {
            x: g.cell_m,
            y: g.cell_m,
        }),
        row_stride: stride * g.columns as u32,
        cell_stride: stride,
        fields: fields
            .iter()
            .enumerate()
            .map(|(k, (name, _))| PackedElementField {
                name: name.to_string(),
                offset: 4 * k as u32,
                r#type: NumericType::Float32 as i32,
            })
            .collect(),
        data: data.into(),
    }
}
