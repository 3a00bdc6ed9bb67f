//! What the kernels get as preprocessor defines: the physics constants
//! (from `aerosph_sph::physics`), the particle-type and flag codes (from
//! `aerosph_sph::state`), the block sizes of the launches (from
//! `crate::launch`, `crate::params` and `crate::sort`) and the tuning
//! macros ([`KernelTuning`]). These are the only definitions: the kernels
//! `#error` where one is missing, so a kernel cannot disagree with the CPU
//! or with its launch. NVRTC gets them from [`defines`] (`crate::compile`),
//! and so does the host tests' C++ build (`tests/support`).

use aerosph_sph::physics;
use aerosph_sph::state;
use aerosph_sph::stats;
use aerosph_sph::tracers;

pub use crate::tuning::{KernelTuning, TuningError};

/// A constant's value, written as a C literal of its type.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Constant {
    Int(i64),
    F32(f32),
    F64(f64),
}

impl Constant {
    /// The C literal: an integer, an f32 with an `f` suffix, an f64
    /// without; each written as the shortest decimal that parses back to
    /// the same value (Rust's float formatting), with a `.` or exponent so
    /// that C reads a floating literal, negatives in parentheses.
    pub fn c_literal(&self) -> String {
        let text = match *self {
            Constant::Int(v) => v.to_string(),
            Constant::F32(v) => {
                assert!(v.is_finite(), "a kernel constant must be finite: {v}");
                format!("{}f", float_text(format!("{v:?}")))
            }
            Constant::F64(v) => {
                assert!(v.is_finite(), "a kernel constant must be finite: {v}");
                float_text(format!("{v:?}"))
            }
        };
        if text.starts_with('-') {
            format!("({text})")
        } else {
            text
        }
    }
}

/// Rust's `{:?}` of a finite float ("1.4", "0.0001", "1e-12", "1e20") as
/// a C floating literal (a bare integer mantissa gets `.0`).
fn float_text(debug: String) -> String {
    if debug.contains(['.', 'e', 'E']) {
        debug
    } else {
        format!("{debug}.0")
    }
}

/// Every constant the kernels read, by the name they read it as.
pub fn constants() -> Vec<(&'static str, Constant)> {
    use Constant::{F32, F64, Int};
    vec![
        // Physics (kernels/physics/*.cuh).
        ("GAMMA", F64(physics::GAMMA)),
        ("SIGNAL_SPEED_ALPHA", F64(physics::SIGNAL_SPEED_ALPHA)),
        ("BALSARA_EPS", F32(physics::BALSARA_EPS)),
        ("PAIR_H2_REG", F32(physics::PAIR_H2_REG)),
        ("SLIP_NORMAL_SNAP", F32(physics::SLIP_NORMAL_SNAP)),
        ("WALL_RHO_FLOOR", F64(physics::WALL_RHO_FLOOR)),
        ("ISOTHERMAL_LAPSE", F64(physics::ISOTHERMAL_LAPSE)),
        ("SWITCH_SOUND_FLOOR", F32(physics::SWITCH_SOUND_FLOOR)),
        ("INLET_GAS_REACH_H", F32(physics::inlet::GAS_REACH_H)),
        // Particle types and flags (kernels/layout.cuh).
        ("T_GAS", Int(state::GAS.into())),
        ("T_FIXED", Int(state::FIXED.into())),
        ("T_INFLOW", Int(state::INFLOW.into())),
        ("T_OUTFLOW", Int(state::OUTFLOW.into())),
        ("T_DEAD", Int(state::DEAD.into())),
        ("FLAG_SLIP_WALL", Int(state::flags::SLIP_WALL.into())),
        // Block sizes of the launches.
        ("HFC_BLOCK", Int(crate::launch::HFC_BLOCK.into())),
        ("WALL_BLOCK", Int(crate::launch::WALL_BLOCK.into())),
        ("RED_BLOCKS", Int(crate::params::RED_BLOCKS as i64)),
        ("RED_THREADS", Int(crate::params::RED_THREADS.into())),
        ("SCAN_THREADS", Int(crate::sort::SCAN_THREADS.into())),
        ("SCAN_PER_THREAD", Int(crate::sort::SCAN_PER_THREAD.into())),
        ("SCAN_ITEMS", Int(crate::sort::SCAN_ITEMS as i64)),
        ("RADIX_BITS", Int(crate::sort::RADIX_BITS.into())),
        ("RADIX_BINS", Int(crate::sort::RADIX_BINS as i64)),
        ("RADIX_THREADS", Int(crate::sort::RADIX_THREADS.into())),
        ("RADIX_CHUNKS", Int(crate::sort::RADIX_CHUNKS.into())),
        ("RADIX_ITEMS", Int(crate::sort::RADIX_ITEMS as i64)),
        // The statistics' words per point (kernels/stats.cu).
        ("STATS_WORDS", Int(stats::SUMS_PER_POINT as i64)),
        ("STATS_N", Int(stats::N as i64)),
        ("STATS_SHIFT", Int(stats::SHIFT as i64)),
        ("STATS_SUM", Int(stats::SUM as i64)),
        ("STATS_SUM_SQ", Int(stats::SUM_SQ as i64)),
        ("STATS_SUM_UV", Int(stats::SUM_UV as i64)),
        // Ventilation devices (kernels/devices.cu).
        ("MAX_FANS", Int(aerosph_sph::devices::MAX_FANS as i64)),
        ("SINK_THREADS", Int(crate::devices::SINK_THREADS.into())),
        // Passive tracers (kernels/tracers.cu).
        ("TR_WAITING", Int(tracers::status::WAITING.into())),
        ("TR_ACTIVE", Int(tracers::status::ACTIVE.into())),
        ("TR_DEPOSITED", Int(tracers::status::DEPOSITED.into())),
        ("TR_LEFT", Int(tracers::status::LEFT.into())),
        ("TR_HEADING_PERIOD", F32(tracers::HEADING_PERIOD_S)),
        ("TR_UNSEEN_GAP_CELLS", F32(tracers::UNSEEN_GAP_CELLS)),
        ("TR_GAP_SLACK", F32(tracers::GAP_SLACK)),
        ("TR_BLOCK", Int(crate::launch::TR_BLOCK.into())),
        ("TR_LIST", Int(crate::launch::TR_LIST.into())),
        (
            "TR_STREAM_RELEASE",
            Int(tracers::rng::STREAM_RELEASE.into()),
        ),
        ("TR_STREAM_WALK", Int(tracers::rng::STREAM_WALK.into())),
        (
            "TR_STREAM_HEADING",
            Int(tracers::rng::STREAM_HEADING.into()),
        ),
    ]
}

/// Every define of a compile, `NAME=VALUE`: the constants, then the
/// tuning macros.
pub fn defines(tuning: &KernelTuning) -> Vec<String> {
    constants()
        .into_iter()
        .map(|(name, v)| format!("{name}={}", v.c_literal()))
        .chain(
            tuning
                .macros()
                .into_iter()
                .map(|(name, v)| format!("{name}={v}")),
        )
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The value a C compiler reads from the literal (Rust's parser is
    /// correctly rounded, as C's is).
    fn parse_back(lit: &str, like: Constant) -> Constant {
        let t = lit.trim_start_matches('(').trim_end_matches(')');
        match like {
            Constant::Int(_) => Constant::Int(t.parse().expect(lit)),
            Constant::F32(_) => {
                let body = t.strip_suffix('f').expect("an f32 literal ends in f");
                Constant::F32(body.parse().expect(lit))
            }
            Constant::F64(_) => {
                assert!(!t.ends_with('f'), "{lit}: an f64 literal has no suffix");
                Constant::F64(t.parse().expect(lit))
            }
        }
    }

    #[test]
    fn every_constant_is_defined_and_round_trips() {
        let names = [
            "GAMMA",
            "SIGNAL_SPEED_ALPHA",
            "BALSARA_EPS",
            "PAIR_H2_REG",
            "SLIP_NORMAL_SNAP",
            "WALL_RHO_FLOOR",
            "ISOTHERMAL_LAPSE",
            "SWITCH_SOUND_FLOOR",
            "INLET_GAS_REACH_H",
            "T_GAS",
            "T_FIXED",
            "T_INFLOW",
            "T_OUTFLOW",
            "T_DEAD",
            "FLAG_SLIP_WALL",
            "HFC_BLOCK",
            "WALL_BLOCK",
            "RED_BLOCKS",
            "RED_THREADS",
            "SCAN_THREADS",
            "SCAN_PER_THREAD",
            "SCAN_ITEMS",
            "RADIX_BITS",
            "RADIX_BINS",
            "RADIX_THREADS",
            "RADIX_CHUNKS",
            "RADIX_ITEMS",
            "STATS_WORDS",
            "STATS_N",
            "STATS_SHIFT",
            "STATS_SUM",
            "STATS_SUM_SQ",
            "STATS_SUM_UV",
            "MAX_FANS",
            "SINK_THREADS",
            "TR_WAITING",
            "TR_ACTIVE",
            "TR_DEPOSITED",
            "TR_LEFT",
            "TR_HEADING_PERIOD",
            "TR_UNSEEN_GAP_CELLS",
            "TR_GAP_SLACK",
            "TR_BLOCK",
            "TR_LIST",
            "TR_STREAM_RELEASE",
            "TR_STREAM_WALK",
            "TR_STREAM_HEADING",
        ];
        let all = constants();
        assert_eq!(all.len(), names.len());
        let list = defines(&KernelTuning::default());
        for name in names {
            let (_, v) = all.iter().find(|(n, _)| *n == name).expect(name);
            let entry = format!("{name}={}", v.c_literal());
            assert!(list.contains(&entry), "{entry} not in {list:?}");
            assert_eq!(parse_back(&v.c_literal(), *v), *v, "{name}");
        }
        assert_eq!(
            all.iter()
                .find(|(n, _)| *n == "GAMMA")
                .map(|(_, v)| v.c_literal()),
            Some("1.4".into())
        );
        assert_eq!(
            all.iter()
                .find(|(n, _)| *n == "BALSARA_EPS")
                .map(|(_, v)| v.c_literal()),
            Some("0.0001f".into())
        );
    }

    #[test]
    fn literals_are_c_floats_of_their_type() {
        assert_eq!(Constant::F64(1.0).c_literal(), "1.0");
        assert_eq!(Constant::F32(2.0).c_literal(), "2.0f");
        assert_eq!(Constant::F64(1e-12).c_literal(), "1e-12");
        assert_eq!(Constant::F32(1e-30).c_literal(), "1e-30f");
        assert_eq!(Constant::F32(-0.5).c_literal(), "(-0.5f)");
        assert_eq!(Constant::Int(-3).c_literal(), "(-3)");
        // An f32 is written from its own shortest decimal ("0.1"), not
        // from its f64 widening (0.100000001490116…).
        let x = 0.1f32;
        assert_eq!(Constant::F32(x).c_literal(), "0.1f");
        assert_eq!(
            parse_back(&Constant::F32(x).c_literal(), Constant::F32(x)),
            Constant::F32(x)
        );
    }

    #[test]
    fn the_kernels_f32_uses_of_gamma_round_as_a_literal_would() {
        // eos.cuh writes (float)GAMMA where a kernel computes in f32: the
        // conversion of the f64 literal must be the f32 literal's value.
        let lit = Constant::F64(physics::GAMMA).c_literal();
        assert_eq!(physics::GAMMA as f32, lit.parse::<f32>().unwrap());
    }

    #[test]
    fn the_sizes_agree_with_their_derivations() {
        use crate::sort::*;
        assert_eq!(SCAN_ITEMS, (SCAN_THREADS * SCAN_PER_THREAD) as usize);
        assert_eq!(RADIX_BINS, 1 << RADIX_BITS);
        assert_eq!(RADIX_THREADS as usize, RADIX_BINS);
        assert_eq!(RADIX_ITEMS, (RADIX_THREADS * RADIX_CHUNKS) as usize);
        assert_eq!(crate::launch::HFC_BLOCK % 32, 0);
        assert_eq!(crate::launch::WALL_BLOCK % 32, 0);
        assert_eq!(crate::launch::TR_BLOCK % 32, 0);
    }
}
