//! Builders shared by the integration tests.
#![allow(dead_code)]

use aerosph_api::{Climate, PEDESTRIAN_FIELD_VERSION, PedestrianField, SectorClimate};

/// An axis-aligned field of `cols × rows` cells of `cell_m` with its
/// corner at `origin`, speeds from `speed(col, row)`, reference 10 m/s at 10 m.
pub fn field(
    direction_deg: f64,
    origin: [f64; 2],
    cell_m: f64,
    (cols, rows): (u32, u32),
    speed: impl Fn(u32, u32) -> Option<f32>,
) -> PedestrianField {
    let mean_speed_m_s = (0..rows)
        .flat_map(|r| (0..cols).map(move |c| (c, r)))
        .map(|(c, r)| speed(c, r))
        .collect();
    PedestrianField {
        version: PEDESTRIAN_FIELD_VERSION,
        wind_direction_deg: direction_deg,
        reference_speed_m_s: 10.0,
        reference_height_m: 10.0,
        height_m: 1.75,
        origin_m: [origin[0], origin[1], 1.75],
        u_axis: [1.0, 0.0, 0.0],
        v_axis: [0.0, 1.0, 0.0],
        cell_m,
        columns: cols,
        rows,
        mean_speed_m_s,
        gem_m_s: None,
        samples: 10,
    }
}

/// A uniform field of speed `mean` (ratio mean/10) over a 20 m × 20 m square.
pub fn uniform(direction_deg: f64, mean: f32) -> PedestrianField {
    field(direction_deg, [-10.0, -10.0], 2.0, (10, 10), |_, _| {
        Some(mean)
    })
}

pub fn sector(direction_deg: f64, frequency: f64, a: f64, k: f64) -> SectorClimate {
    SectorClimate {
        direction_deg,
        frequency,
        weibull_a_m_s: a,
        weibull_k: k,
    }
}

pub fn climate(sectors: Vec<SectorClimate>) -> Climate {
    Climate {
        reference_height_m: 10.0,
        sectors,
    }
}

/// A seeded generator (SplitMix64, Steele, Lea & Flood 2014) of uniforms in (0, 1).
pub struct Rng(pub u64);

impl Rng {
    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
}

pub fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}
