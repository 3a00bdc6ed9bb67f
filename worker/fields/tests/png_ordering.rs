//! A known gradient renders as a gradient: decode the PNG with the `png`
//! crate and check that colours follow the field's row-major ordering
//! (columns left to right, row 0 at the bottom).

use aerosph_fields::colormap::viridis;
use aerosph_fields::grid::{CellClass, Grid, GridField};
use aerosph_fields::render::{ColourRange, RenderOptions, SOLID, render_png};

fn gradient_grid(columns: usize, rows: usize, along_u: bool) -> Grid {
    let mut values = vec![0.0f32; columns * rows];
    let mut cells = vec![CellClass::Fluid; columns * rows];
    for row in 0..rows {
        for col in 0..columns {
            let i = row * columns + col;
            values[i] = if along_u { col as f32 } else { row as f32 };
        }
    }
    // One solid cell in the top-right corner (last row, last column).
    let corner = (rows - 1) * columns + columns - 1;
    cells[corner] = CellClass::Solid;
    values[corner] = f32::NAN;
    Grid {
        name: "test".into(),
        plane_label: "z = 2.0 m above ground".into(),
        axis_names: ['x', 'y'],
        origin: [-10.0, 5.0, 2.0],
        u_axis: [1.0, 0.0, 0.0],
        v_axis: [0.0, 1.0, 0.0],
        cell_size: 2.0,
        columns,
        rows,
        fields: vec![GridField {
            name: "speed".into(),
            unit: "m/s".into(),
            values,
        }],
        cells,
        sim_time_s: 12.5,
    }
}

fn decode(png_bytes: &[u8]) -> (usize, usize, Vec<u8>) {
    let decoder = png::Decoder::new(png_bytes);
    let mut reader = decoder.read_info().expect("PNG header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("PNG frame");
    assert_eq!(info.color_type, png::ColorType::Rgb);
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    buf.truncate(info.buffer_size());
    (info.width as usize, info.height as usize, buf)
}

fn pixel(buf: &[u8], width: usize, x: usize, y: usize) -> [u8; 3] {
    let i = (y * width + x) * 3;
    [buf[i], buf[i + 1], buf[i + 2]]
}

fn check(along_u: bool) {
    let (columns, rows) = (40, 20);
    let grid = gradient_grid(columns, rows, along_u);
    let opts = RenderOptions::new("speed", "speed test t = 12.5 s".into(), ColourRange::Auto);
    let img = render_png(&grid, &opts).unwrap();
    let (w, h, buf) = decode(&img.png);
    assert_eq!((w, h), (img.width, img.height));
    let max = if along_u { columns - 1 } else { rows - 1 } as f64;
    assert_eq!(img.range, (0.0, max));
    let p = img.plot;
    let cell_w = p.w / columns;
    let cell_h = p.h / rows;
    assert!(cell_w >= 2 && cell_h >= 2);
    // The centre pixel of every cell shows exactly that cell's colour.
    for row in 0..rows {
        for col in 0..columns {
            let x = p.x + col * cell_w + cell_w / 2;
            // Row 0 is at the bottom of the plot.
            let y = p.y + p.h - 1 - (row * cell_h + cell_h / 2);
            let got = pixel(&buf, w, x, y);
            let want = if row == rows - 1 && col == columns - 1 {
                SOLID
            } else {
                let v = if along_u { col } else { row } as f64;
                viridis(v / max)
            };
            assert_eq!(got, want, "cell ({col}, {row}) at pixel ({x}, {y})");
        }
    }
}

#[test]
fn gradient_along_columns_runs_left_to_right() {
    check(true);
}

#[test]
fn gradient_along_rows_runs_bottom_to_top() {
    check(false);
}

#[test]
fn image_has_title_axes_and_colour_bar_ink() {
    let grid = gradient_grid(40, 20, true);
    let opts = RenderOptions::new("speed", "speed t = 12.5 s".into(), ColourRange::FromZero);
    let img = render_png(&grid, &opts).unwrap();
    let (w, _h, buf) = decode(&img.png);
    let dark_in = |x0: usize, y0: usize, x1: usize, y1: usize| {
        (y0..y1)
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .filter(|&(x, y)| pixel(&buf, w, x, y) == [0, 0, 0])
            .count()
    };
    let p = img.plot;
    assert!(dark_in(0, 0, w, p.y - 2) > 50, "title text");
    assert!(dark_in(0, p.y, p.x - 2, p.y + p.h) > 50, "v-axis labels");
    assert!(
        dark_in(p.x, p.y + p.h + 2, p.x + p.w, img.height) > 50,
        "u-axis labels"
    );
    // The colour bar holds the top of the map at its top.
    let bar_x = p.x + p.w + 24 + 11;
    let top = (p.y..p.y + p.h)
        .map(|y| pixel(&buf, w, bar_x, y))
        .find(|c| *c == viridis(1.0));
    assert!(top.is_some(), "colour bar top colour");
}
