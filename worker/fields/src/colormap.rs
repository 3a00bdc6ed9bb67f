//! The viridis colour map, perceptually uniform.
//!
//! Viridis is defined by a smooth path through a perceptually uniform colour
//! space, lightness rising monotonically from dark violet to yellow. Here it
//! is rebuilt from eleven anchor colours of that path (the sRGB values at
//! 0, 0.1, …, 1) joined piecewise-linearly in Oklab, a perceptually uniform
//! space, so steps of equal value give steps of near-equal perceived colour
//! difference; the 256-entry table is computed once at first use.

use std::sync::OnceLock;

/// Viridis at t = 0, 0.1, …, 1 (sRGB, 8 bit).
const ANCHORS: [[u8; 3]; 11] = [
    [0x44, 0x01, 0x54],
    [0x48, 0x24, 0x75],
    [0x41, 0x44, 0x87],
    [0x35, 0x5f, 0x8d],
    [0x2a, 0x78, 0x8e],
    [0x21, 0x91, 0x8c],
    [0x22, 0xa8, 0x84],
    [0x44, 0xbf, 0x70],
    [0x7a, 0xd1, 0x51],
    [0xbd, 0xdf, 0x26],
    [0xfd, 0xe7, 0x25],
];

fn srgb_to_linear(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn linear_to_srgb(c: f64) -> f64 {
    if c <= 0.0031308 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// sRGB (0..1 per channel) to Oklab (L, a, b).
pub fn srgb_to_oklab(rgb: [f64; 3]) -> [f64; 3] {
    let [r, g, b] = rgb.map(srgb_to_linear);
    let l = (0.4122214708 * r + 0.5363325363 * g + 0.0514459929 * b).cbrt();
    let m = (0.2119034982 * r + 0.6806995451 * g + 0.1073969566 * b).cbrt();
    let s = (0.0883024619 * r + 0.2817188376 * g + 0.6299787005 * b).cbrt();
    [
        0.2104542553 * l + 0.7936177850 * m - 0.0040720468 * s,
        1.9779984951 * l - 2.4285922050 * m + 0.4505937099 * s,
        0.0259040371 * l + 0.7827717662 * m - 0.8086757660 * s,
    ]
}

/// Oklab to sRGB (0..1 per channel, clamped).
pub fn oklab_to_srgb(lab: [f64; 3]) -> [f64; 3] {
    let [ll, a, b] = lab;
    let l = (ll + 0.3963377774 * a + 0.2158037573 * b).powi(3);
    let m = (ll - 0.1055613458 * a - 0.0638541728 * b).powi(3);
    let s = (ll - 0.0894841775 * a - 1.2914855480 * b).powi(3);
    let rgb = [
        4.0767416621 * l - 3.3077115913 * m + 0.2309699292 * s,
        -1.2684380046 * l + 2.6097574011 * m - 0.3413193965 * s,
        -0.0041960863 * l - 0.7034186147 * m + 1.7076147010 * s,
    ];
    rgb.map(|c| linear_to_srgb(c.clamp(0.0, 1.0)).clamp(0.0, 1.0))
}

fn table() -> &'static [[u8; 3]; 256] {
    static TABLE: OnceLock<[[u8; 3]; 256]> = OnceLock::new();
    TABLE.get_or_init(|| {
        let lab: Vec<[f64; 3]> = ANCHORS
            .iter()
            .map(|c| srgb_to_oklab(c.map(|v| v as f64 / 255.0)))
            .collect();
        let mut out = [[0u8; 3]; 256];
        for (i, slot) in out.iter_mut().enumerate() {
            let t = i as f64 / 255.0 * (ANCHORS.len() - 1) as f64;
            let k = (t.floor() as usize).min(ANCHORS.len() - 2);
            let f = t - k as f64;
            let mix = [0, 1, 2].map(|c| lab[k][c] + f * (lab[k + 1][c] - lab[k][c]));
            *slot = oklab_to_srgb(mix).map(|v| (v * 255.0).round() as u8);
        }
        out
    })
}

/// Viridis colour of `t` in [0, 1] (clamped; NaN maps to 0).
pub fn viridis(t: f64) -> [u8; 3] {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    table()[(t * 255.0).round() as usize]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn oklab_round_trips() {
        for rgb in [[0.1, 0.5, 0.9], [1.0, 1.0, 1.0], [0.3, 0.0, 0.2]] {
            let back = oklab_to_srgb(srgb_to_oklab(rgb));
            for c in 0..3 {
                assert!((back[c] - rgb[c]).abs() < 1e-6, "{back:?} vs {rgb:?}");
            }
        }
        let white = srgb_to_oklab([1.0, 1.0, 1.0]);
        assert!((white[0] - 1.0).abs() < 1e-4 && white[1].abs() < 1e-4);
    }

    #[test]
    fn ends_match_anchors_and_lightness_rises() {
        assert_eq!(viridis(0.0), ANCHORS[0]);
        assert_eq!(viridis(1.0), ANCHORS[10]);
        assert_eq!(viridis(0.5), ANCHORS[5]);
        let mut last = -1.0;
        for i in 0..=255 {
            let c = viridis(i as f64 / 255.0).map(|v| v as f64 / 255.0);
            let l = srgb_to_oklab(c)[0];
            assert!(l > last - 1e-3, "lightness falls at {i}: {l} after {last}");
            last = l;
        }
        // Perceptual uniformity: the Oklab distance between the eleven
        // anchors varies little (within ±35 % of the mean step).
        let steps: Vec<f64> = ANCHORS
            .windows(2)
            .map(|w| {
                let a = srgb_to_oklab(w[0].map(|v| v as f64 / 255.0));
                let b = srgb_to_oklab(w[1].map(|v| v as f64 / 255.0));
                ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
            })
            .collect();
        let mean = steps.iter().sum::<f64>() / steps.len() as f64;
        for s in steps {
            assert!((s / mean - 1.0).abs() < 0.35, "step {s} vs mean {mean}");
        }
    }
}
