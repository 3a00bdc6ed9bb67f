//! The climate fit recovers known Weibull parameters and frequencies from
//! synthetic hourly records (inverse-CDF sampling, seeded), calms included.

mod common;

use aerosph_comfort::fit::{CALM_SPEED_M_S, weibull_mle, weibull_mle_censored};
use aerosph_comfort::{HourlyRecord, fit, parse_hourly_csv};
use common::*;

/// (direction, frequency, A, k) of an 8-sector site.
const SITE: [(f64, f64, f64, f64); 8] = [
    (0.0, 0.08, 5.0, 1.8),
    (45.0, 0.06, 4.0, 1.6),
    (90.0, 0.07, 5.5, 2.0),
    (135.0, 0.09, 6.0, 2.2),
    (180.0, 0.14, 7.0, 2.1),
    (225.0, 0.22, 8.5, 2.4),
    (270.0, 0.20, 9.0, 2.6),
    (315.0, 0.14, 6.5, 1.9),
];

/// Hourly records of `years` years from SITE: the sector by its
/// frequency, the direction uniform within it, the speed by inverse CDF.
fn records(years: usize, rng: &mut Rng) -> Vec<HourlyRecord> {
    (0..8760 * years)
        .map(|_| {
            let mut u = rng.uniform();
            let &(d, _, a, k) = SITE
                .iter()
                .find(|s| {
                    u -= s.1;
                    u < 0.0
                })
                .unwrap_or(&SITE[7]);
            HourlyRecord {
                direction_deg: (d + 45.0 * (rng.uniform() - 0.5)).rem_euclid(360.0),
                speed_m_s: a * (-(1.0 - rng.uniform()).ln()).powf(1.0 / k),
            }
        })
        .collect()
}

#[test]
fn the_fit_recovers_weibull_parameters_and_frequencies_within_3_percent() {
    let mut rng = Rng(20261222);
    let recs = records(20, &mut rng);
    let calms = recs.iter().filter(|r| r.speed_m_s < CALM_SPEED_M_S).count();
    assert!(calms > 1000, "the record holds calms: {calms}");
    let f = fit(&recs, 8, 10.0).unwrap();
    assert_eq!(f.climate.reference_height_m, 10.0);
    let (mut worst_a, mut worst_k) = (0.0f64, 0.0f64);
    for (s, &(d, freq, a, k)) in f.climate.sectors.iter().zip(&SITE) {
        assert_eq!(s.direction_deg, d);
        worst_a = worst_a.max(rel(s.weibull_a_m_s, a));
        worst_k = worst_k.max(rel(s.weibull_k, k));
        assert!(
            rel(s.weibull_a_m_s, a) < 0.03,
            "{d}°: A {} vs {a}",
            s.weibull_a_m_s
        );
        assert!(rel(s.weibull_k, k) < 0.03, "{d}°: k {} vs {k}", s.weibull_k);
        assert!(
            (s.frequency - freq).abs() < 0.005,
            "{d}°: f {} vs {freq}",
            s.frequency
        );
    }
    eprintln!("worst relative error over 8 sectors: A {worst_a:.4}, k {worst_k:.4}");
    let sum: f64 = f.climate.sectors.iter().map(|s| s.frequency).sum();
    assert!((sum - 1.0).abs() < 1e-12);
    assert!(
        f.warnings.iter().any(|w| w.contains("calm")),
        "{:?}",
        f.warnings
    );
    aerosph_comfort::validate_climate(&f.climate).unwrap();
}

#[test]
fn dropping_the_calms_would_bias_k_and_the_censored_fit_does_not() {
    let mut rng = Rng(7);
    let x: Vec<f64> = (0..200_000)
        .map(|_| 4.0 * (-(1.0 - rng.uniform()).ln()).powf(1.0 / 1.6))
        .collect();
    let (kept, calms): (Vec<f64>, Vec<f64>) = x.iter().partition(|&&v| v >= CALM_SPEED_M_S);
    let (_, k_dropped) = weibull_mle(&kept);
    let (a, k) = weibull_mle_censored(&kept, calms.len() as f64, CALM_SPEED_M_S);
    assert!(rel(k_dropped, 1.6) > 0.05, "{k_dropped}");
    assert!(rel(k, 1.6) < 0.01 && rel(a, 4.0) < 0.01, "A {a}, k {k}");
    // Without calms the two estimators agree.
    let (a0, k0) = weibull_mle(&kept);
    let (a1, k1) = weibull_mle_censored(&kept, 0.0, CALM_SPEED_M_S);
    assert_eq!((a0, k0), (a1, k1));
    let complete: Vec<f64> = x.iter().map(|v| v + 1e-9).collect();
    let (ac, kc) = weibull_mle(&complete);
    assert!(rel(kc, 1.6) < 0.01 && rel(ac, 4.0) < 0.01, "A {ac}, k {kc}");
}

#[test]
fn a_sparse_sector_takes_the_all_direction_fit_with_a_warning() {
    let mut text = String::from("direction_deg,speed_m_s\n");
    let mut rng = Rng(3);
    for _ in 0..500 {
        text.push_str(&format!(
            "{},{}\n",
            90.0 + 10.0 * (rng.uniform() - 0.5),
            6.0 * (-(rng.uniform()).ln()).sqrt()
        ));
    }
    text.push_str("270,5\n270,6\n");
    let recs = parse_hourly_csv(&text).unwrap();
    let f = fit(&recs, 4, 10.0).unwrap();
    let (east, west) = (&f.climate.sectors[1], &f.climate.sectors[3]);
    assert_eq!((west.weibull_a_m_s, west.weibull_k), {
        let all: Vec<f64> = recs
            .iter()
            .map(|r| r.speed_m_s)
            .filter(|&v| v >= CALM_SPEED_M_S)
            .collect();
        let calms = (recs.len() - all.len()) as f64;
        weibull_mle_censored(&all, calms, CALM_SPEED_M_S)
    });
    assert!(east.frequency > 0.99 && west.frequency > 0.0);
    assert_eq!(f.climate.sectors[0].frequency, 0.0);
    assert!(
        f.warnings
            .iter()
            .any(|w| w.contains("270°") && w.contains("all-direction")),
        "{:?}",
        f.warnings
    );
    assert_eq!(fit(&recs[..5], 4, 10.0).unwrap_err().at, "records");
    assert_eq!(fit(&recs, 0, 10.0).unwrap_err().at, "sectors");
}
