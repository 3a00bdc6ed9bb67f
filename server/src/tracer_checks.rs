//! The checks of a scenario's `tracers` that need the domain and the
//! model (the rest are in `aerosph_api::tracers`): a release box must lie
//! in the domain and not wholly inside a solid, and a box zone must hold
//! some air. "Inside a solid" is the geometry's ray-parity fill of the
//! model (on a lattice of at most 128 sites along its largest side, or the
//! run's spacing if finer is cheaper) or below the ground. No SQL.

use aerosph_api::Scenario;
use aerosph_api::tracers::BoxM;
use aerosph_geometry::Mesh;
use aerosph_geometry::domain::Domain;
use aerosph_geometry::fill::{Fill, FillParams, SiteClass, fill_mesh};
use aerosph_geometry::frame::WindFrame;

use crate::estimate::EstimateError;

/// Sample points per axis of a box when testing it against the solid.
const SAMPLES: usize = 6;
/// The fill lattice has at most this many sites along the model's largest side.
const FILL_SITES_ALONG: f64 = 128.0;

/// What a box is tested against: the domain (wind frame) and the solid.
struct Solid<'a> {
    frame: WindFrame,
    domain: &'a Domain,
    fill: Option<Fill>,
}

impl Solid<'_> {
    fn in_domain(&self, p: [f64; 3]) -> bool {
        let w = self.frame.to_wind(p);
        let d = self.domain;
        (0..3).all(|a| w[a] >= d.min[a] && w[a] <= d.max[a])
    }

    fn solid(&self, p: [f64; 3]) -> bool {
        if p[2] < self.domain.ground_z {
            return true;
        }
        let Some(f) = &self.fill else {
            return false;
        };
        let l = &f.lattice;
        let mut ijk = [0usize; 3];
        for a in 0..3 {
            let t = ((p[a] - l.origin[a]) / l.spacing).round();
            if !(t >= 0.0 && t < l.dims[a] as f64) {
                return false;
            }
            ijk[a] = t as usize;
        }
        f.class_of(ijk[0], ijk[1], ijk[2]) != SiteClass::Outside
    }
}

/// A grid of points over the box, corners included.
fn samples(b: &BoxM) -> impl Iterator<Item = [f64; 3]> + '_ {
    let at =
        |a: usize, k: usize| b.min[a] + (b.max[a] - b.min[a]) * k as f64 / (SAMPLES - 1) as f64;
    (0..SAMPLES.pow(3)).map(move |n| {
        let (i, j, k) = (
            n % SAMPLES,
            (n / SAMPLES) % SAMPLES,
            n / (SAMPLES * SAMPLES),
        );
        [at(0, i), at(1, j), at(2, k)]
    })
}

fn invalid(field: String, message: &str) -> EstimateError {
    EstimateError::Invalid {
        field,
        message: message.to_string(),
    }
}

/// Checks the scenario's tracers against `domain` (as planned) and the
/// model `mesh` (model frame). CPU-heavy for a big model: off the async
/// threads, beside the plan.
pub fn check(s: &Scenario, mesh: &Mesh, domain: &Domain) -> Result<(), EstimateError> {
    let Some(t) = &s.tracers else {
        return Ok(());
    };
    let frame = WindFrame::from_direction(s.wind.direction_deg)
        .map_err(|e| invalid("wind.direction_deg".into(), &e.to_string()))?;
    let fill = mesh.bbox().and_then(|b| {
        let largest = (0..3).map(|a| b.size()[a]).fold(0.0, f64::max);
        let spacing = domain.spacing.max(largest / FILL_SITES_ALONG);
        fill_mesh(
            mesh,
            &FillParams {
                spacing,
                depth: Some(f64::MAX),
            },
        )
        .ok()
    });
    let solid = Solid {
        frame,
        domain,
        fill,
    };
    for (i, r) in t.releases.iter().enumerate() {
        let field = format!("tracers.releases[{i}].box_m");
        if !samples(&r.box_m).all(|p| solid.in_domain(p)) {
            return Err(invalid(field, "reaches outside the domain"));
        }
        if samples(&r.box_m).all(|p| solid.solid(p)) {
            return Err(invalid(
                field,
                "lies inside a solid (the model or the ground)",
            ));
        }
    }
    for (i, z) in t.zones.iter().enumerate() {
        let Some(b) = &z.box_m else { continue };
        if !samples(b).any(|p| solid.in_domain(p) && !solid.solid(p)) {
            return Err(invalid(
                format!("tracers.zones[{i}].box_m"),
                "contains no fluid (outside the domain or inside a solid)",
            ));
        }
    }
    Ok(())
}
