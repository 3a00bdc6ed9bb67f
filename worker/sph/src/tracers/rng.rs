//! Counter-based random numbers: a pure function of (seed, tracer, step,
//! stream), so the CPU and the GPU kernel draw the same numbers without
//! any generator state, and a resumed run draws what the uninterrupted one
//! did. The mixer is the 32-bit "lowbias32" finaliser (Wellons 2018, the
//! integer-hash prospector); four rounds chain the four counters.

/// Streams: which draw of a tracer's step a number is.
pub const STREAM_RELEASE: u32 = 0;
pub const STREAM_WALK: u32 = 4;
pub const STREAM_HEADING: u32 = 8;

#[inline(always)]
fn mix(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^= x >> 16;
    x
}

/// The hash of the four counters (the step's low 32 bits: a run of more
/// than 4·10⁹ steps repeats its walk, harmlessly).
#[inline(always)]
pub fn hash(seed: u32, tracer: u32, step: u64, stream: u32) -> u32 {
    let a = mix(seed ^ 0x9e37_79b9);
    let b = mix(a ^ tracer);
    let c = mix(b ^ (step as u32));
    mix(c ^ stream.wrapping_mul(0x85eb_ca6b))
}

/// Uniform in [0, 1) with 24 bits (exact in f32).
#[inline(always)]
pub fn uniform(h: u32) -> f32 {
    (h >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// Uniform in (0, 1]: a safe argument of ln.
#[inline(always)]
fn uniform_open0(h: u32) -> f32 {
    ((h >> 8) + 1) as f32 * (1.0 / 16_777_216.0)
}

/// Two independent standard normals (Box–Muller) from two hashes.
#[inline(always)]
pub fn normal_pair(h1: u32, h2: u32) -> (f32, f32) {
    let r = (-2.0 * uniform_open0(h1).ln()).sqrt();
    let theta = 2.0 * std::f32::consts::PI * uniform(h2);
    (r * theta.cos(), r * theta.sin())
}

/// Three standard normals for tracer `tracer` at `step`, stream base `s`.
#[inline(always)]
pub fn normal3(seed: u32, tracer: u32, step: u64, s: u32) -> [f32; 3] {
    let (a, b) = normal_pair(hash(seed, tracer, step, s), hash(seed, tracer, step, s + 1));
    let (c, _) = normal_pair(
        hash(seed, tracer, step, s + 2),
        hash(seed, tracer, step, s + 3),
    );
    [a, b, c]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normals_have_unit_variance_and_no_mean() {
        let n = 200_000u32;
        let (mut s1, mut s2) = (0.0f64, 0.0f64);
        for i in 0..n {
            let v = normal3(7, i, 3, STREAM_WALK);
            for x in v {
                s1 += x as f64;
                s2 += (x as f64).powi(2);
            }
        }
        let m = s1 / (3.0 * n as f64);
        let var = s2 / (3.0 * n as f64) - m * m;
        // Standard errors: 1/sqrt(6e5) ≈ 1.3e-3 for the mean, ≈ 1.8e-3 for the variance.
        assert!(m.abs() < 6e-3, "mean {m}");
        assert!((var - 1.0).abs() < 1e-2, "variance {var}");
    }

    #[test]
    fn draws_depend_on_every_counter() {
        let base = hash(1, 2, 3, 4);
        assert_eq!(base, hash(1, 2, 3, 4));
        for h in [
            hash(0, 2, 3, 4),
            hash(1, 3, 3, 4),
            hash(1, 2, 4, 4),
            hash(1, 2, 3, 5),
        ] {
            assert_ne!(h, base);
        }
        let u = uniform(u32::MAX);
        assert!((0.0..1.0).contains(&u));
    }
}
