//! The aggregation against hand-computable cases (issue 18): one sector
//! with a uniform ratio, two sectors with known weights, a cell solid in
//! one direction, and the rotation of a field with its direction.

mod common;

use aerosph_api::Criteria;
use aerosph_comfort::aggregate::{self, Aggregate, V5_TOLERANCE_M_S};
use aerosph_comfort::criteria::scheme;
use aerosph_comfort::grid::{DEFAULT_GUST_FACTOR, Sample, common_grid};
use aerosph_comfort::{Climate, PedestrianField};
use common::*;

fn aggregate(criteria: Criteria, climate: &Climate, fields: &[PedestrianField]) -> Aggregate {
    let (grid, samples) = common_grid(fields).unwrap();
    aggregate::aggregate(scheme(criteria).unwrap(), climate, grid, samples)
}

/// P(U > V) of one Weibull sector.
fn weibull_p(f: f64, scale: f64, k: f64, v: f64) -> f64 {
    f * (-(v / scale).powf(k)).exp()
}

#[test]
fn one_sector_with_a_uniform_ratio_is_the_weibull_exceedance_exactly() {
    let c = climate(vec![sector(270.0, 1.0, 6.0, 2.0)]);
    let agg = aggregate(Criteria::Nen8100, &c, &[uniform(270.0, 8.0)]);
    let r: f64 = 8.0 / 10.0;
    assert_eq!(agg.grid.len(), 100);
    for cell in &agg.cells {
        for (p, v) in [
            (cell.p_exceed_5, 5.0f64),
            (cell.p_exceed_15, 15.0),
            (cell.p_exceed_20, 20.0),
        ] {
            let exact = (-(v / (r * 6.0)).powf(2.0)).exp();
            assert!(rel(p, exact) <= 1e-12, "P(>{v}) = {p}, exact {exact}");
        }
        let v5 = r * 6.0 * (-(0.05f64).ln()).sqrt();
        assert!(
            (cell.v5_m_s - v5).abs() <= V5_TOLERANCE_M_S,
            "{} vs {v5}",
            cell.v5_m_s
        );
        // P(>5) = exp(−(5/4.8)²) = 0.338: NEN class E; P(>15) = 5.8e-5: no danger.
        assert_eq!((cell.class, cell.safety), (4, 0));
        assert_eq!(cell.worst_direction, Some(0));
    }
}

#[test]
fn lawson_multiplies_by_the_measured_gust_factor_or_the_stated_constant() {
    let c = climate(vec![sector(270.0, 1.0, 6.0, 2.0)]);
    let mut gusty = uniform(270.0, 8.0);
    gusty.gem_m_s = Some(vec![Some(10.4); 100]);
    let measured = aggregate(Criteria::LawsonLddc, &c, &[gusty]);
    let constant = aggregate(Criteria::LawsonLddc, &c, &[uniform(270.0, 8.0)]);
    let g_measured = 10.4f32 as f64 / 8.0;
    for (agg, g) in [(measured, g_measured), (constant, DEFAULT_GUST_FACTOR)] {
        let cell = agg.cells[55];
        let exact = weibull_p(1.0, 0.8 * g * 6.0, 2.0, 15.0);
        assert!(
            rel(cell.p_exceed_15, exact) <= 1e-12,
            "g {g}: {} vs {exact}",
            cell.p_exceed_15
        );
        let v5 = 0.8 * g * 6.0 * (-(0.05f64).ln()).sqrt();
        assert!((cell.v5_m_s - v5).abs() <= V5_TOLERANCE_M_S);
    }
    // A gem below the mean gives no gust factor below 1.
    let mut calm = uniform(270.0, 8.0);
    calm.gem_m_s = Some(vec![Some(6.0); 100]);
    let agg = aggregate(Criteria::LawsonLddc, &c, &[calm]);
    assert!(
        rel(
            agg.cells[0].p_exceed_15,
            weibull_p(1.0, 0.8 * 6.0, 2.0, 15.0)
        ) <= 1e-12
    );
}

#[test]
fn two_sectors_add_with_their_frequencies() {
    let c = climate(vec![
        sector(0.0, 0.3, 5.0, 1.5),
        sector(180.0, 0.7, 7.0, 2.2),
    ]);
    let agg = aggregate(
        Criteria::Nen8100,
        &c,
        &[uniform(0.0, 5.0), uniform(180.0, 10.0)],
    );
    let p = |v: f64| weibull_p(0.3, 0.5 * 5.0, 1.5, v) + weibull_p(0.7, 1.0 * 7.0, 2.2, v);
    let cell = agg.cells[42];
    assert!(rel(cell.p_exceed_5, p(5.0)) <= 1e-12);
    assert!(rel(cell.p_exceed_15, p(15.0)) <= 1e-12);
    assert!(rel(cell.p_exceed_20, p(20.0)) <= 1e-12);
    // V5 solves P = 0.05: P just below and above it brackets 0.05.
    assert!(p(cell.v5_m_s - V5_TOLERANCE_M_S) > 0.05 && p(cell.v5_m_s + V5_TOLERANCE_M_S) < 0.05);
    // At 5 m/s the 180° direction (0.7·e^−(5/7)^2.2 = 0.43 vs 0.3·e^−2^1.5 = 0.018) dominates.
    assert_eq!(cell.worst_direction, Some(1));
}

#[test]
fn a_cell_solid_in_one_direction_counts_that_sector_as_calm() {
    let c = climate(vec![
        sector(0.0, 0.4, 6.0, 2.0),
        sector(180.0, 0.6, 6.0, 2.0),
    ]);
    let solid = |col: u32, row: u32| (col, row) == (3, 4) || (col, row) == (7, 7);
    let north = field(0.0, [-10.0, -10.0], 2.0, (10, 10), |c, r| {
        (!solid(c, r)).then_some(6.0)
    });
    let south = field(180.0, [-10.0, -10.0], 2.0, (10, 10), |c, r| {
        ((c, r) != (7, 7)).then_some(6.0)
    });
    let agg = aggregate(Criteria::Nen8100, &c, &[north, south]);
    let one = agg.cells[4 * 10 + 3];
    assert!(rel(one.p_exceed_5, weibull_p(0.6, 0.6 * 6.0, 2.0, 5.0)) <= 1e-12);
    assert_eq!(one.worst_direction, Some(1));
    let both = agg.cells[7 * 10 + 7];
    assert_eq!(
        (both.class, both.safety, both.worst_direction),
        (-1, -1, None)
    );
    assert!(!both.judged() && both.v5_m_s.is_nan());
    let open = agg.cells[0];
    assert!(rel(open.p_exceed_5, weibull_p(1.0, 0.6 * 6.0, 2.0, 5.0)) <= 1e-12);
}

#[test]
fn sectors_take_the_nearest_direction() {
    let c = climate(vec![
        sector(0.0, 0.25, 5.0, 2.0),
        sector(90.0, 0.25, 5.0, 2.0),
        sector(180.0, 0.25, 5.0, 2.0),
        sector(270.0, 0.25, 5.0, 2.0),
    ]);
    assert_eq!(
        aggregate::sector_directions(&c, &[350.0, 100.0, 200.0]),
        vec![0, 1, 2, 2]
    );
    let agg = aggregate(
        Criteria::Nen8100,
        &c,
        &[uniform(350.0, 4.0), uniform(100.0, 8.0)],
    );
    // Sectors 0° and 270° use 350°; 90° and 180° use 100°.
    let p = 0.5 * weibull_p(1.0, 0.4 * 5.0, 2.0, 5.0) + 0.5 * weibull_p(1.0, 0.8 * 5.0, 2.0, 5.0);
    assert!(rel(agg.cells[0].p_exceed_5, p) <= 1e-12);
}

/// The 90° clockwise rotation of the plan (x, y) → (y, −x): how the flow
/// turns when the wind's direction grows by 90°.
fn rotate(p: [f64; 2]) -> [f64; 2] {
    [p[1], -p[0]]
}

#[test]
fn a_field_rotated_with_its_direction_gives_the_same_ratios_rotated_back() {
    let speed = |c: u32, r: u32| {
        ((c, r) != (2, 6) && (c, r) != (5, 5)).then(|| 2.0 + 0.3 * c as f32 + 0.05 * (r * r) as f32)
    };
    let north = field(0.0, [-10.0, -10.0], 2.0, (10, 10), speed);
    let mut east = north.clone();
    east.wind_direction_deg = 90.0;
    east.u_axis = [0.0, -1.0, 0.0];
    east.v_axis = [1.0, 0.0, 0.0];
    let o = rotate([-10.0, -10.0]);
    east.origin_m = [o[0], o[1], 1.75];
    // A finer third direction makes the common grid 1 m: the 2 m fields are resampled.
    let fine = field(180.0, [-12.0, -12.0], 1.0, (24, 24), |_, _| Some(5.0));
    let (grid, samples) = common_grid(&[north, east, fine]).unwrap();
    assert_eq!(
        (grid.cell_m, grid.columns, grid.rows, grid.origin_m),
        (1.0, 20, 20, [-10.0, -10.0])
    );
    let (mut fluid, mut solid) = (0, 0);
    for i in 0..grid.len() {
        let j = grid.cell_at(rotate(grid.centre(i))).unwrap();
        match (samples[0].cells[i], samples[1].cells[j]) {
            (Sample::Fluid { ratio: a, .. }, Sample::Fluid { ratio: b, .. }) => {
                assert!(rel(b, a) <= 1e-9, "cell {i}: {a} vs {b}");
                fluid += 1;
            }
            (Sample::Solid, Sample::Solid) => solid += 1,
            (a, b) => panic!("cell {i}: {a:?} vs rotated {b:?}"),
        }
    }
    // Each solid 2 m cell covers four 1 m cells.
    assert_eq!((fluid, solid), (392, 8));
    // The resampling interpolates: a 1 m cell between 2 m centres differs from both.
    let Sample::Fluid { ratio, .. } = samples[0].cells[grid.cell_at([0.5, -9.5]).unwrap()] else {
        panic!()
    };
    let (left, right) = ((2.0 + 0.3 * 4.0) / 10.0, (2.0 + 0.3 * 5.0) / 10.0);
    assert!(ratio > left + 1e-6 && ratio < right - 1e-6, "{ratio}");
}
