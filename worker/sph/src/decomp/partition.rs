//! Slabs along x: interior boundaries, ownership, and boundaries that
//! balance the particle count, placed by a prefix sum over a histogram of x.
//!
//! The histogram is the form that works across devices: each slab bins its
//! own particles, the histograms are summed (an all-reduce), and the prefix
//! over the sum places every boundary. Bins are much finer than the particle
//! spacing, so a boundary can fall between any two lattice planes.

use crate::error::SolverError;

/// N slabs: slab k owns `bounds[k-1] <= x < bounds[k]`, with the outer slabs
/// open-ended (slab 0 owns everything left of `bounds[0]`, the last one
/// everything right of the last bound).
#[derive(Debug, Clone, PartialEq)]
pub struct Partition {
    /// N − 1 interior boundaries, non-decreasing.
    pub bounds: Vec<f32>,
}

impl Partition {
    /// Equal-width slabs over [x_min, x_max).
    pub fn uniform(slabs: usize, x_min: f32, x_max: f32) -> Result<Partition, SolverError> {
        check_slabs(slabs)?;
        let w = (x_max - x_min) / slabs as f32;
        Ok(Partition {
            bounds: (1..slabs).map(|k| x_min + k as f32 * w).collect(),
        })
    }

    pub fn slabs(&self) -> usize {
        self.bounds.len() + 1
    }

    /// The slab that owns a particle at x.
    #[inline]
    pub fn owner(&self, x: f32) -> usize {
        self.bounds.partition_point(|b| *b <= x)
    }

    /// [lo, hi) of slab k, the outer ends given by the domain.
    pub fn interval(&self, k: usize, x_min: f32, x_max: f32) -> (f32, f32) {
        let lo = if k == 0 { x_min } else { self.bounds[k - 1] };
        let hi = if k + 1 == self.slabs() {
            x_max
        } else {
            self.bounds[k]
        };
        (lo, hi)
    }

    /// The narrowest slab within [x_min, x_max).
    pub fn min_width(&self, x_min: f32, x_max: f32) -> f32 {
        (0..self.slabs())
            .map(|k| {
                let (lo, hi) = self.interval(k, x_min, x_max);
                hi - lo
            })
            .fold(f32::INFINITY, f32::min)
    }

    /// Boundaries that split the histogram's weight into `slabs` equal
    /// parts: boundary k sits at the bin edge whose prefix sum is nearest to
    /// k/N of the total (never left of the previous boundary).
    pub fn balanced(hist: &XHistogram, slabs: usize) -> Result<Partition, SolverError> {
        check_slabs(slabs)?;
        let total: u64 = hist.counts.iter().sum();
        let mut bounds = Vec::with_capacity(slabs - 1);
        // prefix[e] = weight left of edge e.
        let mut prefix = Vec::with_capacity(hist.counts.len() + 1);
        prefix.push(0u64);
        for c in &hist.counts {
            prefix.push(prefix.last().copied().unwrap_or(0) + c);
        }
        let mut from = 0usize;
        for k in 1..slabs {
            let target = total as f64 * k as f64 / slabs as f64;
            // First edge with prefix >= target, then the nearer of it and
            // the edge before.
            let mut e = from + prefix[from..].partition_point(|&p| (p as f64) < target);
            e = e.min(prefix.len() - 1);
            if e > from && (target - prefix[e - 1] as f64) <= (prefix[e] as f64 - target) {
                e -= 1;
            }
            bounds.push(hist.edge(e));
            from = e;
        }
        Ok(Partition { bounds })
    }

    /// max_k count_k / mean − 1 (0 = perfect balance).
    pub fn imbalance(counts: &[u64]) -> f64 {
        let total: u64 = counts.iter().sum();
        if total == 0 || counts.is_empty() {
            return 0.0;
        }
        let mean = total as f64 / counts.len() as f64;
        counts.iter().copied().max().unwrap_or(0) as f64 / mean - 1.0
    }
}

fn check_slabs(slabs: usize) -> Result<(), SolverError> {
    if slabs == 0 {
        return Err(SolverError::invalid("slabs", "must be at least 1"));
    }
    if slabs > u16::MAX as usize {
        return Err(SolverError::invalid(
            "slabs",
            format!("{slabs} is more than {} slabs", u16::MAX),
        ));
    }
    Ok(())
}

/// Particle counts in equal bins over [x_min, x_max); particles outside go
/// to the edge bins.
#[derive(Debug, Clone, PartialEq)]
pub struct XHistogram {
    pub x_min: f32,
    pub x_max: f32,
    pub counts: Vec<u64>,
}

impl XHistogram {
    pub fn new(x_min: f32, x_max: f32, bins: usize) -> Result<XHistogram, SolverError> {
        if bins == 0 {
            return Err(SolverError::invalid("histogram_bins", "must be at least 1"));
        }
        if !(x_min.is_finite() && x_max.is_finite() && x_max > x_min) {
            return Err(SolverError::invalid(
                "histogram range",
                format!("[{x_min}, {x_max}) is not an interval"),
            ));
        }
        Ok(XHistogram {
            x_min,
            x_max,
            counts: vec![0; bins],
        })
    }

    #[inline]
    pub fn add(&mut self, x: f32) {
        let n = self.counts.len();
        let t = ((x - self.x_min) / (self.x_max - self.x_min) * n as f32).floor();
        let b = if t.is_nan() {
            0
        } else {
            (t.max(0.0) as usize).min(n - 1)
        };
        self.counts[b] += 1;
    }

    /// Sums another histogram of the same bins in (the all-reduce).
    pub fn merge(&mut self, other: &XHistogram) -> Result<(), SolverError> {
        if other.counts.len() != self.counts.len()
            || other.x_min != self.x_min
            || other.x_max != self.x_max
        {
            return Err(SolverError::State(
                "histograms of different bins cannot be summed".into(),
            ));
        }
        for (a, b) in self.counts.iter_mut().zip(&other.counts) {
            *a += b;
        }
        Ok(())
    }

    /// x of bin edge e (0 = x_min, bins = x_max).
    pub fn edge(&self, e: usize) -> f32 {
        let n = self.counts.len();
        if e >= n {
            return self.x_max;
        }
        self.x_min + (self.x_max - self.x_min) * (e as f32 / n as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ownership_is_half_open_and_outer_slabs_are_open_ended() {
        let p = Partition {
            bounds: vec![0.0, 1.0],
        };
        assert_eq!(p.owner(-5.0), 0);
        assert_eq!(p.owner(-1e-7), 0);
        assert_eq!(p.owner(0.0), 1);
        assert_eq!(p.owner(0.999), 1);
        assert_eq!(p.owner(1.0), 2);
        assert_eq!(p.owner(1e9), 2);
        assert_eq!(p.interval(1, -2.0, 3.0), (0.0, 1.0));
        assert_eq!(p.min_width(-2.0, 3.0), 1.0);
    }

    #[test]
    fn balanced_bounds_split_lattice_planes_evenly() {
        // 10 planes of 100 particles at x = 0.5 .. 9.5, and 10 planes of 25
        // at x = 10.5 .. 19.5 (a coarse region): 1250 particles.
        let mut h = XHistogram::new(0.0, 20.0, 4096).unwrap();
        let mut xs = Vec::new();
        for i in 0..10 {
            for _ in 0..100 {
                xs.push(i as f32 + 0.5);
            }
        }
        for i in 10..20 {
            for _ in 0..25 {
                xs.push(i as f32 + 0.5);
            }
        }
        for &x in &xs {
            h.add(x);
        }
        for slabs in 1..=5 {
            let p = Partition::balanced(&h, slabs).unwrap();
            let mut counts = vec![0u64; slabs];
            for &x in &xs {
                counts[p.owner(x)] += 1;
            }
            // The best a plane-granular split can do: within one plane
            // (100 particles) of the ideal share.
            let ideal = 1250.0 / slabs as f64;
            for c in &counts {
                assert!(
                    (*c as f64 - ideal).abs() <= 100.0,
                    "{slabs} slabs: {counts:?}"
                );
            }
            assert!(p.bounds.windows(2).all(|w| w[0] <= w[1]));
        }
        // 2 slabs: the ideal 625 lies between the edges after 600 and 700
        // particles; the nearer one wins.
        let p = Partition::balanced(&h, 2).unwrap();
        let left = xs.iter().filter(|&&x| p.owner(x) == 0).count();
        assert_eq!(left, 600);
    }

    #[test]
    fn imbalance_of_counts() {
        assert_eq!(Partition::imbalance(&[10, 10, 10]), 0.0);
        assert!((Partition::imbalance(&[15, 5]) - 0.5).abs() < 1e-12);
        assert!(Partition::uniform(0, 0.0, 1.0).is_err());
    }

    #[test]
    fn merged_histograms_place_the_same_bounds_as_one() {
        let xs: Vec<f32> = (0..1000).map(|i| (i as f32 * 0.37).sin() * 3.0).collect();
        let mut whole = XHistogram::new(-3.0, 3.0, 512).unwrap();
        let mut a = whole.clone();
        let mut b = whole.clone();
        for (i, &x) in xs.iter().enumerate() {
            whole.add(x);
            if i % 3 == 0 { a.add(x) } else { b.add(x) }
        }
        a.merge(&b).unwrap();
        assert_eq!(a, whole);
        assert_eq!(
            Partition::balanced(&a, 4).unwrap(),
            Partition::balanced(&whole, 4).unwrap()
        );
    }
}
