//! Where and when a tracer is released: positions uniform in the
//! release's box from the counter hash (seeded, the same on every
//! backend), times uniform over [start, end] by tracer order.

use super::Release;
use super::rng::{STREAM_RELEASE, hash, uniform};

/// The release position of tracer `id` (global id) of `r`.
pub fn position(r: &Release, seed: u32, id: u32) -> [f32; 3] {
    let p: [f32; 3] = std::array::from_fn(|a| {
        let u = uniform(hash(seed, id, 0, STREAM_RELEASE + a as u32));
        r.min[a] + u * (r.max[a] - r.min[a])
    });
    let [c, s] = r.to_wind;
    [c * p[0] + s * p[1], -s * p[0] + c * p[1], p[2]]
}

/// The release time of the `k`-th tracer of `r` (cell-centred in time, so
/// a release over [0, T] spreads evenly and an instant one is at start).
pub fn time(r: &Release, k: u32) -> f64 {
    if r.count == 0 {
        return r.start_s;
    }
    r.start_s + (r.end_s - r.start_s) * (k as f64 + 0.5) / r.count as f64
}
