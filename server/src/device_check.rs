//! The scenario's device boxes against the model and the domain, at
//! submit (the api checks each box on its own; only here are the model
//! and the domain known): a box must lie inside the domain (its wind-frame
//! hull, as the runner maps it, within the domain's box above the ground)
//! and clear of the model (no triangle crossing it, its centre not inside
//! the solid). Bad boxes are 422 naming `devices[k].box_m`.

use aerosph_api::Scenario;
use aerosph_geometry::Mesh;
use aerosph_geometry::domain::Domain;
use aerosph_geometry::frame::WindFrame;

use crate::estimate::EstimateError;

type V = [f64; 3];

/// Checks every device box of `s` against the model `mesh` (model frame)
/// and the wind-frame `domain` laid out for it.
pub fn check(s: &Scenario, mesh: &Mesh, domain: &Domain) -> Result<(), EstimateError> {
    let Ok(frame) = WindFrame::from_direction(s.wind.direction_deg) else {
        return Ok(()); // the direction's own check refuses it
    };
    for (k, d) in s.devices.iter().enumerate() {
        let field = format!("devices[{k}].box_m");
        let (min, max) = (d.box_m.min, d.box_m.max);
        let (lo, hi) = wind_hull(&frame, min, max);
        if (0..3).any(|c| lo[c] < domain.min[c] || hi[c] > domain.max[c]) {
            return Err(EstimateError::Invalid {
                field,
                message: format!(
                    "the box (wind frame {lo:.1?}–{hi:.1?} m) reaches outside the domain \
                     {:.1?}–{:.1?} m",
                    domain.min, domain.max
                ),
            });
        }
        if overlaps_model(mesh, min, max) {
            return Err(EstimateError::Invalid {
                field,
                message: format!(
                    "the box {min:?}–{max:?} m overlaps the model; a device acts on air only"
                ),
            });
        }
    }
    Ok(())
}

/// The wind-frame axis-aligned hull of a model-frame box.
fn wind_hull(frame: &WindFrame, min: V, max: V) -> (V, V) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for k in 0..8 {
        let p = [
            if k & 1 == 0 { min[0] } else { max[0] },
            if k & 2 == 0 { min[1] } else { max[1] },
            if k & 4 == 0 { min[2] } else { max[2] },
        ];
        let w = frame.to_wind(p);
        for c in 0..3 {
            lo[c] = lo[c].min(w[c]);
            hi[c] = hi[c].max(w[c]);
        }
    }
    (lo, hi)
}

fn overlaps_model(mesh: &Mesh, min: V, max: V) -> bool {
    let centre = [0, 1, 2].map(|c| 0.5 * (min[c] + max[c]));
    let half = [0, 1, 2].map(|c| 0.5 * (max[c] - min[c]));
    mesh.triangles
        .iter()
        .any(|t| triangle_meets_box(t.vertices, centre, half))
        || inside_by_parity(mesh, off_edges(mesh, centre))
}

/// `p` moved by a tiny irrational fraction of the model's size: a ray up
/// from a box centre on a shared edge (the diagonal of a quad's two
/// triangles, as a cube's centre is) would cross both triangles, and the
/// parity would call the inside outside.
fn off_edges(mesh: &Mesh, p: V) -> V {
    let size = mesh.bbox().map_or(1.0, |b| {
        let s = b.size();
        s[0].max(s[1]).max(s[2]).max(1e-3)
    });
    [
        p[0] + 1e-7 * std::f64::consts::SQRT_2 * size,
        p[1] + 1e-7 * std::f64::consts::LN_10 * size,
        p[2],
    ]
}

fn sub(a: V, b: V) -> V {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: V, b: V) -> V {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: V, b: V) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Separating-axis test of a triangle against a box (centre, half sizes):
/// they are apart iff the projections on one of the 13 axes (the box's 3,
/// the triangle's normal, the 9 edge × axis products) are disjoint
/// (Akenine-Möller, "Fast 3D triangle-box overlap testing", 2001).
fn triangle_meets_box(tri: [V; 3], centre: V, half: V) -> bool {
    let v = tri.map(|p| sub(p, centre));
    let edges = [sub(v[1], v[0]), sub(v[2], v[1]), sub(v[0], v[2])];
    let axes_box = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let mut axes: Vec<V> = axes_box.to_vec();
    axes.push(cross(edges[0], edges[1]));
    for e in edges {
        for a in axes_box {
            axes.push(cross(e, a));
        }
    }
    axes.into_iter().all(|ax| {
        let p = v.map(|q| dot(q, ax));
        let r = half[0] * ax[0].abs() + half[1] * ax[1].abs() + half[2] * ax[2].abs();
        let (lo, hi) = (p[0].min(p[1]).min(p[2]), p[0].max(p[1]).max(p[2]));
        !(lo > r || hi < -r)
    })
}

/// Whether `p` is inside the solid: a vertical ray up from it crosses
/// the surface an odd number of times.
fn inside_by_parity(mesh: &Mesh, p: V) -> bool {
    let mut crossings = 0u32;
    for t in &mesh.triangles {
        let [a, b, c] = t.vertices;
        // Barycentric coordinates of p's (x, y) in the triangle's projection.
        let d = (b[1] - c[1]) * (a[0] - c[0]) + (c[0] - b[0]) * (a[1] - c[1]);
        if d.abs() < 1e-300 {
            continue;
        }
        let l1 = ((b[1] - c[1]) * (p[0] - c[0]) + (c[0] - b[0]) * (p[1] - c[1])) / d;
        let l2 = ((c[1] - a[1]) * (p[0] - c[0]) + (a[0] - c[0]) * (p[1] - c[1])) / d;
        let l3 = 1.0 - l1 - l2;
        if l1 < 0.0 || l2 < 0.0 || l3 < 0.0 {
            continue;
        }
        if l1 * a[2] + l2 * b[2] + l3 * c[2] > p[2] {
            crossings += 1;
        }
    }
    crossings % 2 == 1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triangles_and_solids_meet_boxes_where_they_should() {
        let cube = aerosph_geometry::samples::cube(2.0);
        let b = cube.bbox().unwrap_or_else(|| panic!("empty"));
        let (lo, hi) = (b.min, b.max);
        // A box straddling a face, one inside, one clear beside it.
        let straddle = [hi[0] - 0.1, lo[1], lo[2]];
        assert!(overlaps_model(&cube, straddle, [hi[0] + 1.0, hi[1], hi[2]]));
        let c = [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]));
        assert!(overlaps_model(
            &cube,
            sub(c, [0.2; 3]),
            [c[0] + 0.2, c[1] + 0.2, c[2] + 0.2]
        ));
        assert!(!overlaps_model(
            &cube,
            [hi[0] + 0.5, lo[1], lo[2]],
            [hi[0] + 2.0, hi[1], hi[2]]
        ));
        // Diagonal: a box off a tilted triangle's plane but inside its hull.
        let tri = [[0.0, 0.0, 0.0], [4.0, 0.0, 4.0], [0.0, 4.0, 4.0]];
        assert!(!triangle_meets_box(tri, [3.0, 3.0, 0.5], [0.4; 3]));
        assert!(triangle_meets_box(tri, [1.0, 1.0, 2.0], [0.4; 3]));
    }
}
