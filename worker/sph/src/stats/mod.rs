//! Turbulence statistics: running sums of the air velocity at a fixed set
//! of sample points (API.md v1.1 "Turbulence statistics in every job").
//!
//! The driver (`sim`) asks the backend for one sample per point at every
//! `every`-th step from `start_s` on (`Backend::stats_sample`, between HFC
//! and US, on the state the forces saw); the backend adds it to the sums it
//! keeps (on the device for CUDA) and copies them out only when asked (a
//! checkpoint, the end of the run). The state is [`SUMS_PER_POINT`] numbers
//! a point, whatever the run's length.
//!
//! # Cancellation
//! A variance from Σq and Σq² loses every digit the mean has over the
//! fluctuation (a 10 m/s wind with 1 cm/s gusts loses 8 of f64's 16). The
//! sums are therefore *shifted* (Chan, Golub & LeVeque 1983, "Algorithms
//! for computing the sample variance", §3): each point keeps the first
//! value it sampled as its shift K, and sums d = q − K. With K within a
//! few σ of the mean, Σd²/n − (Σd/n)² has no large terms to cancel. Unlike
//! a Welford update it needs no division per sample and is the same
//! arithmetic on both backends (order of samples only).
//!
//! Per point, in this order: n, K (u, v, w, |U|), Σd (u, v, w, |U|), Σd²
//! (u, v, w, |U|), Σ d_u d_v (for the horizontal covariance a rotation into
//! the model frame needs).

pub mod sampler;

use crate::error::SolverError;

/// f64 words per point (see the module doc for their order).
pub const SUMS_PER_POINT: usize = 14;
/// Offsets of the groups in a point's words.
pub const N: usize = 0;
pub const SHIFT: usize = 1;
pub const SUM: usize = 5;
pub const SUM_SQ: usize = 9;
pub const SUM_UV: usize = 13;

/// The sample points (wind frame, m) and their running sums.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StatsSums {
    pub points: Vec<[f32; 3]>,
    /// `SUMS_PER_POINT` words per point.
    pub sums: Vec<f64>,
}

impl StatsSums {
    /// Points with no sample yet.
    pub fn new(points: Vec<[f32; 3]>) -> StatsSums {
        let sums = vec![0.0; points.len() * SUMS_PER_POINT];
        StatsSums { points, sums }
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Errors unless every point has its words and every point is finite.
    pub fn validate(&self) -> Result<(), SolverError> {
        if self.sums.len() != self.points.len() * SUMS_PER_POINT {
            return Err(SolverError::invalid(
                "stats",
                format!(
                    "{} sums for {} points (want {SUMS_PER_POINT} each)",
                    self.sums.len(),
                    self.points.len()
                ),
            ));
        }
        if let Some(i) = self
            .points
            .iter()
            .position(|p| !p.iter().all(|x| x.is_finite()))
        {
            return Err(SolverError::invalid(
                "stats",
                format!("sample point {i} is not finite"),
            ));
        }
        Ok(())
    }

    /// The moments of point `i` (None without a sample).
    pub fn moments(&self, i: usize) -> Option<PointMoments> {
        let w = self
            .sums
            .get(i * SUMS_PER_POINT..(i + 1) * SUMS_PER_POINT)?;
        let n = w[N];
        if n < 1.0 {
            return None;
        }
        let mean_d: [f64; 4] = std::array::from_fn(|k| w[SUM + k] / n);
        let var: [f64; 4] =
            std::array::from_fn(|k| (w[SUM_SQ + k] / n - mean_d[k] * mean_d[k]).max(0.0));
        Some(PointMoments {
            samples: n as u64,
            mean: std::array::from_fn(|k| w[SHIFT + k] + mean_d[k]),
            var,
            cov_uv: w[SUM_UV] / n - mean_d[0] * mean_d[1],
        })
    }
}

/// Adds one sample `q` = (u, v, w, |U|) to a point's words (the update
/// both backends make; see the module doc).
#[inline]
pub fn add_sample(words: &mut [f64], q: [f64; 4]) {
    if words[N] == 0.0 {
        words[SHIFT..SHIFT + 4].copy_from_slice(&q);
    }
    let d: [f64; 4] = std::array::from_fn(|k| q[k] - words[SHIFT + k]);
    for k in 0..4 {
        words[SUM + k] += d[k];
        words[SUM_SQ + k] += d[k] * d[k];
    }
    words[SUM_UV] += d[0] * d[1];
    words[N] += 1.0;
}

/// The statistics of one point over its samples (population moments).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointMoments {
    pub samples: u64,
    /// Means of u, v, w and |U|.
    pub mean: [f64; 4],
    /// Variances of u, v, w and |U|.
    pub var: [f64; 4],
    /// Covariance of u and v.
    pub cov_uv: f64,
}

impl PointMoments {
    pub fn mean_speed(&self) -> f64 {
        self.mean[3]
    }

    /// σ of |U|.
    pub fn rms_speed(&self) -> f64 {
        self.var[3].sqrt()
    }

    /// Turbulence intensity σ_|U| / mean |U| (NaN in still air).
    pub fn ti(&self) -> f64 {
        turbulence_intensity(self.mean[3], self.rms_speed())
    }

    /// Gust-equivalent mean speed (mean + 3σ) / 1.85.
    pub fn gem(&self) -> f64 {
        gust_equivalent_mean(self.mean[3], self.rms_speed())
    }
}

/// The peak factor of the gust-equivalent mean: 3σ above the mean.
pub const GEM_PEAK_FACTOR: f64 = 3.0;
/// The gust factor of the gust-equivalent mean (Lawson's 1.85).
pub const GEM_GUST_FACTOR: f64 = 1.85;

/// σ / mean; NaN where the mean speed is not positive.
pub fn turbulence_intensity(mean_speed: f64, rms_speed: f64) -> f64 {
    if mean_speed > 0.0 {
        rms_speed / mean_speed
    } else {
        f64::NAN
    }
}

/// (mean + 3σ) / 1.85 (API.md v1.1).
pub fn gust_equivalent_mean(mean_speed: f64, rms_speed: f64) -> f64 {
    (mean_speed + GEM_PEAK_FACTOR * rms_speed) / GEM_GUST_FACTOR
}

/// What the driver runs: the sums so far, from when and how often.
#[derive(Debug, Clone, PartialEq)]
pub struct Stats {
    /// Samples are taken at steps starting at or after this time, s.
    pub start_s: f64,
    /// One sample every this many steps (≥ 1).
    pub every: u64,
    pub sums: StatsSums,
}

impl Stats {
    /// Whether the step starting at `time` (step count `step`) samples.
    pub fn due(&self, time: f64, step: u64, eps: f64) -> bool {
        time >= self.start_s - eps && step.is_multiple_of(self.every.max(1))
    }
}

#[cfg(test)]
mod tests;
