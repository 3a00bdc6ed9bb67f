//! The passive tracers' arrays (`aerosph_sph::tracers::TracerState`) as
//! checkpoint sections `tracer_*`, beside the particle arrays; their
//! configuration and pending dt travel in the `run` section
//! ([`super::TracerRun`]). Every array is listed in both directions.

use aerosph_sph::tracers::TracerState;

use super::format::{CheckpointError, Parsed, Section};

/// The raw bytes of every tracer array, by name.
pub fn sections(s: &TracerState) -> Vec<Section<'_>> {
    use bytemuck::cast_slice as b;
    vec![
        Section {
            name: "tracer_pos",
            bytes: b(&s.pos),
        },
        Section {
            name: "tracer_start",
            bytes: b(&s.start),
        },
        Section {
            name: "tracer_slope",
            bytes: b(&s.slope),
        },
        Section {
            name: "tracer_release",
            bytes: b(&s.release),
        },
        Section {
            name: "tracer_age",
            bytes: b(&s.age),
        },
        Section {
            name: "tracer_status",
            bytes: &s.status,
        },
    ]
}

/// One array of exactly `n` elements from its section.
fn array<T: bytemuck::Pod + bytemuck::Zeroable>(
    parsed: &Parsed<'_>,
    name: &str,
    n: usize,
) -> Result<Vec<T>, CheckpointError> {
    let section = parsed.section(name)?;
    let size = std::mem::size_of::<T>() as u64;
    if section.raw_len != n as u64 * size {
        return Err(CheckpointError::Mismatch(format!(
            "tracer array {name} holds {} bytes, not {n} elements of {size} bytes",
            section.raw_len
        )));
    }
    let mut v = vec![T::zeroed(); n];
    section.decompress_into(name, bytemuck::cast_slice_mut(&mut v))?;
    Ok(v)
}

/// The `n` tracers of a parsed checkpoint (`pending_dt` from its run).
pub fn state(p: &Parsed<'_>, n: usize, pending_dt: f64) -> Result<TracerState, CheckpointError> {
    Ok(TracerState {
        pos: array(p, "tracer_pos", n)?,
        start: array(p, "tracer_start", n)?,
        slope: array(p, "tracer_slope", n)?,
        release: array(p, "tracer_release", n)?,
        age: array(p, "tracer_age", n)?,
        status: array(p, "tracer_status", n)?,
        pending_dt,
    })
}
