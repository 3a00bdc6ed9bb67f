//! Run configuration: the physics switches, the time-step limits, the domain
//! (box, periodic axes) and the tunnel regions. Everything a backend needs
//! besides the particle state; validated once, with errors naming the field.

use serde::{Deserialize, Serialize};

use crate::air::{AIR_KINEMATIC_VISCOSITY, Atmosphere};
use crate::error::{SolverError, require_finite, require_non_negative, require_positive};

/// How density is obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum DensityMode {
    /// ρᵢ = Σⱼ mⱼ W(rᵢⱼ, hᵢⱼ) every step (DC). Exact mass conservation per
    /// particle set; used for shocks (Sod) where the lattice is re-made by
    /// the flow anyway.
    Summation,
    /// dρ/dt = Σⱼ mⱼ vᵢⱼ·∇W (HFC) with δ-SPH density diffusion of ρ − ρ₀(z).
    /// Keeps the hydrostatic lattice exactly in balance (δρ/ρ ~ 1e-7 rather
    /// than the ~1e-3 of summation on a disordered set), which low-Mach air
    /// needs: δρ/ρ = 1e-3 would already mean 140 Pa of pressure noise.
    Continuity,
}

/// Monaghan artificial viscosity with the Morris–Monaghan (1997) switch:
/// dα/dt = −(α − α_min)/τ + max(−∇·v, 0)(α_max − α), τ = h/(ℓ c).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ArtificialViscosity {
    pub alpha_min: f32,
    pub alpha_max: f32,
    /// β = beta_ratio · α (Monaghan's signal-velocity form uses 2).
    pub beta_ratio: f32,
    /// ℓ of the decay time τ = h/(ℓ c); 0.1–0.2 decays over 5–10 h/c.
    pub decay: f32,
    /// Multiply Π by the Balsara factor |∇·v|/(|∇·v| + |∇×v|) in shear.
    pub balsara: bool,
}

impl ArtificialViscosity {
    /// Off: for the laminar tests where only physical viscosity may act.
    pub fn off() -> ArtificialViscosity {
        ArtificialViscosity {
            alpha_min: 0.0,
            alpha_max: 0.0,
            beta_ratio: 2.0,
            decay: 0.2,
            balsara: false,
        }
    }

    /// Shock-capturing settings.
    pub fn shocks() -> ArtificialViscosity {
        ArtificialViscosity {
            alpha_min: 0.1,
            alpha_max: 1.5,
            beta_ratio: 2.0,
            decay: 0.2,
            balsara: false,
        }
    }

    /// Smooth low-Mach flow: the switch keeps α near α_min except where
    /// the flow compresses.
    pub fn low_mach() -> ArtificialViscosity {
        ArtificialViscosity {
            alpha_min: 0.02,
            alpha_max: 1.0,
            beta_ratio: 2.0,
            decay: 0.2,
            balsara: true,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Physics {
    /// Gravity magnitude along −z, m/s² (0 = off).
    pub gravity_m_s2: f32,
    /// Hydrostatic reference p₀(z), ρ₀(z): pressure gradients act on p − p₀
    /// and gravity on ρ − ρ₀ (buoyancy). None: p₀ = ρ₀ = 0 (plain SPH).
    pub reference: Option<Atmosphere>,
    /// Without a reference atmosphere: a constant p₀ the momentum equation
    /// subtracts (the zeroth-order SPH gradient error scales with the
    /// pressure it acts on; on a sheared lattice a full background pressure
    /// locks layers together). 0 for shocks.
    pub background_pressure_pa: f32,
    pub density: DensityMode,
    /// δ of the δ-SPH density diffusion (continuity mode; 0 = off).
    pub delta_sph: f32,
    pub viscosity: ArtificialViscosity,
    /// α_u of Price (2008) artificial conductivity (0 = off).
    pub conductivity: f32,
    /// Laminar kinematic viscosity ν, m²/s (Morris et al. 1997 form; 0 = off).
    pub kinematic_viscosity_m2_s: f32,
    /// Smagorinsky constant C_s of the SPS closure (0 = off); ν_t = (C_s Δ)² |S|.
    pub smagorinsky: f32,
    /// Δ of the closure, m (the particle spacing).
    pub filter_width_m: f32,
    /// h = h_factor · (m/ρ)^(1/3) for moving particles.
    pub h_factor: f32,
    /// Re-evaluate h from density every step (needed when density varies a
    /// lot, as in Sod); otherwise h stays as initialised.
    pub adapt_h: bool,
}

/// δ of the δ-SPH density diffusion where it is on (Antuono et al. 2010
/// recommend 0.1).
const DELTA_SPH: f32 = 0.1;

/// The presets the cases and the tunnel start from; a case changes a field
/// with struct update syntax where it differs.
impl Physics {
    /// Low-Mach air in a hydrostatic atmosphere (the wind tunnel, the
    /// hydrostatic test): gravity and the reference of `atmosphere`,
    /// continuity density with δ-SPH, the low-Mach viscosity switch, air's
    /// laminar viscosity, no turbulence closure (Δ = the spacing), fixed h.
    pub fn low_mach_air(atmosphere: Atmosphere, spacing_m: f32, h_factor: f32) -> Physics {
        Physics {
            gravity_m_s2: atmosphere.gravity_m_s2 as f32,
            reference: Some(atmosphere),
            background_pressure_pa: 0.0,
            density: DensityMode::Continuity,
            delta_sph: DELTA_SPH,
            viscosity: ArtificialViscosity::low_mach(),
            conductivity: 0.0,
            kinematic_viscosity_m2_s: AIR_KINEMATIC_VISCOSITY as f32,
            smagorinsky: 0.0,
            filter_width_m: spacing_m,
            h_factor,
            adapt_h: false,
        }
    }

    /// A laminar, weakly compressible flow without gravity (Couette):
    /// continuity density with δ-SPH, no artificial viscosity, viscosity ν,
    /// a constant background pressure subtracted in the momentum equation.
    pub fn laminar(
        background_pressure_pa: f32,
        kinematic_viscosity_m2_s: f32,
        spacing_m: f32,
        h_factor: f32,
    ) -> Physics {
        Physics {
            gravity_m_s2: 0.0,
            reference: None,
            background_pressure_pa,
            density: DensityMode::Continuity,
            delta_sph: DELTA_SPH,
            viscosity: ArtificialViscosity::off(),
            conductivity: 0.0,
            kinematic_viscosity_m2_s,
            smagorinsky: 0.0,
            filter_width_m: spacing_m,
            h_factor,
            adapt_h: false,
        }
    }

    /// Compressible gas dynamics with shocks (Sod, the orifice): summation
    /// density, shock-capturing viscosity, Price conductivity (α_u = 1),
    /// adaptive h; no gravity, no background pressure, no viscosity.
    pub fn gas_dynamics(spacing_m: f32, h_factor: f32) -> Physics {
        Physics {
            gravity_m_s2: 0.0,
            reference: None,
            background_pressure_pa: 0.0,
            density: DensityMode::Summation,
            delta_sph: 0.0,
            viscosity: ArtificialViscosity::shocks(),
            conductivity: 1.0,
            kinematic_viscosity_m2_s: 0.0,
            smagorinsky: 0.0,
            filter_width_m: spacing_m,
            h_factor,
            adapt_h: true,
        }
    }

    pub fn validate(&self) -> Result<(), SolverError> {
        require_non_negative("gravity_m_s2", self.gravity_m_s2 as f64)?;
        if let Some(a) = &self.reference {
            a.validate()?;
            if (a.gravity_m_s2 - self.gravity_m_s2 as f64).abs() > 1e-6 {
                return Err(SolverError::invalid(
                    "reference.gravity_m_s2",
                    "the reference atmosphere must use the same gravity as the run",
                ));
            }
        }
        require_non_negative("background_pressure_pa", self.background_pressure_pa as f64)?;
        require_non_negative("delta_sph", self.delta_sph as f64)?;
        let v = &self.viscosity;
        require_non_negative("viscosity.alpha_min", v.alpha_min as f64)?;
        require_non_negative("viscosity.alpha_max", v.alpha_max as f64)?;
        if v.alpha_max < v.alpha_min {
            return Err(SolverError::invalid(
                "viscosity.alpha_max",
                "must be >= viscosity.alpha_min",
            ));
        }
        require_non_negative("viscosity.beta_ratio", v.beta_ratio as f64)?;
        require_positive("viscosity.decay", v.decay as f64)?;
        require_non_negative("conductivity", self.conductivity as f64)?;
        require_non_negative(
            "kinematic_viscosity_m2_s",
            self.kinematic_viscosity_m2_s as f64,
        )?;
        require_non_negative("smagorinsky", self.smagorinsky as f64)?;
        if self.smagorinsky > 0.0 {
            require_positive("filter_width_m", self.filter_width_m as f64)?;
        }
        require_positive("h_factor", self.h_factor as f64)?;
        if !(0.9..=2.5).contains(&self.h_factor) {
            return Err(SolverError::invalid(
                "h_factor",
                format!(
                    "{} is outside the usable range 0.9–2.5 spacings",
                    self.h_factor
                ),
            ));
        }
        Ok(())
    }
}

/// Limits of the adaptive global time step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TimeStepping {
    /// dt ≤ cfl · h/(c + |v|) (and the AV signal speed).
    pub cfl: f32,
    /// dt ≤ force · sqrt(h/|a|).
    pub force: f32,
    /// dt ≤ viscous · h²/ν.
    pub viscous: f32,
    pub dt_max_s: f64,
    /// A step below this is a collapse: the run stops with a diagnostic.
    pub dt_min_s: f64,
}

impl Default for TimeStepping {
    fn default() -> Self {
        TimeStepping {
            cfl: 0.25,
            force: 0.25,
            viscous: 0.125,
            dt_max_s: 1.0,
            dt_min_s: 1e-12,
        }
    }
}

impl TimeStepping {
    pub fn validate(&self) -> Result<(), SolverError> {
        require_positive("cfl", self.cfl as f64)?;
        if self.cfl > 0.5 {
            return Err(SolverError::invalid(
                "cfl",
                format!("{} > 0.5 is unstable", self.cfl),
            ));
        }
        require_positive("force", self.force as f64)?;
        require_positive("viscous", self.viscous as f64)?;
        require_positive("dt_max_s", self.dt_max_s)?;
        require_positive("dt_min_s", self.dt_min_s)?;
        if self.dt_min_s >= self.dt_max_s {
            return Err(SolverError::invalid("dt_min_s", "must be < dt_max_s"));
        }
        Ok(())
    }
}

/// The computational box. On periodic axes positions wrap; on the others a
/// gas or outflow particle that leaves the box becomes dead.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DomainBox {
    pub min: [f32; 3],
    pub max: [f32; 3],
    pub periodic: [bool; 3],
}

impl DomainBox {
    pub fn validate(&self) -> Result<(), SolverError> {
        for a in 0..3 {
            let axis = ["x", "y", "z"][a];
            require_finite(&format!("domain.min.{axis}"), self.min[a] as f64)?;
            require_finite(&format!("domain.max.{axis}"), self.max[a] as f64)?;
            if self.max[a] <= self.min[a] {
                return Err(SolverError::invalid(
                    format!("domain.max.{axis}"),
                    format!(
                        "must exceed domain.min.{axis} ({} <= {})",
                        self.max[a], self.min[a]
                    ),
                ));
            }
        }
        Ok(())
    }

    pub fn length(&self, axis: usize) -> f32 {
        self.max[axis] - self.min[axis]
    }
}

/// Type transitions along x of the tunnel (seed paper Fig. 3–4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TunnelRegions {
    /// Inflow particles become gas once x ≥ this.
    pub inflow_end_x: f32,
    /// Gas particles become outflow once x ≥ this (dead once they leave the box).
    pub outflow_start_x: f32,
    /// 1/τ of the inflow density's relaxation toward the reference, s⁻¹
    /// (`physics::inlet`; 0: none).
    #[serde(default)]
    pub inlet_relax_rate: f32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimConfig {
    pub physics: Physics,
    pub time: TimeStepping,
    pub domain: DomainBox,
    pub tunnel: Option<TunnelRegions>,
}

impl SimConfig {
    pub fn validate(&self) -> Result<(), SolverError> {
        self.physics.validate()?;
        self.time.validate()?;
        self.domain.validate()?;
        if let Some(t) = &self.tunnel {
            require_finite("tunnel.inflow_end_x", t.inflow_end_x as f64)?;
            require_finite("tunnel.outflow_start_x", t.outflow_start_x as f64)?;
            if t.outflow_start_x <= t.inflow_end_x {
                return Err(SolverError::invalid(
                    "tunnel.outflow_start_x",
                    "must lie downstream of tunnel.inflow_end_x",
                ));
            }
        }
        Ok(())
    }

    /// Reference pressure and density at height z (0 without a reference).
    #[inline]
    pub fn reference_at(&self, z: f32) -> (f32, f32) {
        match &self.physics.reference {
            Some(a) => (a.pressure(z as f64) as f32, a.density(z as f64) as f32),
            None => (self.physics.background_pressure_pa, 0.0),
        }
    }
}
