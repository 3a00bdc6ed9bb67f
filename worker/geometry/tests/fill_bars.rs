//! The fill against analytic solids: the bars of issue 3.

use std::f64::consts::PI;

use aerosph_geometry::fill::{FillParams, SiteClass, fill_mesh};
use aerosph_geometry::mesh::Mesh;
use aerosph_geometry::samples::{hollow_box, plate, sphere, torus};
use aerosph_geometry::stats::analyze_mesh;
use proptest::prelude::*;

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[test]
fn sphere_shell_holds_its_volume_and_nothing_strays() {
    let (c, r, dx) = ([0.31, -0.17, 12.43], 12.0, 1.0);
    let mesh = sphere(c, r, 96, 192);
    assert!(analyze_mesh(&mesh).watertight);
    for depth in [2.0, 3.0, 4.5] {
        let fill = fill_mesh(
            &mesh,
            &FillParams {
                spacing: dx,
                depth: Some(depth),
            },
        )
        .unwrap();
        let p = fill.positions();
        let shell = 4.0 / 3.0 * PI * (r.powi(3) - (r - depth).powi(3)) / dx.powi(3);
        let n = p.len() as f64;
        assert!(
            (n / shell - 1.0).abs() <= 0.05,
            "depth {depth}: {n} particles vs shell {shell:.0}"
        );
        let worst = p.iter().map(|q| dist(*q, c) - r).fold(f64::MIN, f64::max);
        assert!(worst <= dx / 2.0, "a particle {worst} outside");
        let deepest = p.iter().map(|q| r - dist(*q, c)).fold(f64::MIN, f64::max);
        assert!(deepest <= depth + 1e-9, "a particle {deepest} deep");
        // The solid is thick: no surface particles needed.
        assert!(fill.surface.is_empty());
    }
}

#[test]
fn sphere_with_a_hole_is_still_filled() {
    let (c, r, dx) = ([0.2, 0.4, 10.1], 8.0, 0.5);
    let full = sphere(c, r, 48, 96);
    // Cut away a cap of triangles near the north pole and a patch on the
    // east side; no axis ray passes through two holes.
    let holed = Mesh::new(
        full.triangles
            .iter()
            .filter(|t| {
                let z = t.vertices.iter().map(|v| v[2]).sum::<f64>() / 3.0 - c[2];
                let y = t.vertices.iter().map(|v| v[1]).sum::<f64>() / 3.0 - c[1];
                let x = t.vertices.iter().map(|v| v[0]).sum::<f64>() / 3.0 - c[0];
                !(z > 0.9 * r || (x > 0.0 && y.abs() < 1.5 && z.abs() < 2.0))
            })
            .copied()
            .collect(),
    );
    let stats = analyze_mesh(&holed);
    assert!(!stats.watertight && stats.open_edges > 0);
    let params = FillParams {
        spacing: dx,
        depth: Some(100.0),
    };
    let a = fill_mesh(&full, &params).unwrap().fixed_site_count() as f64;
    let holed_fill = fill_mesh(&holed, &params).unwrap();
    let b = holed_fill.fixed_site_count() as f64;
    let volume = 4.0 / 3.0 * PI * r.powi(3) / dx.powi(3);
    assert!((a / volume - 1.0).abs() < 0.02, "{a} vs {volume}");
    assert!((b / a - 1.0).abs() < 0.02, "holed {b} vs whole {a}");
    for q in holed_fill.positions() {
        assert!(dist(q, c) <= r + dx / 2.0);
    }
}

#[test]
fn closed_cavity_stays_empty() {
    let outer = ([0.0, 0.0, 0.0], [20.0, 20.0, 20.0]);
    let cavity = ([6.0, 6.0, 6.0], [14.0, 14.0, 14.0]);
    let mesh = hollow_box(outer, cavity);
    let s = analyze_mesh(&mesh);
    assert!(s.watertight);
    assert!((s.volume_m3.unwrap() - (8000.0 - 512.0)).abs() < 1e-9);
    let fill = fill_mesh(
        &mesh,
        &FillParams {
            spacing: 1.0,
            depth: Some(50.0),
        },
    )
    .unwrap();
    // Sites at 0.5, 1.5, … 19.5: the walls hold exactly 20³ − 8³.
    assert_eq!(fill.fixed_site_count(), 8000 - 512);
    for q in fill.positions() {
        let in_cavity = (0..3).all(|k| q[k] > cavity.0[k] && q[k] < cavity.1[k]);
        assert!(!in_cavity, "{q:?} in the cavity");
    }
    // With the default depth (3 dx) the middle of the 6 m walls is left out,
    // and the cavity is still empty.
    let thin = fill_mesh(&mesh, &FillParams::new(1.0)).unwrap();
    assert!(thin.fixed_site_count() < 8000 - 512);
    for k in 0..20 {
        for j in 0..20 {
            for i in 0..20 {
                let c = thin.class_of(i, j, k);
                let in_cavity = [i, j, k].iter().all(|&n| (6..14).contains(&n));
                if in_cavity {
                    assert_eq!(c, SiteClass::Outside);
                } else {
                    assert_ne!(c, SiteClass::Outside);
                }
            }
        }
    }
}

fn check_plate(corner: [f64; 3], a: [f64; 3], b: [f64; 3], dx: f64) {
    let mesh = plate(corner, a, b, 4);
    let fill = fill_mesh(&mesh, &FillParams::new(dx)).unwrap();
    assert_eq!(fill.fixed_site_count(), 0, "an open plate has no inside");
    let area = {
        let n = [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ];
        (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
    };
    let expected = area / (dx * dx);
    let n = fill.surface.len() as f64;
    eprintln!("plate: {n} particles, area/dx² = {expected}");
    assert!(n >= 0.9 * expected, "{n} particles, area/dx² = {expected}");
    // Every particle lies on the plate: solve q = corner + s a + t b.
    let aa = a.iter().zip(&a).map(|(x, y)| x * y).sum::<f64>();
    let bb = b.iter().zip(&b).map(|(x, y)| x * y).sum::<f64>();
    let ab = a.iter().zip(&b).map(|(x, y)| x * y).sum::<f64>();
    for q in &fill.surface {
        let d = [q[0] - corner[0], q[1] - corner[1], q[2] - corner[2]];
        let da = d.iter().zip(&a).map(|(x, y)| x * y).sum::<f64>();
        let db = d.iter().zip(&b).map(|(x, y)| x * y).sum::<f64>();
        let det = aa * bb - ab * ab;
        let s = (da * bb - db * ab) / det;
        let t = (db * aa - da * ab) / det;
        let back = [0, 1, 2].map(|k| corner[k] + s * a[k] + t * b[k]);
        assert!(dist(back, *q) < 1e-9, "{q:?} off the plate plane");
        assert!(
            (-1e-9..=1.0 + 1e-9).contains(&s) && (-1e-9..=1.0 + 1e-9).contains(&t),
            "{q:?} beyond the plate"
        );
    }
}

#[test]
fn open_plates_get_particles_on_the_surface() {
    check_plate([0.3, 0.2, 1.37], [10.0, 0.0, 0.0], [0.0, 8.0, 0.0], 1.0);
    let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
    check_plate(
        [0.0, 0.0, 0.0],
        [12.0, 0.0, 0.0],
        [0.0, 9.0 * c, 9.0 * s],
        0.5,
    );
    // A vertical plate aligned with lattice planes.
    check_plate([0.0, 0.0, 0.0], [6.0, 0.0, 0.0], [0.0, 0.0, 5.0], 0.5);
}

#[test]
fn thin_closed_slab_gets_one_layer() {
    // 0.2 dx thick, between two lattice planes: no site inside it.
    let slab = aerosph_geometry::samples::cuboid([0.0, 0.0, 0.0], [10.0, 10.0, 0.2]);
    let fill = fill_mesh(&slab, &FillParams::new(1.0)).unwrap();
    assert_eq!(fill.fixed_site_count(), 0);
    let n = fill.surface.len();
    assert!((100..=121).contains(&n), "{n}");
    for q in &fill.surface {
        assert!((-1e-12..=0.2 + 1e-12).contains(&q[2]));
    }
}

#[test]
fn torus_count_matches_volume() {
    let (r_major, r_minor, dx) = (10.0, 4.0, 0.5);
    let mesh = torus([0.13, 0.29, 5.0], r_major, r_minor, 192, 64);
    let s = analyze_mesh(&mesh);
    assert!(s.watertight);
    let volume = 2.0 * PI * PI * r_major * r_minor * r_minor;
    let fill = fill_mesh(
        &mesh,
        &FillParams {
            spacing: dx,
            depth: Some(r_minor),
        },
    )
    .unwrap();
    let n = fill.fixed_site_count() as f64;
    assert!((n * dx.powi(3) / volume - 1.0).abs() < 0.02, "{n}");
    // With a depth of 1 m only the tube's outer shell stays.
    let shell = fill_mesh(
        &mesh,
        &FillParams {
            spacing: dx,
            depth: Some(1.0),
        },
    )
    .unwrap();
    let shell_volume = 2.0 * PI * PI * r_major * (r_minor.powi(2) - (r_minor - 1.0).powi(2));
    let m = shell.fixed_site_count() as f64;
    assert!((m * dx.powi(3) / shell_volume - 1.0).abs() < 0.05, "{m}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    /// A box in any orientation and position: the lattice count matches its
    /// volume, and nothing lies more than dx/2 outside it.
    #[test]
    fn rotated_boxes_fill_to_their_volume(
        yaw in 0.0f64..360.0,
        pitch in 0.0f64..90.0,
        shift in proptest::array::uniform3(-3.0f64..3.0),
    ) {
        let (lx, ly, lz) = (9.0, 6.0, 4.0);
        let b = aerosph_geometry::samples::cuboid([-lx / 2.0, -ly / 2.0, -lz / 2.0], [lx / 2.0, ly / 2.0, lz / 2.0]);
        let (cy, sy) = (yaw.to_radians().cos(), yaw.to_radians().sin());
        let (cp, sp) = (pitch.to_radians().cos(), pitch.to_radians().sin());
        let rot = |v: [f64; 3]| {
            // About x by `pitch`, then about z by `yaw`, then shifted.
            let (x, y, z) = (v[0], cp * v[1] - sp * v[2], sp * v[1] + cp * v[2]);
            [cy * x - sy * y + shift[0], sy * x + cy * y + shift[1], z + shift[2]]
        };
        let inv = |p: [f64; 3]| {
            let (x0, y0, z0) = (p[0] - shift[0], p[1] - shift[1], p[2] - shift[2]);
            let (x, y) = (cy * x0 + sy * y0, -sy * x0 + cy * y0);
            [x, cp * y + sp * z0, -sp * y + cp * z0]
        };
        let mesh = b.map_vertices(rot);
        let dx = 0.25;
        let fill = fill_mesh(&mesh, &FillParams { spacing: dx, depth: Some(10.0) }).unwrap();
        let n = fill.fixed_site_count() as f64;
        let volume = lx * ly * lz / dx.powi(3);
        prop_assert!((n / volume - 1.0).abs() < 0.03, "{} vs {}", n, volume);
        for q in fill.positions() {
            let l = inv(q);
            let out = [l[0].abs() - lx / 2.0, l[1].abs() - ly / 2.0, l[2].abs() - lz / 2.0]
                .into_iter()
                .fold(f64::MIN, f64::max);
            prop_assert!(out <= dx / 2.0 + 1e-9, "{:?} is {} outside", q, out);
        }
    }
}
