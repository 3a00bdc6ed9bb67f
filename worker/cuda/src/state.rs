//! The particle state on the device: one f32 array per scalar and per
//! vector component (coalesced loads, 4-byte reorder scratch), u8 kind and
//! flags, and the ids as u32 bits in an f32 array.
//!
//! Memory is the budget (≤ 120 B per particle), so arrays whose contents are
//! dead for part of a step share storage:
//! - `ax ay az drho du` (HFC's rates) are consumed by US of the same step;
//!   during BC and SP they hold the sort's scratch (dead-particle flags,
//!   cell, rank, order, gather buffer);
//! - a fixed particle's rates are zero by definition, so its `ax ay az`
//!   hold `wall_vel` and its `drho du fb` hold `wall_vel_visc` (written by
//!   DC, read by HFC);
//! - `p` is not stored: p = p₀(z) + p_pert (exact for every particle type);
//!   `sound` is stored because fixed particles with no gas in reach keep a
//!   sound speed that is not a function of their own u;
//! - `h` is not stored when every particle has the same one (no adaptive h).
//!
//! `upload`/`download` translate between this layout and
//! `aerosph_sph::state::State`.

use crate::device::Gpu;
use crate::error::CudaError;
use crate::params::StatePtrs;
use aerosph_sph::state::{FIXED, State};
use cudarc::driver::{CudaSlice, CudaStream, DevicePtr};
use std::sync::Arc;

pub struct DeviceState {
    pub n: usize,
    pub x: CudaSlice<f32>,
    pub y: CudaSlice<f32>,
    pub z: CudaSlice<f32>,
    pub vx: CudaSlice<f32>,
    pub vy: CudaSlice<f32>,
    pub vz: CudaSlice<f32>,
    pub hx: CudaSlice<f32>,
    pub hy: CudaSlice<f32>,
    pub hz: CudaSlice<f32>,
    pub rho: CudaSlice<f32>,
    pub rho_half: CudaSlice<f32>,
    pub u: CudaSlice<f32>,
    pub u_half: CudaSlice<f32>,
    pub mass: CudaSlice<f32>,
    /// None while every particle has `h_const`.
    pub h: Option<CudaSlice<f32>>,
    pub h_const: f32,
    pub kind: CudaSlice<u8>,
    pub flags: CudaSlice<u8>,
    /// u32 ids, stored as their bits.
    pub id: CudaSlice<f32>,
    pub alpha: CudaSlice<f32>,
    pub div_v: CudaSlice<f32>,
    pub shear: CudaSlice<f32>,
    pub vort: CudaSlice<f32>,
    pub p_pert: CudaSlice<f32>,
    pub rho_pert: CudaSlice<f32>,
    pub sound: CudaSlice<f32>,
    pub fb: CudaSlice<f32>,
    pub nu: CudaSlice<f32>,
    pub ax: CudaSlice<f32>,
    pub ay: CudaSlice<f32>,
    pub az: CudaSlice<f32>,
    pub drho: CudaSlice<f32>,
    pub du: CudaSlice<f32>,
}

fn split3(v: &[[f32; 3]]) -> [Vec<f32>; 3] {
    let mut out = [
        Vec::with_capacity(v.len()),
        Vec::with_capacity(v.len()),
        Vec::with_capacity(v.len()),
    ];
    for a in v {
        for c in 0..3 {
            out[c].push(a[c]);
        }
    }
    out
}

fn up<T: cudarc::driver::DeviceRepr>(
    s: &Arc<CudaStream>,
    v: &[T],
    what: &str,
) -> Result<CudaSlice<T>, CudaError> {
    s.clone_htod(v)
        .map_err(CudaError::driver(format!("upload {what}")))
}

fn down<T: cudarc::driver::DeviceRepr + Default + Clone>(
    s: &Arc<CudaStream>,
    d: &CudaSlice<T>,
    what: &str,
) -> Result<Vec<T>, CudaError> {
    s.clone_dtoh(d)
        .map_err(CudaError::driver(format!("download {what}")))
}

impl DeviceState {
    pub fn upload(gpu: &Gpu, st: &State) -> Result<Self, CudaError> {
        let s = &gpu.stream;
        let n = st.len();
        let [x, y, z] = split3(&st.pos);
        let [vx, vy, vz] = split3(&st.vel);
        let [hx, hy, hz] = split3(&st.vel_half);
        let h_first = st.h.first().copied().unwrap_or(0.0);
        let uniform_h = st.h.iter().all(|&h| h.to_bits() == h_first.to_bits());
        // Fixed particles: rate slots carry the wall velocities.
        let mut ax = vec![0.0f32; n];
        let mut ay = vec![0.0f32; n];
        let mut az = vec![0.0f32; n];
        let mut drho = st.drho.clone();
        let mut du = st.du.clone();
        let mut fb = vec![1.0f32; n];
        for i in 0..n {
            if st.kind[i] == FIXED {
                [ax[i], ay[i], az[i]] = st.wall_vel[i];
                [drho[i], du[i], fb[i]] = st.wall_vel_visc[i];
            } else {
                [ax[i], ay[i], az[i]] = st.acc[i];
            }
        }
        let ids: Vec<f32> = st.id.iter().map(|&i| f32::from_bits(i)).collect();
        Ok(DeviceState {
            n,
            x: up(s, &x, "x")?,
            y: up(s, &y, "y")?,
            z: up(s, &z, "z")?,
            vx: up(s, &vx, "vx")?,
            vy: up(s, &vy, "vy")?,
            vz: up(s, &vz, "vz")?,
            hx: up(s, &hx, "vel_half.x")?,
            hy: up(s, &hy, "vel_half.y")?,
            hz: up(s, &hz, "vel_half.z")?,
            rho: up(s, &st.rho, "rho")?,
            rho_half: up(s, &st.rho_half, "rho_half")?,
            u: up(s, &st.u, "u")?,
            u_half: up(s, &st.u_half, "u_half")?,
            mass: up(s, &st.mass, "mass")?,
            h: if uniform_h {
                None
            } else {
                Some(up(s, &st.h, "h")?)
            },
            h_const: if uniform_h { h_first } else { 0.0 },
            kind: up(s, &st.kind, "kind")?,
            flags: up(s, &st.flags, "flags")?,
            id: up(s, &ids, "id")?,
            alpha: up(s, &st.alpha, "alpha")?,
            div_v: up(s, &st.div_v, "div_v")?,
            shear: up(s, &st.shear_rate, "shear_rate")?,
            vort: up(s, &st.vorticity, "vorticity")?,
            p_pert: up(s, &st.p_pert, "p_pert")?,
            rho_pert: up(s, &st.rho_pert, "rho_pert")?,
            sound: up(s, &st.sound, "sound")?,
            fb: up(s, &fb, "balsara")?,
            nu: up(s, &vec![0.0f32; n], "nu")?,
            ax: up(s, &ax, "acc.x")?,
            ay: up(s, &ay, "acc.y")?,
            az: up(s, &az, "acc.z")?,
            drho: up(s, &drho, "drho")?,
            du: up(s, &du, "du")?,
        })
    }

    /// Gives every particle its own h (when an insert or adaptive h breaks
    /// uniformity).
    pub fn materialise_h(&mut self, gpu: &Gpu) -> Result<(), CudaError> {
        if self.h.is_none() {
            let v = vec![self.h_const; self.n];
            self.h = Some(up(&gpu.stream, &v, "h")?);
            self.h_const = 0.0;
        }
        Ok(())
    }

    /// Device bytes held by the state arrays.
    pub fn bytes(&self) -> usize {
        let f = |s: &CudaSlice<f32>| s.num_bytes();
        [
            &self.x,
            &self.y,
            &self.z,
            &self.vx,
            &self.vy,
            &self.vz,
            &self.hx,
            &self.hy,
            &self.hz,
            &self.rho,
            &self.rho_half,
            &self.u,
            &self.u_half,
            &self.mass,
            &self.id,
            &self.alpha,
            &self.div_v,
            &self.shear,
            &self.vort,
            &self.p_pert,
            &self.rho_pert,
            &self.sound,
            &self.fb,
            &self.nu,
            &self.ax,
            &self.ay,
            &self.az,
            &self.drho,
            &self.du,
        ]
        .iter()
        .map(|s| f(s))
        .sum::<usize>()
            + self.h.as_ref().map_or(0, |h| h.num_bytes())
            + self.kind.num_bytes()
            + self.flags.num_bytes()
    }

    pub fn ptrs(&self, stream: &Arc<CudaStream>) -> StatePtrs {
        let p = |s: &CudaSlice<f32>| s.device_ptr(stream).0;
        StatePtrs {
            x: p(&self.x),
            y: p(&self.y),
            z: p(&self.z),
            vx: p(&self.vx),
            vy: p(&self.vy),
            vz: p(&self.vz),
            hx: p(&self.hx),
            hy: p(&self.hy),
            hz: p(&self.hz),
            rho: p(&self.rho),
            rho_half: p(&self.rho_half),
            u: p(&self.u),
            u_half: p(&self.u_half),
            mass: p(&self.mass),
            h: self.h.as_ref().map_or(0, p),
            kind: self.kind.device_ptr(stream).0,
            flags: self.flags.device_ptr(stream).0,
            id: p(&self.id),
            alpha: p(&self.alpha),
            div_v: p(&self.div_v),
            shear: p(&self.shear),
            vort: p(&self.vort),
            p_pert: p(&self.p_pert),
            rho_pert: p(&self.rho_pert),
            sound: p(&self.sound),
            fb: p(&self.fb),
            nu: p(&self.nu),
            ax: p(&self.ax),
            ay: p(&self.ay),
            az: p(&self.az),
            drho: p(&self.drho),
            du: p(&self.du),
        }
    }

    /// Copies the device state into `st` (resized to n), translating the
    /// shared storage back: fixed particles get zero rates and their wall
    /// velocities, p = p₀(z) + p_pert.
    pub fn download(
        &self,
        gpu: &Gpu,
        st: &mut State,
        reference: impl Fn(f32) -> f64,
    ) -> Result<(), CudaError> {
        let s = &gpu.stream;
        let n = self.n;
        let x = down(s, &self.x, "x")?;
        let y = down(s, &self.y, "y")?;
        let z = down(s, &self.z, "z")?;
        let join = |a: Vec<f32>, b: Vec<f32>, c: Vec<f32>| -> Vec<[f32; 3]> {
            (0..n).map(|i| [a[i], b[i], c[i]]).collect()
        };
        st.pos = join(x, y, z);
        st.vel = join(
            down(s, &self.vx, "vx")?,
            down(s, &self.vy, "vy")?,
            down(s, &self.vz, "vz")?,
        );
        st.vel_half = join(
            down(s, &self.hx, "vel_half.x")?,
            down(s, &self.hy, "vel_half.y")?,
            down(s, &self.hz, "vel_half.z")?,
        );
        st.rho = down(s, &self.rho, "rho")?;
        st.rho_half = down(s, &self.rho_half, "rho_half")?;
        st.u = down(s, &self.u, "u")?;
        st.u_half = down(s, &self.u_half, "u_half")?;
        st.mass = down(s, &self.mass, "mass")?;
        st.h = match &self.h {
            Some(h) => down(s, h, "h")?,
            None => vec![self.h_const; n],
        };
        st.kind = down(s, &self.kind, "kind")?;
        st.flags = down(s, &self.flags, "flags")?;
        st.id = down(s, &self.id, "id")?
            .into_iter()
            .map(f32::to_bits)
            .collect();
        st.alpha = down(s, &self.alpha, "alpha")?;
        st.div_v = down(s, &self.div_v, "div_v")?;
        st.shear_rate = down(s, &self.shear, "shear_rate")?;
        st.vorticity = down(s, &self.vort, "vorticity")?;
        st.p_pert = down(s, &self.p_pert, "p_pert")?;
        st.rho_pert = down(s, &self.rho_pert, "rho_pert")?;
        st.sound = down(s, &self.sound, "sound")?;
        st.p = (0..n)
            .map(|i| (reference(st.pos[i][2]) + st.p_pert[i] as f64) as f32)
            .collect();
        let ax = down(s, &self.ax, "acc.x")?;
        let ay = down(s, &self.ay, "acc.y")?;
        let az = down(s, &self.az, "acc.z")?;
        let drho = down(s, &self.drho, "drho")?;
        let du = down(s, &self.du, "du")?;
        let fb = down(s, &self.fb, "balsara")?;
        st.acc = vec![[0.0; 3]; n];
        st.drho = vec![0.0; n];
        st.du = vec![0.0; n];
        st.wall_vel = st.vel.clone();
        st.wall_vel_visc = st.vel.clone();
        for i in 0..n {
            if st.kind[i] == FIXED {
                st.wall_vel[i] = [ax[i], ay[i], az[i]];
                st.wall_vel_visc[i] = [drho[i], du[i], fb[i]];
            } else {
                st.acc[i] = [ax[i], ay[i], az[i]];
                st.drho[i] = drho[i];
                st.du[i] = du[i];
            }
        }
        Ok(())
    }
}
