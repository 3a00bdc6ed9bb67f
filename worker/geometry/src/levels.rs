//! Variable resolution's regions (API.md v1.1 `resolution.levels`,
//! `resolution.refine_margin_m`): nested boxes around the model, the
//! finest spacing nearest it, the spacing doubling at each level outward.
//!
//! The region rule, level 0 the finest of K levels:
//! - Level 0 covers the model's bounding box (wind frame) with a margin m₀
//!   upstream, to both sides and above, and `WAKE_MARGINS` × m₀
//!   downstream, where the wake is; it stands on the ground. m₀ is
//!   `refine_margin_m`, else `DEFAULT_MARGIN_H` model heights.
//! - Level L ≥ 1 covers level L − 1 with a margin m_L = max(m₀,
//!   `MIN_MARGIN_SPACINGS` of its own spacing) on the same sides (again
//!   `WAKE_MARGINS` × m_L downstream), so every shell holds the coupling's
//!   buffer layers and an interior of its own.
//! - The coarsest level is the whole domain, whose lattice is that of the
//!   coarsest spacing. Every finer box is widened to whole cells of the
//!   level around it (its faces on the coarser lattice), so that 2 × 2 × 2
//!   fine cells fill each coarse cell, then clipped to the domain.
//!
//! A level's sites are those of its box not covered by the finer box
//! inside it, above the ground and in the ground layers under its
//! footprint (the uniform domain's count of sites, per level). The solver
//! that couples the levels is not built yet; this is what it will run on
//! and what `aerosph-worker geometry domain` reports.

use crate::domain::{Domain, DomainSpec, Resolution};
use crate::error::GeometryError;
use crate::mesh::{Aabb, Vec3};

/// Most levels a run may ask for (API.md: 1–5).
pub const MAX_LEVELS: u32 = 5;

/// The finest region's default margin around the model, in model heights.
pub const DEFAULT_MARGIN_H: f64 = 0.5;

/// Margins downstream of each region, where the wake is.
pub const WAKE_MARGINS: f64 = 3.0;

/// A coarser region's margin is at least this many of its own spacings:
/// two kernel supports (2 × 2.6 spacings) of buffer and some interior.
pub const MIN_MARGIN_SPACINGS: f64 = 8.0;

/// What the scenario asks of the levels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LevelSpec {
    pub levels: u32,
    pub refine_margin_m: Option<f64>,
}

impl Default for LevelSpec {
    fn default() -> Self {
        LevelSpec {
            levels: 1,
            refine_margin_m: None,
        }
    }
}

/// One level's region.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Level {
    /// 0 is the finest.
    pub level: u32,
    pub spacing_m: f64,
    pub box_min: Vec3,
    pub box_max: Vec3,
    /// Sites of this level (its box less the finer box; ground included).
    pub sites: u64,
}

/// The levels and the domain (at the coarsest spacing) they divide.
#[derive(Clone, Debug, PartialEq)]
pub struct LevelPlan {
    pub domain: Domain,
    /// Finest first.
    pub levels: Vec<Level>,
}

impl LevelPlan {
    pub fn total_sites(&self) -> u64 {
        self.levels.iter().map(|l| l.sites).sum()
    }

    pub fn finest_spacing(&self) -> f64 {
        self.levels[0].spacing_m
    }

    /// Particle-steps per step of the finest level when each level steps
    /// at its own acoustic dt (∝ its spacing: level L once every 2^L
    /// finest steps).
    pub fn work_per_finest_step(&self) -> f64 {
        self.levels
            .iter()
            .map(|l| l.sites as f64 / f64::from(1u32 << l.level))
            .sum()
    }
}

/// The levels of a domain around `bbox`. `resolution` gives the finest
/// spacing, or the total sites over all levels.
pub fn plan(
    bbox: &Aabb,
    ground_z: f64,
    spec: &DomainSpec,
    resolution: Resolution,
    ground_layers: usize,
    levels: &LevelSpec,
) -> Result<LevelPlan, GeometryError> {
    let k = levels.levels;
    if !(1..=MAX_LEVELS).contains(&k) {
        return Err(GeometryError::invalid(
            "resolution.levels",
            format!("{k} (must be 1–{MAX_LEVELS})"),
        ));
    }
    if k == 1 && levels.refine_margin_m.is_some() {
        return Err(GeometryError::invalid(
            "resolution.refine_margin_m",
            "applies only with resolution.levels > 1",
        ));
    }
    let build = |d0: f64| {
        let coarse = d0 * f64::from(1u32 << (k - 1));
        let domain = Domain::new(
            bbox,
            ground_z,
            spec,
            Resolution::SpacingM(coarse),
            ground_layers,
        )?;
        regions(&domain, k, levels.refine_margin_m)
    };
    match resolution {
        Resolution::SpacingM(d0) => build(crate::error::positive("particle_spacing_m", d0)?),
        Resolution::TargetParticles(n) => {
            if n == 0 {
                return Err(GeometryError::invalid("target_particles", "0"));
            }
            // The uniform domain's spacing for n sites, then the finest
            // spacing scaled until the levels' total comes close.
            let uniform = Domain::new(bbox, ground_z, spec, resolution, ground_layers)?;
            let mut d0 = uniform.spacing;
            for _ in 0..6 {
                let p = build(d0)?;
                d0 *= (p.total_sites() as f64 / n as f64).cbrt();
            }
            build(d0)
        }
    }
}

/// The regions of `domain` (built at the coarsest spacing) for `k` levels.
fn regions(domain: &Domain, k: u32, margin: Option<f64>) -> Result<LevelPlan, GeometryError> {
    let h = domain.model_height;
    let m0 = match margin {
        None => DEFAULT_MARGIN_H * h,
        Some(m) if m.is_finite() && m >= 0.0 => m,
        Some(m) => {
            return Err(GeometryError::invalid(
                "resolution.refine_margin_m",
                format!("{m} m (must be finite and ≥ 0)"),
            ));
        }
    };
    let spacing = |l: u32| domain.spacing / f64::from(1u32 << (k - 1 - l));
    if let Some(a) = (0..3).find(|&a| domain.dims[a] <= 1) {
        return Err(GeometryError::invalid(
            "resolution.levels",
            format!(
                "{k} levels: the coarsest spacing {:.3} m exceeds the domain's {} ({:.3} m); use fewer levels or a finer spacing",
                domain.spacing,
                ["length", "width", "height"][a],
                domain.size()[a]
            ),
        ));
    }
    let whole = (domain.min, domain.max);
    let mut boxes: Vec<(Vec3, Vec3)> = Vec::with_capacity(k as usize);
    let mut inner = (domain.model_bbox.min, domain.model_bbox.max);
    inner.0[2] = domain.ground_z;
    for l in 0..k - 1 {
        let m = if l == 0 {
            m0
        } else {
            m0.max(MIN_MARGIN_SPACINGS * spacing(l))
        };
        let grown = grow(inner, m, domain.ground_z);
        if l == 0 && !inside(grown, whole) {
            return Err(GeometryError::invalid(
                "resolution.refine_margin_m",
                format!(
                    "{m0:.3} m does not fit the domain: the finest region (the model's box, {m0:.3} m upstream, to the sides and above, {:.3} m downstream) reaches past its boundary; use a smaller margin or a larger domain",
                    WAKE_MARGINS * m0
                ),
            ));
        }
        let b = clip(snap(grown, domain.min, spacing(l + 1)), whole);
        if b == whole {
            return Err(GeometryError::invalid(
                "resolution.levels",
                format!(
                    "{k} levels do not fit: level {l}'s region (margin {m:.3} m) already covers the whole domain, so level {} would be empty; use at most {} levels or a smaller margin",
                    l + 1,
                    l + 1
                ),
            ));
        }
        boxes.push(b);
        inner = b;
    }
    boxes.push(whole);
    let mut levels = Vec::with_capacity(k as usize);
    for (l, b) in boxes.iter().enumerate() {
        let d = spacing(l as u32);
        let finer = l.checked_sub(1).map(|f| boxes[f]);
        let own = sites(*b, d, domain.ground_layers);
        let less = finer.map_or(0, |f| sites(f, d, domain.ground_layers));
        levels.push(Level {
            level: l as u32,
            spacing_m: d,
            box_min: b.0,
            box_max: b.1,
            sites: own - less,
        });
    }
    Ok(LevelPlan {
        domain: *domain,
        levels,
    })
}

/// `b` grown by `m` upstream, to the sides and above, `WAKE_MARGINS` × m
/// downstream; still on the ground.
fn grow(b: (Vec3, Vec3), m: f64, ground: f64) -> (Vec3, Vec3) {
    (
        [b.0[0] - m, b.0[1] - m, ground],
        [b.1[0] + WAKE_MARGINS * m, b.1[1] + m, b.1[2] + m],
    )
}

fn inside(b: (Vec3, Vec3), outer: (Vec3, Vec3)) -> bool {
    // A face on the boundary, to rounding, is inside.
    let tol = 1e-9 * (outer.1[0] - outer.0[0]).abs().max(1.0);
    (0..3).all(|a| b.0[a] >= outer.0[a] - tol && b.1[a] <= outer.1[a] + tol)
}

/// `b` widened to whole cells of edge `d` from `origin`.
fn snap(b: (Vec3, Vec3), origin: Vec3, d: f64) -> (Vec3, Vec3) {
    // The tolerance keeps a face already on the lattice from moving a cell.
    let lo = |x: f64, o: f64| o + ((x - o) / d + 1e-9).floor() * d;
    let hi = |x: f64, o: f64| o + ((x - o) / d - 1e-9).ceil() * d;
    (
        std::array::from_fn(|a| lo(b.0[a], origin[a])),
        std::array::from_fn(|a| hi(b.1[a], origin[a])),
    )
}

fn clip(b: (Vec3, Vec3), outer: (Vec3, Vec3)) -> (Vec3, Vec3) {
    (
        std::array::from_fn(|a| b.0[a].max(outer.0[a])),
        std::array::from_fn(|a| b.1[a].min(outer.1[a])),
    )
}

/// Sites of a box on the lattice of edge `d` (its faces on that lattice),
/// with `ground_layers` layers under its footprint.
fn sites(b: (Vec3, Vec3), d: f64, ground_layers: usize) -> u64 {
    let n: [u64; 3] = std::array::from_fn(|a| ((b.1[a] - b.0[a]) / d).round().max(0.0) as u64);
    n[0] * n[1] * (n[2] + ground_layers as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 10 m cube on the ground at the origin, the COST 732 domain.
    fn cube() -> Aabb {
        Aabb {
            min: [0.0, 0.0, 0.0],
            max: [10.0, 10.0, 10.0],
        }
    }

    fn plan_of(levels: u32, margin: Option<f64>, d0: f64) -> Result<LevelPlan, GeometryError> {
        plan(
            &cube(),
            0.0,
            &DomainSpec::default(),
            Resolution::SpacingM(d0),
            3,
            &LevelSpec {
                levels,
                refine_margin_m: margin,
            },
        )
    }

    fn field(e: GeometryError) -> &'static str {
        match e {
            GeometryError::Invalid { what, .. } => what,
            e => panic!("{e}"),
        }
    }

    #[test]
    fn one_level_is_the_uniform_domain() {
        let p = plan_of(1, None, 1.0).unwrap();
        assert_eq!(p.levels.len(), 1);
        assert_eq!(p.levels[0].sites, p.domain.total_sites());
        assert_eq!(p.finest_spacing(), 1.0);
    }

    #[test]
    fn three_levels_nest_on_each_others_lattices_and_count_every_site_once() {
        let p = plan_of(3, None, 0.5).unwrap();
        let l = &p.levels;
        assert_eq!(
            l.iter().map(|l| l.spacing_m).collect::<Vec<_>>(),
            [0.5, 1.0, 2.0]
        );
        // Level 0: the cube with 5 m (H/2) around it, 15 m downstream, on
        // lattice 1 m; it covers the cube.
        assert_eq!(l[0].box_min, [-5.0, -5.0, 0.0]);
        assert_eq!(l[0].box_max, [25.0, 15.0, 15.0]);
        // Level 1: margin max(5, 8 × 1) = 8 m, 24 m downstream, on the 2 m
        // lattice of the domain (x from −50, y from −50).
        assert_eq!(l[1].box_min, [-14.0, -14.0, 0.0]);
        assert_eq!(l[1].box_max, [50.0, 24.0, 24.0]);
        assert_eq!((l[2].box_min, l[2].box_max), (p.domain.min, p.domain.max));
        // Sites: level 0's box at 0.5 m; level 1's at 1 m less level 0's
        // footprint and volume at 1 m; the rest at 2 m.
        assert_eq!(l[0].sites, 60 * 40 * (30 + 3));
        assert_eq!(l[1].sites, 64 * 38 * (24 + 3) - 30 * 20 * (15 + 3));
        let d = p.domain.total_sites();
        assert_eq!(l[2].sites, d - 32 * 19 * (12 + 3));
        // Against the uniform 0.5 m domain, far fewer sites.
        let uniform = Domain::new(
            &cube(),
            0.0,
            &DomainSpec::default(),
            Resolution::SpacingM(0.5),
            3,
        )
        .unwrap()
        .total_sites();
        assert!(
            p.total_sites() * 10 < uniform,
            "{} vs {uniform}",
            p.total_sites()
        );
        let work = l[0].sites as f64 + l[1].sites as f64 / 2.0 + l[2].sites as f64 / 4.0;
        assert_eq!(p.work_per_finest_step(), work);
    }

    #[test]
    fn a_target_count_sets_the_finest_spacing_for_all_levels() {
        let p = plan(
            &cube(),
            0.0,
            &DomainSpec::default(),
            Resolution::TargetParticles(400_000),
            3,
            &LevelSpec {
                levels: 3,
                refine_margin_m: None,
            },
        )
        .unwrap();
        let t = p.total_sites() as f64;
        assert!((t / 4.0e5 - 1.0).abs() < 0.1, "{t} sites");
        assert_eq!(p.levels[2].spacing_m, 4.0 * p.finest_spacing());
    }

    #[test]
    fn bad_levels_and_margins_name_their_field() {
        for k in [0, 6] {
            assert_eq!(
                field(plan_of(k, None, 1.0).unwrap_err()),
                "resolution.levels"
            );
        }
        assert_eq!(
            field(plan_of(1, Some(5.0), 1.0).unwrap_err()),
            "resolution.refine_margin_m"
        );
        // Upstream room is 5H = 50 m, so a 60 m margin does not fit; 30 m
        // does (50 m room to the sides, 50 m above the cube, 90 m of the
        // 150 m downstream).
        assert_eq!(
            field(plan_of(2, Some(60.0), 1.0).unwrap_err()),
            "resolution.refine_margin_m"
        );
        assert!(plan_of(2, Some(30.0), 1.0).is_ok());
        assert_eq!(
            field(plan_of(2, Some(-1.0), 1.0).unwrap_err()),
            "resolution.refine_margin_m"
        );
        // Five levels from 8 m: the coarsest spacing 128 m exceeds the
        // 60 m height.
        let e = plan_of(5, None, 8.0).unwrap_err();
        assert_eq!(field(e), "resolution.levels");
        // A margin of 45 m with 3 levels: level 0 fits, level 1's region
        // (45 m more each side) covers the whole domain.
        let e = plan_of(3, Some(45.0), 1.0).unwrap_err();
        assert!(e.to_string().contains("already covers"), "{e}");
    }
}
