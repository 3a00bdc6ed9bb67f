//! The turbulence statistics' points and running sums as checkpoint
//! sections (`stats_points`: f32 × 3 a point, `stats_sums`: f64 ×
//! `SUMS_PER_POINT` a point, raw little-endian), present only when the run
//! keeps statistics: the sums resume bit for bit.

use aerosph_sph::stats::{SUMS_PER_POINT, StatsSums};

use super::format::{CheckpointError, Parsed, Section};

/// The most points a checkpoint may hold (bounds the allocation: a slice
/// grid is at most a few 10⁵ cells, and there are few slices).
pub const MAX_POINTS: u64 = 1 << 26;

const POINTS: &str = "stats_points";
const SUMS: &str = "stats_sums";

pub fn sections(sums: &StatsSums) -> Vec<Section<'_>> {
    use bytemuck::cast_slice as b;
    vec![
        Section {
            name: POINTS,
            bytes: b(&sums.points),
        },
        Section {
            name: SUMS,
            bytes: b(&sums.sums),
        },
    ]
}

/// The sums of a parsed checkpoint; None when it has no statistics.
pub fn read(p: &Parsed<'_>) -> Result<Option<StatsSums>, CheckpointError> {
    if !p.sections.iter().any(|(n, _)| n == POINTS) {
        return Ok(None);
    }
    let (points, sums) = (p.section(POINTS)?, p.section(SUMS)?);
    let n = points.raw_len / 12;
    if points.raw_len % 12 != 0 || n > MAX_POINTS || sums.raw_len != n * 8 * SUMS_PER_POINT as u64 {
        return Err(CheckpointError::Mismatch(format!(
            "statistics of {} and {} bytes: not {SUMS_PER_POINT} sums for each of up to {MAX_POINTS} points",
            points.raw_len, sums.raw_len
        )));
    }
    let mut out = StatsSums::new(vec![[0.0; 3]; n as usize]);
    points.decompress_into(POINTS, bytemuck::cast_slice_mut(&mut out.points))?;
    sums.decompress_into(SUMS, bytemuck::cast_slice_mut(&mut out.sums))?;
    out.validate()
        .map_err(|e| CheckpointError::Malformed(e.to_string()))?;
    Ok(Some(out))
}
