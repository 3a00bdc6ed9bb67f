//! The site's climate fitted from hourly records: sector frequencies and a
//! Weibull distribution of the hourly mean speed per sector.
//!
//! Method. Sectors of equal width are centred on 0°, 360/n, …; a record
//! belongs to the sector whose centre is nearest its direction. Calm hours
//! (speed < [`CALM_SPEED_M_S`], where a vane's direction means nothing) are
//! spread over the sectors in proportion to each sector's fitted
//! probability of a calm hour (see [`fit_with_calms`]); a sector's
//! frequency is its share of all hours, its calms included. Each sector's
//! Weibull A, k are maximum-likelihood estimates (Cohen 1965, "Maximum
//! likelihood estimation in the Weibull distribution based on complete
//! and on censored samples", Technometrics 7(4); for wind, Seguro &
//! Lambert 2000, J. Wind Eng. Ind. Aerodyn. 85):
//! - without calms, k solves `Σ xᵏ ln x / Σ xᵏ − 1/k − mean(ln x) = 0`
//!   (Newton's method, safeguarded by bisection: the left side increases
//!   with k), then `A = (mean(xᵏ))^{1/k}` in closed form;
//! - with calms, the sector's share m of them enters as observations
//!   censored below the calm speed c (only "U < c" is known), adding
//!   `m · ln(1 − exp(−(c/A)ᵏ))` to the log-likelihood: dropping them instead
//!   biases k up by several per cent. For each k the likelihood equation
//!   of A has one root (bisection); the profile likelihood is maximised
//!   over k by golden-section search.
//!
//! A sector with fewer than [`MIN_SECTOR_RECORDS`] non-calm records takes
//! the all-direction fit (and the fit says so in its warnings).

use crate::climate::MAX_SECTORS;
use crate::error::InputError;
use crate::weather::HourlyRecord;
use aerosph_api::{Climate, SectorClimate};

/// Below this speed an hour is calm (m/s): the WMO's calm is < 0.5 m/s (1 kn).
pub const CALM_SPEED_M_S: f64 = 0.5;
/// A sector needs this many non-calm records for its own Weibull fit.
pub const MIN_SECTOR_RECORDS: usize = 10;

/// The method in one sentence, for the service to state with a fitted climate.
pub const FIT_METHOD: &str = "equal sectors centred on 0°; calm hours (< 0.5 m/s) shared among the sectors by their fitted probability of a calm (EM) and kept as left-censored observations; Weibull A and k per sector by maximum likelihood (Cohen 1965); sectors with fewer than 10 non-calm hours take the all-direction fit";

/// A fitted climate and what the fit had to assume.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    pub climate: Climate,
    pub warnings: Vec<String>,
}

/// Fits `sectors` equal sectors (1 to 360) at `reference_height_m` (the
/// records' height; EPW is 10 m). See the module doc for the method.
pub fn fit(
    records: &[HourlyRecord],
    sectors: usize,
    reference_height_m: f64,
) -> Result<Fit, InputError> {
    if sectors == 0 || sectors > MAX_SECTORS {
        return Err(InputError::new(
            "sectors",
            format!("must be 1 to {MAX_SECTORS}, got {sectors}"),
        ));
    }
    if !(reference_height_m.is_finite() && reference_height_m > 0.0) {
        return Err(InputError::new("reference_height_m", "must be positive"));
    }
    let width = 360.0 / sectors as f64;
    let mut speeds: Vec<Vec<f64>> = vec![Vec::new(); sectors];
    let mut calms = 0usize;
    for r in records {
        if r.speed_m_s < CALM_SPEED_M_S {
            calms += 1;
        } else {
            speeds[sector_of(r.direction_deg, width, sectors)].push(r.speed_m_s);
        }
    }
    let all: Vec<f64> = speeds.iter().flatten().copied().collect();
    if all.len() < MIN_SECTOR_RECORDS {
        return Err(InputError::new(
            "records",
            format!(
                "{} non-calm records (speed ≥ {CALM_SPEED_M_S} m/s); at least {MIN_SECTOR_RECORDS} are needed",
                all.len()
            ),
        ));
    }
    let overall = weibull_mle_censored(&all, calms as f64, CALM_SPEED_M_S);
    let mut warnings = Vec::new();
    if calms > 0 {
        warnings.push(format!(
            "{calms} calm hours (< {CALM_SPEED_M_S} m/s) of {} spread over the sectors by their fitted probability of a calm",
            records.len()
        ));
    }
    for (s, x) in speeds
        .iter()
        .enumerate()
        .filter(|(_, x)| x.len() < MIN_SECTOR_RECORDS)
    {
        warnings.push(format!(
            "sector {}° has {} non-calm records (< {MIN_SECTOR_RECORDS}): it takes the all-direction Weibull fit",
            s as f64 * width,
            x.len()
        ));
    }
    let (weibull, shares) = fit_with_calms(&speeds, calms as f64, overall);
    let total = records.len() as f64;
    let sectors = weibull
        .iter()
        .zip(&shares)
        .zip(&speeds)
        .enumerate()
        .map(|(s, ((&(a, k), &m), x))| SectorClimate {
            direction_deg: s as f64 * width,
            frequency: (x.len() as f64 + m) / total,
            weibull_a_m_s: a,
            weibull_k: k,
        })
        .collect();
    Ok(Fit {
        climate: Climate {
            reference_height_m,
            sectors,
        },
        warnings,
    })
}

/// Each sector's Weibull (A, k) and its share of the `calms`, by
/// expectation–maximisation (Dempster, Laird & Rubin 1977, JRSS B 39): a
/// calm's sector is unknown, so each sector takes the calms in proportion
/// to `f_s · F_s(c)` (its frequency times its fitted probability of a
/// calm), refits with them censored, until the shares settle. Sectors too
/// sparse for a fit keep `overall`.
fn fit_with_calms(
    speeds: &[Vec<f64>],
    calms: f64,
    overall: (f64, f64),
) -> (Vec<(f64, f64)>, Vec<f64>) {
    let n: f64 = speeds.iter().map(|x| x.len() as f64).sum();
    let mut shares: Vec<f64> = speeds.iter().map(|x| calms * x.len() as f64 / n).collect();
    let mut weibull = vec![overall; speeds.len()];
    for round in 0..EM_MAX_ITERATIONS {
        for ((w, x), &m) in weibull.iter_mut().zip(speeds).zip(&shares) {
            if x.len() >= MIN_SECTOR_RECORDS {
                *w = censored_fit(x, m, CALM_SPEED_M_S, (round > 0).then_some(w.1));
            }
        }
        if calms == 0.0 {
            break;
        }
        let q: Vec<f64> = weibull
            .iter()
            .zip(speeds)
            .zip(&shares)
            .map(|((&(a, k), x), &m)| {
                (x.len() as f64 + m) * -(-(CALM_SPEED_M_S / a).powf(k)).exp_m1()
            })
            .collect();
        let sum: f64 = q.iter().sum();
        let next: Vec<f64> = q.iter().map(|qs| calms * qs / sum).collect();
        let change: f64 = next.iter().zip(&shares).map(|(a, b)| (a - b).abs()).sum();
        shares = next;
        if change < EM_TOLERANCE_HOURS {
            break;
        }
    }
    (weibull, shares)
}

/// The EM of [`fit_with_calms`] stops when the calm shares move by less
/// than this many hours in all, or after so many rounds.
const EM_TOLERANCE_HOURS: f64 = 1e-3;
const EM_MAX_ITERATIONS: usize = 200;

/// The sector (centred on 0°) whose centre is nearest `direction_deg`.
pub fn sector_of(direction_deg: f64, width: f64, sectors: usize) -> usize {
    ((direction_deg.rem_euclid(360.0) + 0.5 * width) / width).floor() as usize % sectors
}

/// Maximum-likelihood Weibull (A, k) of positive samples (at least 2,
/// not all equal; a degenerate sample gets a large k at its value).
pub fn weibull_mle(x: &[f64]) -> (f64, f64) {
    // Speeds over their maximum: xᵏ cannot overflow; A scales back at the end.
    let top = x.iter().copied().fold(0.0, f64::max);
    let y: Vec<f64> = x.iter().map(|v| v / top).collect();
    let ln: Vec<f64> = y.iter().map(|v| v.ln()).collect();
    let n = y.len() as f64;
    let mean_ln = ln.iter().sum::<f64>() / n;
    let var_ln = ln.iter().map(|l| (l - mean_ln).powi(2)).sum::<f64>() / n;
    if var_ln <= 1e-24 {
        return (top * y[0], K_MAX);
    }
    // ln x of a Weibull is Gumbel with standard deviation π/(k√6): the start.
    let mut k = (std::f64::consts::PI / (6.0 * var_ln).sqrt()).clamp(K_MIN, K_MAX);
    let (mut lo, mut hi) = (K_MIN, K_MAX);
    for _ in 0..200 {
        let (g, dg) = mle_equation(&y, &ln, mean_ln, k);
        if g > 0.0 {
            hi = k
        } else {
            lo = k
        }
        let newton = k - g / dg;
        let next = if newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        if (next - k).abs() < 1e-13 * k {
            k = next;
            break;
        }
        k = next;
    }
    let mean_pow = y.iter().map(|v| v.powf(k)).sum::<f64>() / n;
    (top * mean_pow.powf(1.0 / k), k)
}

/// Maximum-likelihood Weibull (A, k) of positive samples `x` (each ≥ `c`)
/// plus `m` observations known only to lie below `c` (left-censored);
/// `m = 0` is [`weibull_mle`].
pub fn weibull_mle_censored(x: &[f64], m: f64, c: f64) -> (f64, f64) {
    censored_fit(x, m, c, None)
}

/// [`weibull_mle_censored`], searching k within ±[`HINT_SPAN`] (in ln k)
/// of `hint` first (the EM's previous round), the whole range if the
/// maximum lies on that bracket's edge.
fn censored_fit(x: &[f64], m: f64, c: f64, hint: Option<f64>) -> (f64, f64) {
    if m <= 0.0 {
        return weibull_mle(x);
    }
    let top = x.iter().copied().fold(0.0, f64::max);
    let ln: Vec<f64> = x.iter().map(|v| (v / top).ln()).collect();
    let c = c / top;
    let full = (K_MIN.ln(), K_MAX.ln());
    let near = hint.map(|k| (k.ln() - HINT_SPAN, k.ln() + HINT_SPAN));
    let mut ln_k = golden_max(
        |t| censored_profile(&ln, m, c, t.exp()).0,
        near.unwrap_or(full),
    );
    if let Some((a, b)) = near
        && (ln_k - a < 1e-6 || b - ln_k < 1e-6)
    {
        ln_k = golden_max(|t| censored_profile(&ln, m, c, t.exp()).0, full);
    }
    let k = ln_k.exp();
    let (_, w) = censored_profile(&ln, m, c, k);
    // w = A^(−k).
    (top * w.powf(-1.0 / k), k)
}

/// The half-width in ln k of the EM's warm-started search.
const HINT_SPAN: f64 = 0.1;

/// The maximiser of a unimodal `f` on [a, b] by golden-section search.
fn golden_max(f: impl Fn(f64) -> f64, (mut a, mut b): (f64, f64)) -> f64 {
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    let (mut p, mut q) = (b - phi * (b - a), a + phi * (b - a));
    let (mut fp, mut fq) = (f(p), f(q));
    while b - a > 1e-10 {
        if fp < fq {
            a = p;
            (p, fp) = (q, fq);
            q = a + phi * (b - a);
            fq = f(q);
        } else {
            b = q;
            (q, fq) = (p, fp);
            p = b - phi * (b - a);
            fp = f(p);
        }
    }
    0.5 * (a + b)
}

/// The censored log-likelihood maximised over A at shape k (up to a
/// constant), and the maximising `w = A^(−k)`, from `ln` = ln(x/top): the
/// root of `S·w − n − m·C·w/(exp(C·w) − 1) = 0` (S = Σ yᵏ, C = cᵏ), which
/// increases with w from −(n + m) and is ≥ 0 at w = (n + m)/S.
fn censored_profile(ln: &[f64], m: f64, c: f64, k: f64) -> (f64, f64) {
    let n = ln.len() as f64;
    let (s, sum_ln) = ln
        .iter()
        .fold((0.0, 0.0), |(s, l), v| (s + (k * v).exp(), l + v));
    let ck = c.powf(k);
    let ratio = |t: f64| if t > 0.0 { t / t.exp_m1() } else { 1.0 };
    let (mut lo, mut hi) = (0.0, (n + m) / s);
    for _ in 0..200 {
        let w = 0.5 * (lo + hi);
        if s * w - n - m * ratio(ck * w) > 0.0 {
            hi = w
        } else {
            lo = w
        }
        if hi - lo <= 1e-15 * hi {
            break;
        }
    }
    let w = 0.5 * (lo + hi);
    let l = n * k.ln() + n * w.ln() + (k - 1.0) * sum_ln - s * w + m * (-(-ck * w).exp_m1()).ln();
    (l, w)
}

const K_MIN: f64 = 0.05;
const K_MAX: f64 = 50.0;

/// k's MLE equation g(k) and its derivative (positive: g increases).
fn mle_equation(y: &[f64], ln: &[f64], mean_ln: f64, k: f64) -> (f64, f64) {
    let (mut s0, mut s1, mut s2) = (0.0, 0.0, 0.0);
    for (v, l) in y.iter().zip(ln) {
        let p = v.powf(k);
        s0 += p;
        s1 += p * l;
        s2 += p * l * l;
    }
    let g = s1 / s0 - 1.0 / k - mean_ln;
    let dg = (s2 * s0 - s1 * s1) / (s0 * s0) + 1.0 / (k * k);
    (g, dg)
}
