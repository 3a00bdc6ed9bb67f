//! `comfort.png` and `safety.png`: the common grid coloured by category,
//! north up (the model frame's +y), with the model's outline (its inside
//! drawn as building), a north arrow, a scale bar, the legend with class
//! names and thresholds, the wind rose inset and the study's notes.

use crate::aggregate::Aggregate;
use crate::criteria::Category;
use crate::rose::draw_rose;
use aerosph_fields::font;
use aerosph_fields::map::{Projection, Segment, arrow, draw_outline, inside_mask, scale_bar};
use aerosph_fields::raster::{BLACK, Canvas, Rgb, WHITE};

/// Cells that are not judged (solid in every direction, or not covered).
pub const NOT_JUDGED: Rgb = [200, 200, 200];
/// The inside of the model's outline.
pub const BUILDING: Rgb = [70, 70, 70];
/// The plot's longer side, px.
pub const PLOT_PX: f64 = 800.0;
const MARGIN: f64 = 20.0;
const TITLE_H: f64 = 50.0;
const PANEL_W: i64 = 380;

/// Which map to draw.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MapKind {
    Comfort,
    Safety,
}

/// A rendered map and where its parts lie (for tests and callers).
#[derive(Debug, Clone)]
pub struct RenderedMap {
    pub png: Vec<u8>,
    pub width: usize,
    pub height: usize,
    pub plot: Projection,
    /// The legend's rectangle: x, y, w, h px.
    pub legend: [i64; 4],
}

/// Draws one map of the aggregation.
pub fn render_map(
    agg: &Aggregate,
    kind: MapKind,
    title: &str,
    outline: &[Segment],
    notes: &[String],
) -> Result<RenderedMap, aerosph_fields::FieldsError> {
    let (cats, what) = match kind {
        MapKind::Comfort => (agg.scheme.comfort, "comfort"),
        MapKind::Safety => (agg.scheme.safety, "safety"),
    };
    let plot = projection(agg);
    let panel_x = (plot.x + plot.w) as i64 + 30;
    let width = (panel_x + PANEL_W) as usize;
    let height = ((plot.y + plot.h + MARGIN) as usize).max(860);
    let mut c = Canvas::new(width, height, WHITE);
    c.text(
        MARGIN as i64,
        14,
        &format!("{title} - {} {what}", agg.scheme.name),
        2,
        BLACK,
    );
    paint_cells(&mut c, agg, kind, cats, &plot, outline);
    draw_outline(&mut c, outline, &plot, 2.0, BLACK);
    c.frame_rect(
        plot.x as i64 - 1,
        plot.y as i64 - 1,
        plot.w as i64 + 2,
        plot.h as i64 + 2,
        BLACK,
    );
    north_arrow(&mut c, &plot);
    scale_bar(&mut c, &plot, 2);
    let legend_h = legend(&mut c, panel_x, plot.y as i64, cats);
    let legend = [panel_x, plot.y as i64, PANEL_W - 20, legend_h];
    let rose_y = plot.y + legend_h as f64 + 40.0;
    c.text(panel_x, rose_y as i64, "wind rose (frequency)", 2, BLACK);
    draw_rose(
        &mut c,
        panel_x as f64 + 160.0,
        rose_y + 150.0,
        110.0,
        &agg.climate,
    );
    let mut y = rose_y as i64 + 310;
    for line in notes.iter().flat_map(|n| wrap(n, 50)) {
        c.text(panel_x, y, &line, 1, BLACK);
        y += font::GLYPH_H as i64 + 3;
    }
    let png = c.encode_png()?;
    Ok(RenderedMap {
        png,
        width,
        height,
        plot,
        legend,
    })
}

/// The plot rectangle fitted to the grid's aspect, longer side [`PLOT_PX`].
fn projection(agg: &Aggregate) -> Projection {
    let (lo, hi) = agg.grid.bounds();
    let aspect = (hi[0] - lo[0]) / (hi[1] - lo[1]);
    let (w, h) = if aspect >= 1.0 {
        (PLOT_PX, (PLOT_PX / aspect).max(120.0).round())
    } else {
        ((PLOT_PX * aspect).max(120.0).round(), PLOT_PX)
    };
    Projection {
        u0: lo[0],
        v0: lo[1],
        u1: hi[0],
        v1: hi[1],
        x: MARGIN,
        y: TITLE_H,
        w,
        h,
    }
}

/// Every plot pixel: building inside the outline, else its cell's colour.
fn paint_cells(
    c: &mut Canvas,
    agg: &Aggregate,
    kind: MapKind,
    cats: &[Category],
    plot: &Projection,
    outline: &[Segment],
) {
    let (w, h) = (plot.w as usize, plot.h as usize);
    let mask = inside_mask(outline, plot, w, h);
    for py in 0..h {
        for px in 0..w {
            let colour = if mask[py * w + px] {
                BUILDING
            } else {
                let cell = agg
                    .grid
                    .cell_at(plot.to_plane(px, py))
                    .map(|i| agg.cells[i]);
                let k = cell.map_or(-1, |r| {
                    if kind == MapKind::Comfort {
                        r.class
                    } else {
                        r.safety
                    }
                });
                usize::try_from(k)
                    .ok()
                    .and_then(|k| cats.get(k))
                    .map_or(NOT_JUDGED, |c| c.colour)
            };
            c.set(plot.x as i64 + px as i64, plot.y as i64 + py as i64, colour);
        }
    }
}

/// North (+y of the model frame) in the plot's top-right corner.
fn north_arrow(c: &mut Canvas, plot: &Projection) {
    let x = plot.x + plot.w - 36.0;
    let y = plot.y + 16.0;
    c.blend_rect(x as i64 - 18, y as i64 - 6, 36, 80, WHITE, 0.8);
    arrow(c, [x, y + 50.0], [x, y], 3.0, 14.0, BLACK);
    c.text(x as i64 - 5, y as i64 + 54, "N", 2, BLACK);
}

/// The legend: a swatch, the label and the range per category, then the
/// not-judged and building swatches; returns its height.
fn legend(c: &mut Canvas, x: i64, y: i64, cats: &[Category]) -> i64 {
    let line = font::GLYPH_H as i64 * 2 + 6;
    let mut yy = y;
    let mut entry = |c: &mut Canvas, colour: Rgb, label: &str, range: &str| {
        c.fill_rect(x, yy, 28, 2 * line - 8, colour);
        c.frame_rect(x, yy, 28, 2 * line - 8, BLACK);
        c.text(x + 38, yy, label, 2, BLACK);
        c.text(x + 38, yy + line, range, 2, [60, 60, 60]);
        yy += 2 * line + 4;
    };
    for cat in cats {
        entry(c, cat.colour, cat.label, cat.range);
    }
    entry(c, NOT_JUDGED, "not judged", "solid / not covered");
    entry(c, BUILDING, "building", "model outline");
    yy - y
}

/// Splits a note into lines of at most `n` characters at spaces.
fn wrap(text: &str, n: usize) -> Vec<String> {
    let mut lines = vec![String::new()];
    for word in text.split_whitespace() {
        let last = lines.last_mut().map_or(0, |l| l.len());
        if last > 0 && last + 1 + word.len() > n {
            lines.push(String::new());
        }
        if let Some(l) = lines.last_mut() {
            if !l.is_empty() {
                l.push(' ');
            }
            l.push_str(word);
        }
    }
    lines
}
