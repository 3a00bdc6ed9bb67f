//! The snapshot handed over by the solver: a plain structure of arrays.

use crate::error::FieldsError;

/// Particle type codes, as the solver's `ParticleType` (u8).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Kind {
    Gas = 0,
    Fixed = 1,
    Inflow = 2,
    Outflow = 3,
    Dead = 4,
}

impl Kind {
    /// Unknown codes count as dead: they take part in nothing.
    pub fn from_code(code: u8) -> Kind {
        match code {
            0 => Kind::Gas,
            1 => Kind::Fixed,
            2 => Kind::Inflow,
            3 => Kind::Outflow,
            _ => Kind::Dead,
        }
    }

    /// Particles that carry the flow (gas, inflow and outflow layers).
    pub fn is_fluid(self) -> bool {
        matches!(self, Kind::Gas | Kind::Inflow | Kind::Outflow)
    }
}

/// One snapshot, structure of arrays, SI units: positions in metres, velocity
/// in m/s, density in kg/m³, mass in kg, smoothing length `h` in metres (the
/// kernel's support radius is `2 h`), pressure perturbation `p - p0(z)` in Pa,
/// temperature in kelvin, `kind` as [`Kind`] codes.
#[derive(Debug, Clone, Default)]
pub struct Particles {
    pub x: Vec<f32>,
    pub y: Vec<f32>,
    pub z: Vec<f32>,
    pub vx: Vec<f32>,
    pub vy: Vec<f32>,
    pub vz: Vec<f32>,
    pub rho: Vec<f32>,
    pub mass: Vec<f32>,
    pub h: Vec<f32>,
    pub p_pert: Vec<f32>,
    pub temperature_k: Vec<f32>,
    pub kind: Vec<u8>,
}

impl Particles {
    pub fn with_capacity(n: usize) -> Self {
        Particles {
            x: Vec::with_capacity(n),
            y: Vec::with_capacity(n),
            z: Vec::with_capacity(n),
            vx: Vec::with_capacity(n),
            vy: Vec::with_capacity(n),
            vz: Vec::with_capacity(n),
            rho: Vec::with_capacity(n),
            mass: Vec::with_capacity(n),
            h: Vec::with_capacity(n),
            p_pert: Vec::with_capacity(n),
            temperature_k: Vec::with_capacity(n),
            kind: Vec::with_capacity(n),
        }
    }

    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Append one particle (used by tests and by converters that filter).
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        pos: [f32; 3],
        vel: [f32; 3],
        rho: f32,
        mass: f32,
        h: f32,
        p_pert: f32,
        temperature_k: f32,
        kind: Kind,
    ) {
        self.x.push(pos[0]);
        self.y.push(pos[1]);
        self.z.push(pos[2]);
        self.vx.push(vel[0]);
        self.vy.push(vel[1]);
        self.vz.push(vel[2]);
        self.rho.push(rho);
        self.mass.push(mass);
        self.h.push(h);
        self.p_pert.push(p_pert);
        self.temperature_k.push(temperature_k);
        self.kind.push(kind as u8);
    }

    pub fn kind_of(&self, i: usize) -> Kind {
        Kind::from_code(self.kind[i])
    }

    /// Every array must be as long as `x`; products index them blindly after this.
    pub fn validate(&self) -> Result<(), FieldsError> {
        let n = self.x.len();
        let lens: [(&'static str, usize); 11] = [
            ("y", self.y.len()),
            ("z", self.z.len()),
            ("vx", self.vx.len()),
            ("vy", self.vy.len()),
            ("vz", self.vz.len()),
            ("rho", self.rho.len()),
            ("mass", self.mass.len()),
            ("h", self.h.len()),
            ("p_pert", self.p_pert.len()),
            ("temperature_k", self.temperature_k.len()),
            ("kind", self.kind.len()),
        ];
        for (field, len) in lens {
            if len != n {
                return Err(FieldsError::LengthMismatch {
                    field,
                    len,
                    expected: n,
                });
            }
        }
        Ok(())
    }

    /// Bounding box of the live (non-dead) particles, `None` if there are none.
    pub fn live_bounds(&self) -> Option<([f64; 3], [f64; 3])> {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        let mut any = false;
        for i in 0..self.len() {
            if self.kind_of(i) == Kind::Dead {
                continue;
            }
            let p = [self.x[i] as f64, self.y[i] as f64, self.z[i] as f64];
            if !p.iter().all(|c| c.is_finite()) {
                continue;
            }
            any = true;
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        any.then_some((lo, hi))
    }
}
