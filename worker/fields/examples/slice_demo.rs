//! Renders the slice products of a synthetic snapshot: potential flow past a
//! vertical cylinder (radius 8 m, 20 m tall) in a 10 m/s wind along +x, on a
//! 1 m lattice. Usage: `cargo run -p aerosph-fields --example slice_demo -- OUT_DIR`.

use aerosph_fields::render::{ColourRange, RenderOptions, render_png};
use aerosph_fields::slice::{Axis, SliceParams, SliceSpec, slice};
use aerosph_fields::{CellIndex, Kind, Particles};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::path::PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| ".".into()));
    std::fs::create_dir_all(&out)?;
    let (u, radius, top) = (10.0f64, 8.0f64, 20.0f64);
    let mut p = Particles::default();
    for k in -2..40 {
        for j in -30..=30 {
            for i in -40..=80 {
                let (x, y, z) = (i as f64, j as f64, k as f64);
                let r2 = x * x + y * y;
                let solid = z < 0.0 || (r2 < radius * radius && z < top);
                let vel = if solid {
                    [0.0; 3]
                } else if z < top {
                    // u = U (1 - R²(x² - y²)/r⁴), v = -2 U R² x y / r⁴.
                    let r4 = r2 * r2;
                    [
                        u * (1.0 - radius * radius * (x * x - y * y) / r4),
                        -2.0 * u * radius * radius * x * y / r4,
                        0.0,
                    ]
                } else {
                    [u, 0.0, 0.0]
                };
                let kind = if solid { Kind::Fixed } else { Kind::Gas };
                p.push(
                    [x as f32, y as f32, z as f32],
                    vel.map(|v| v as f32),
                    1.2,
                    1.2,
                    1.3,
                    (-0.6 * (vel[0] * vel[0] + vel[1] * vel[1] - u * u)) as f32,
                    (298.15 - 0.0065 * z) as f32,
                    kind,
                );
            }
        }
    }
    let index = CellIndex::build(&p);
    let params = SliceParams {
        cell_size_m: 1.0,
        ground_z_m: 0.0,
        bounds: None,
        frame: aerosph_fields::FrameTransform::IDENTITY,
    };
    for spec in [
        SliceSpec::horizontal(2.0),
        SliceSpec::vertical(Axis::Y, 0.0),
    ] {
        let g = slice(&p, &index, &spec, &params, 12.5)?;
        for (field, range) in [
            ("speed", ColourRange::FromZero),
            ("p_pert", ColourRange::Auto),
        ] {
            let title = format!("{field}  {}  t = 12.5 s", g.plane_label);
            let img = render_png(&g, &RenderOptions::new(field, title, range))?;
            std::fs::write(out.join(format!("{}_{field}.png", g.name)), img.png)?;
        }
    }
    Ok(())
}
