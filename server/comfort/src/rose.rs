//! The wind rose of a climate: per sector a wedge whose length is the
//! sector's frequency, split radially into speed bands (the Weibull
//! probability of each band at the reference height). Drawn as an inset
//! of the maps and as `wind_rose.png`.

use crate::climate::angular_distance;
use aerosph_api::Climate;
use aerosph_fields::colormap::viridis;
use aerosph_fields::font;
use aerosph_fields::raster::{BLACK, Canvas, Rgb, WHITE};

/// Speed band edges at the reference height, m/s (the last band is open).
pub const BAND_EDGES_M_S: [f64; 6] = [0.0, 2.0, 4.0, 6.0, 8.0, 10.0];

/// The colour of speed band `b`.
pub fn band_colour(b: usize) -> Rgb {
    viridis(b as f64 / (BAND_EDGES_M_S.len() - 1) as f64)
}

/// Cumulative frequency at the top of each band for one sector.
fn band_tops(frequency: f64, a: f64, k: f64) -> Vec<f64> {
    let above = |v: f64| (-(v / a).powf(k)).exp();
    (0..BAND_EDGES_M_S.len())
        .map(|b| match BAND_EDGES_M_S.get(b + 1) {
            Some(&hi) => frequency * (1.0 - above(hi)),
            None => frequency,
        })
        .collect()
}

/// Draws the rose centred at (cx, cy) with outer radius `r` px (the most
/// frequent sector reaches it), north up, rings at quarters of that.
pub fn draw_rose(c: &mut Canvas, cx: f64, cy: f64, r: f64, climate: &Climate) {
    let fmax = climate
        .sectors
        .iter()
        .map(|s| s.frequency)
        .fold(0.0, f64::max);
    let dirs: Vec<f64> = climate.sectors.iter().map(|s| s.direction_deg).collect();
    let half: Vec<f64> = dirs
        .iter()
        .enumerate()
        .map(|(i, &d)| {
            let gap = dirs
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, &e)| angular_distance(d, e))
                .fold(360.0, f64::min);
            0.4 * gap
        })
        .collect();
    let tops: Vec<Vec<f64>> = climate
        .sectors
        .iter()
        .map(|s| band_tops(s.frequency, s.weibull_a_m_s, s.weibull_k))
        .collect();
    for ring in 1..=4 {
        c.ring(cx, cy, r * ring as f64 / 4.0, 1.0, [200, 200, 200]);
    }
    if fmax > 0.0 {
        for y in (cy - r).floor() as i64..=(cy + r).ceil() as i64 {
            for x in (cx - r).floor() as i64..=(cx + r).ceil() as i64 {
                let (dx, dy) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
                let rad = (dx * dx + dy * dy).sqrt();
                let bearing = dx.atan2(-dy).to_degrees().rem_euclid(360.0);
                let f = rad / r * fmax;
                let hit = (0..dirs.len()).find(|&s| angular_distance(bearing, dirs[s]) <= half[s]);
                if let Some(s) = hit
                    && let Some(b) = tops[s].iter().position(|&t| f <= t)
                {
                    c.set(x, y, band_colour(b));
                }
            }
        }
    }
    c.ring(cx, cy, r, 1.0, [120, 120, 120]);
    for (label, dx, dy) in [
        ("N", 0.0, -1.0),
        ("E", 1.0, 0.0),
        ("S", 0.0, 1.0),
        ("W", -1.0, 0.0),
    ] {
        let (tx, ty) = (cx + dx * (r + 10.0) - 5.0, cy + dy * (r + 10.0) - 7.0);
        c.text(tx as i64, ty as i64, label, 2, BLACK);
    }
    let label = format!("rings every {:.1}%", 25.0 * fmax);
    c.text((cx - r) as i64, (cy + r + 26.0) as i64, &label, 1, BLACK);
}

/// The band legend: a swatch and "lo-hi m/s" per band, from (x, y) down;
/// returns the height used.
pub fn draw_band_legend(c: &mut Canvas, x: i64, y: i64, scale: usize) -> i64 {
    let line = (font::GLYPH_H * scale) as i64 + 6;
    c.text(x, y, "speed at ref. height", scale, BLACK);
    for (b, lo) in BAND_EDGES_M_S.iter().enumerate() {
        let yy = y + line * (b as i64 + 1);
        c.fill_rect(x, yy, 18, line - 6, band_colour(b));
        let text = match BAND_EDGES_M_S.get(b + 1) {
            Some(hi) => format!("{lo}-{hi} m/s"),
            None => format!(">= {lo} m/s"),
        };
        c.text(x + 26, yy, &text, scale, BLACK);
    }
    line * (BAND_EDGES_M_S.len() as i64 + 1)
}

/// `wind_rose.png`: the rose, its band legend and a title.
pub fn wind_rose_png(
    climate: &Climate,
    title: &str,
) -> Result<Vec<u8>, aerosph_fields::FieldsError> {
    let mut c = Canvas::new(880, 560, WHITE);
    c.text(20, 14, title, 2, BLACK);
    let sub = format!(
        "wind rose at {} m, {} sectors",
        climate.reference_height_m,
        climate.sectors.len()
    );
    c.text(20, 40, &sub, 2, BLACK);
    draw_rose(&mut c, 290.0, 310.0, 200.0, climate);
    draw_band_legend(&mut c, 560, 120, 2);
    c.encode_png()
}

#[cfg(test)]
mod tests {
    use super::*;
    use aerosph_api::SectorClimate;

    #[test]
    fn wedges_point_where_the_wind_comes_from_with_weibull_bands() {
        let s = |d: f64, f: f64| SectorClimate {
            direction_deg: d,
            frequency: f,
            weibull_a_m_s: 5.0,
            weibull_k: 2.0,
        };
        let climate = Climate {
            reference_height_m: 10.0,
            sectors: vec![s(0.0, 0.1), s(90.0, 0.1), s(180.0, 0.1), s(270.0, 0.7)],
        };
        let mut c = Canvas::new(500, 500, WHITE);
        draw_rose(&mut c, 250.0, 250.0, 200.0, &climate);
        // West, 10 % of the way out: 0.07 of the time, inside the 0-2 m/s band (0.104).
        assert_eq!(c.get(250 - 20, 250), band_colour(0));
        // West at 95 %: 0.665, between the 8 m/s (0.646) and 10 m/s (0.687) tops.
        assert_eq!(c.get(250 - 190, 250), band_colour(4));
        // North at 60 %: 0.42, beyond the north wedge (0.1).
        assert_eq!(c.get(250, 250 - 120), WHITE);
        // North at 5 %: 0.035, in the 2-4 m/s band (tops 0.1·0.148, 0.1·0.473).
        assert_eq!(c.get(250, 250 - 10), band_colour(1));
    }
}
