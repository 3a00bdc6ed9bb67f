//! The particle state on the device: f32 fields (ids as u32 bits), u8
//! kind and flags. The fields a neighbour loop reads of a particle live
//! interleaved four to an array ([`GROUPS`]: one 16-byte load per group
//! instead of four scattered 4-byte ones, which is what bounded HFC);
//! the others have an array each ([`SINGLES`]).
//!
//! Memory is the budget (≤ 120 B per particle), so arrays whose contents are
//! dead for part of a step share storage:
//! - `rates` (ax ay az drho) and `du` (HFC's rates) are consumed by US of
//!   the same step; during BC and SP they hold the sort's scratch
//!   (dead-particle flags, cell, rank, order; `du` the 4-byte gather
//!   buffer, `rates` the 16-byte one: see sort.rs);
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
    /// Four of the groups of [`GROUPS`], 4 n floats each, interleaved by
    /// particle: (x, y, z, mass), (vx, vy, vz, rho), (p_pert, alpha,
    /// sound, u), (fb, nu, rho_pert, id); the fifth is `rates`.
    pub pos: CudaSlice<f32>,
    pub vel: CudaSlice<f32>,
    pub th: CudaSlice<f32>,
    pub aux: CudaSlice<f32>,
    pub hx: CudaSlice<f32>,
    pub hy: CudaSlice<f32>,
    pub hz: CudaSlice<f32>,
    pub rho_half: CudaSlice<f32>,
    pub u_half: CudaSlice<f32>,
    /// None while every particle has `h_const`.
    pub h: Option<CudaSlice<f32>>,
    pub h_const: f32,
    pub kind: CudaSlice<u8>,
    pub flags: CudaSlice<u8>,
    pub div_v: CudaSlice<f32>,
    pub shear: CudaSlice<f32>,
    pub vort: CudaSlice<f32>,
    /// (ax, ay, az, drho) interleaved, 4 n floats: HFC's rates, a fixed
    /// particle's wall velocities, and during SP the sort's scratch.
    pub rates: CudaSlice<f32>,
    pub du: CudaSlice<f32>,
}

/// How many f32 arrays every device state holds (h, when stored, is extra).
pub const NF: usize = 29;

/// Index of each always-present f32 array in [`DeviceState::f32_arrays`],
/// [`pack`] and [`HostArrays::f`]. `du` comes first: it is the first array
/// BC writes, so an asynchronous download copies it first and BC's first
/// kernels only wait for that one copy (see `download.rs`).
pub mod slot {
    pub const DU: usize = 0;
    pub const X: usize = 1;
    pub const Y: usize = 2;
    pub const Z: usize = 3;
    pub const VX: usize = 4;
    pub const VY: usize = 5;
    pub const VZ: usize = 6;
    pub const HX: usize = 7;
    pub const HY: usize = 8;
    pub const HZ: usize = 9;
    pub const RHO: usize = 10;
    pub const RHO_HALF: usize = 11;
    pub const U: usize = 12;
    pub const U_HALF: usize = 13;
    pub const MASS: usize = 14;
    pub const ID: usize = 15;
    pub const ALPHA: usize = 16;
    pub const DIV_V: usize = 17;
    pub const SHEAR: usize = 18;
    pub const VORT: usize = 19;
    pub const P_PERT: usize = 20;
    pub const RHO_PERT: usize = 21;
    pub const SOUND: usize = 22;
    pub const FB: usize = 23;
    pub const NU: usize = 24;
    pub const AX: usize = 25;
    pub const AY: usize = 26;
    pub const AZ: usize = 27;
    pub const DRHO: usize = 28;
}

/// Names of the arrays in slot order (for error messages).
pub const F32_NAMES: [&str; NF] = [
    "du",
    "x",
    "y",
    "z",
    "vx",
    "vy",
    "vz",
    "vel_half.x",
    "vel_half.y",
    "vel_half.z",
    "rho",
    "rho_half",
    "u",
    "u_half",
    "mass",
    "id",
    "alpha",
    "div_v",
    "shear_rate",
    "vorticity",
    "p_pert",
    "rho_pert",
    "sound",
    "balsara",
    "nu",
    "acc.x",
    "acc.y",
    "acc.z",
    "drho",
];

/// Fields stored interleaved four to a device array, in the order of the
/// components (kernels/layout.cuh `P`, `Col4`, `ld4`): what HFC and DC
/// read of a neighbour together (the rates: a wall's velocities).
pub const GROUPS: [[usize; 4]; 5] = [
    [slot::X, slot::Y, slot::Z, slot::MASS],
    [slot::VX, slot::VY, slot::VZ, slot::RHO],
    [slot::P_PERT, slot::ALPHA, slot::SOUND, slot::U],
    [slot::FB, slot::NU, slot::RHO_PERT, slot::ID],
    [slot::AX, slot::AY, slot::AZ, slot::DRHO],
];

/// Fields with a device array of their own, `du` first (see [`slot`]).
pub const SINGLES: [usize; 9] = [
    slot::DU,
    slot::HX,
    slot::HY,
    slot::HZ,
    slot::RHO_HALF,
    slot::U_HALF,
    slot::DIV_V,
    slot::SHEAR,
    slot::VORT,
];

/// Device arrays of f32: the singles, then the groups. Laid end to end in
/// this order they are the host staging of a download ([`staged`]).
pub const N_BUFFERS: usize = SINGLES.len() + GROUPS.len();

/// Which device array holds slot `k`, in staging order ([`N_BUFFERS`]),
/// and its component there (0 for a single).
pub fn buffer_of(k: usize) -> (usize, usize) {
    if let Some(b) = SINGLES.iter().position(|&s| s == k) {
        return (b, 0);
    }
    for (g, group) in GROUPS.iter().enumerate() {
        if let Some(c) = group.iter().position(|&s| s == k) {
            return (SINGLES.len() + g, c);
        }
    }
    unreachable!("slot {k} is in neither SINGLES nor GROUPS")
}

/// Where slot `k` lies in the buffers laid end to end for `n` particles:
/// (index of particle 0, stride).
pub fn slot_place(k: usize, n: usize) -> (usize, usize) {
    let (b, c) = buffer_of(k);
    match b.checked_sub(SINGLES.len()) {
        None => (b * n, 1),
        Some(g) => (SINGLES.len() * n + g * 4 * n + c, 4),
    }
}

/// `struct P` of a state whose arrays lie at these addresses: the f32
/// buffers in staging order ([`N_BUFFERS`]), h (0 when uniform), kind and
/// flags. A group's field is its buffer plus the component's 4 bytes (the
/// kernels step 16 bytes per particle).
pub fn state_ptrs(buffers: &[u64; N_BUFFERS], h: u64, kind: u64, flags: u64) -> StatePtrs {
    let at = |k: usize| {
        let (b, c) = buffer_of(k);
        buffers[b] + 4 * c as u64
    };
    StatePtrs {
        x: at(slot::X),
        y: at(slot::Y),
        z: at(slot::Z),
        vx: at(slot::VX),
        vy: at(slot::VY),
        vz: at(slot::VZ),
        hx: at(slot::HX),
        hy: at(slot::HY),
        hz: at(slot::HZ),
        rho: at(slot::RHO),
        rho_half: at(slot::RHO_HALF),
        u: at(slot::U),
        u_half: at(slot::U_HALF),
        mass: at(slot::MASS),
        h,
        kind,
        flags,
        id: at(slot::ID),
        alpha: at(slot::ALPHA),
        div_v: at(slot::DIV_V),
        shear: at(slot::SHEAR),
        vort: at(slot::VORT),
        p_pert: at(slot::P_PERT),
        rho_pert: at(slot::RHO_PERT),
        sound: at(slot::SOUND),
        fb: at(slot::FB),
        nu: at(slot::NU),
        ax: at(slot::AX),
        ay: at(slot::AY),
        az: at(slot::AZ),
        drho: at(slot::DRHO),
        du: at(slot::DU),
    }
}

/// One field of a host copy: every `stride`-th value from `start`.
#[derive(Debug, Clone, Copy)]
pub struct Col<'a> {
    data: &'a [f32],
    start: usize,
    stride: usize,
    len: usize,
}

impl<'a> Col<'a> {
    pub fn contiguous(data: &'a [f32]) -> Self {
        Col {
            data,
            start: 0,
            stride: 1,
            len: data.len(),
        }
    }

    /// `len` values from `start` with `stride`; None if `data` is too short.
    pub fn strided(data: &'a [f32], start: usize, stride: usize, len: usize) -> Option<Self> {
        let last = if len == 0 {
            0
        } else {
            start + (len - 1) * stride + 1
        };
        (last <= data.len()).then_some(Col {
            data,
            start,
            stride,
            len,
        })
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The first `len` values (tests: a short download).
    pub fn truncated(self, len: usize) -> Self {
        Col {
            len: len.min(self.len),
            ..self
        }
    }

    pub fn iter(&self) -> impl Iterator<Item = f32> + 'a {
        let data: &'a [f32] = self.data;
        data[self.start..]
            .iter()
            .step_by(self.stride)
            .take(self.len)
            .copied()
    }
}

impl std::ops::Index<usize> for Col<'_> {
    type Output = f32;
    fn index(&self, i: usize) -> &f32 {
        assert!(i < self.len, "index {i} of a field of {}", self.len);
        &self.data[self.start + i * self.stride]
    }
}

/// The fields of the buffers laid end to end (staging order) for `n`
/// particles; None if `floats` is too short.
pub fn staged(floats: &[f32], n: usize) -> Option<[Col<'_>; NF]> {
    if floats.len() < NF * n {
        return None;
    }
    let cols: Option<Vec<Col>> = (0..NF)
        .map(|k| {
            let (start, stride) = slot_place(k, n);
            Col::strided(floats, start, stride, n)
        })
        .collect();
    cols?.try_into().ok()
}

/// The host side of the device layout: what `upload` copies in.
#[derive(Debug, Clone, PartialEq)]
pub struct Packed {
    pub f: [Vec<f32>; NF],
    /// None when every particle has `h_const`.
    pub h: Option<Vec<f32>>,
    pub h_const: f32,
}

/// Translates a host state into the device layout: vectors split by
/// component, ids as f32 bits, and the rate slots of fixed particles
/// carrying their wall velocities.
pub fn pack(st: &State) -> Packed {
    let n = st.len();
    let mut f: [Vec<f32>; NF] = std::array::from_fn(|_| Vec::with_capacity(n));
    for i in 0..n {
        let fixed = st.kind[i] == FIXED;
        let [x, y, z] = st.pos[i];
        let [vx, vy, vz] = st.vel[i];
        let [hx, hy, hz] = st.vel_half[i];
        let ([ax, ay, az], [drho, du, fb]) = if fixed {
            (st.wall_vel[i], st.wall_vel_visc[i])
        } else {
            (st.acc[i], [st.drho[i], st.du[i], 1.0])
        };
        let row: [f32; NF] = {
            let mut r = [0.0f32; NF];
            r[slot::DU] = du;
            r[slot::X] = x;
            r[slot::Y] = y;
            r[slot::Z] = z;
            r[slot::VX] = vx;
            r[slot::VY] = vy;
            r[slot::VZ] = vz;
            r[slot::HX] = hx;
            r[slot::HY] = hy;
            r[slot::HZ] = hz;
            r[slot::RHO] = st.rho[i];
            r[slot::RHO_HALF] = st.rho_half[i];
            r[slot::U] = st.u[i];
            r[slot::U_HALF] = st.u_half[i];
            r[slot::MASS] = st.mass[i];
            r[slot::ID] = f32::from_bits(st.id[i]);
            r[slot::ALPHA] = st.alpha[i];
            r[slot::DIV_V] = st.div_v[i];
            r[slot::SHEAR] = st.shear_rate[i];
            r[slot::VORT] = st.vorticity[i];
            r[slot::P_PERT] = st.p_pert[i];
            r[slot::RHO_PERT] = st.rho_pert[i];
            r[slot::SOUND] = st.sound[i];
            r[slot::FB] = fb;
            r[slot::NU] = 0.0;
            r[slot::AX] = ax;
            r[slot::AY] = ay;
            r[slot::AZ] = az;
            r[slot::DRHO] = drho;
            r
        };
        for (a, v) in f.iter_mut().zip(row) {
            a.push(v);
        }
    }
    let h_first = st.h.first().copied().unwrap_or(0.0);
    let uniform_h = st.h.iter().all(|&h| h.to_bits() == h_first.to_bits());
    Packed {
        f,
        h: (!uniform_h).then(|| st.h.clone()),
        h_const: if uniform_h { h_first } else { 0.0 },
    }
}

/// h as the device holds it.
#[derive(Debug, Clone, Copy)]
pub enum HostH<'a> {
    PerParticle(&'a [f32]),
    Uniform(f32),
}

/// A host copy of every device array (from `clone_dtoh` or from the
/// page-locked staging of an asynchronous download), before translation.
#[derive(Debug, Clone, Copy)]
pub struct HostArrays<'a> {
    pub f: [Col<'a>; NF],
    pub h: HostH<'a>,
    pub kind: &'a [u8],
    pub flags: &'a [u8],
}

fn fill<T: Copy>(dst: &mut Vec<T>, src: impl Iterator<Item = T>) {
    dst.clear();
    dst.extend(src);
}

/// Translates the device layout back into `st` (resized to n, its
/// allocations reused): fixed particles get zero rates and their wall
/// velocities from the rate slots, the others the rates and
/// `wall_vel = wall_vel_visc = vel`; p = p₀(z) + p_pert. The fields are
/// filled in parallel, one task each: at millions of particles a snapshot's
/// unpack is a quarter of a second on one core, and the step loop waits
/// for it.
pub fn unpack(
    a: &HostArrays,
    st: &mut State,
    reference: impl Fn(f32) -> f64 + Sync,
) -> Result<(), CudaError> {
    let n = a.kind.len();
    let short =
        a.f.iter()
            .zip(F32_NAMES)
            .find(|(v, _)| v.len() != n)
            .map(|(_, name)| name)
            .or((a.flags.len() != n).then_some("flags"))
            .or(match a.h {
                HostH::PerParticle(h) if h.len() != n => Some("h"),
                _ => None,
            });
    if let Some(name) = short {
        return Err(CudaError::Invalid(format!(
            "downloaded array {name} does not hold {n} particles"
        )));
    }
    let f = &a.f;
    let kind = a.kind;
    let fixed = move |i: usize| kind[i] == FIXED;
    let v3 = move |i: usize, j: usize, k: usize| (0..n).map(move |p| [f[i][p], f[j][p], f[k][p]]);
    let copy = |dst: &mut Vec<f32>, k: usize| fill(dst, f[k].iter());
    // A fixed particle's rates are zero; its rate slots hold wall velocities.
    let rate = move |k: usize| (0..n).map(move |i| if fixed(i) { 0.0 } else { f[k][i] });
    // Any other particle's wall velocities are its velocity.
    let wall = move |i: usize, j: usize, k: usize| {
        (0..n).map(move |p| {
            let (a, b, c) = if fixed(p) {
                (i, j, k)
            } else {
                (slot::VX, slot::VY, slot::VZ)
            };
            [f[a][p], f[b][p], f[c][p]]
        })
    };
    let State {
        pos,
        vel,
        rho,
        u,
        p,
        mass,
        h,
        kind: st_kind,
        flags,
        id,
        vel_half,
        rho_half,
        u_half,
        alpha,
        acc,
        drho,
        du,
        div_v,
        shear_rate,
        vorticity,
        p_pert,
        rho_pert,
        sound,
        wall_vel,
        wall_vel_visc,
        ..
    } = st;
    let reference = &reference;
    rayon::scope(|s| {
        s.spawn(|_| fill(pos, v3(slot::X, slot::Y, slot::Z)));
        s.spawn(|_| fill(vel, v3(slot::VX, slot::VY, slot::VZ)));
        s.spawn(|_| fill(vel_half, v3(slot::HX, slot::HY, slot::HZ)));
        s.spawn(|_| copy(rho, slot::RHO));
        s.spawn(|_| copy(rho_half, slot::RHO_HALF));
        s.spawn(|_| copy(u, slot::U));
        s.spawn(|_| copy(u_half, slot::U_HALF));
        s.spawn(|_| copy(mass, slot::MASS));
        s.spawn(|_| match a.h {
            HostH::PerParticle(v) => fill(h, v.iter().copied()),
            HostH::Uniform(v) => fill(h, std::iter::repeat_n(v, n)),
        });
        s.spawn(|_| fill(st_kind, a.kind.iter().copied()));
        s.spawn(|_| fill(flags, a.flags.iter().copied()));
        s.spawn(|_| fill(id, f[slot::ID].iter().map(|v| v.to_bits())));
        s.spawn(|_| copy(alpha, slot::ALPHA));
        s.spawn(|_| copy(div_v, slot::DIV_V));
        s.spawn(|_| copy(shear_rate, slot::SHEAR));
        s.spawn(|_| copy(vorticity, slot::VORT));
        s.spawn(|_| copy(p_pert, slot::P_PERT));
        s.spawn(|_| copy(rho_pert, slot::RHO_PERT));
        s.spawn(|_| copy(sound, slot::SOUND));
        s.spawn(|_| {
            fill(
                p,
                (0..n).map(|i| (reference(f[slot::Z][i]) + f[slot::P_PERT][i] as f64) as f32),
            )
        });
        s.spawn(|_| {
            fill(
                acc,
                v3(slot::AX, slot::AY, slot::AZ)
                    .enumerate()
                    .map(|(i, r)| if fixed(i) { [0.0; 3] } else { r }),
            )
        });
        s.spawn(|_| fill(drho, rate(slot::DRHO)));
        s.spawn(|_| fill(du, rate(slot::DU)));
        s.spawn(|_| fill(wall_vel, wall(slot::AX, slot::AY, slot::AZ)));
        s.spawn(|_| fill(wall_vel_visc, wall(slot::DRHO, slot::DU, slot::FB)));
    });
    Ok(())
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

/// The device arrays' host contents from per-field arrays: the singles as
/// they are, the groups interleaved by particle.
pub fn buffers_of(f: &[Vec<f32>; NF], n: usize) -> [Vec<f32>; N_BUFFERS] {
    std::array::from_fn(|b| {
        if b < SINGLES.len() {
            f[SINGLES[b]].clone()
        } else {
            let group = &GROUPS[b - SINGLES.len()];
            (0..n)
                .flat_map(|i| group.iter().map(move |&k| f[k][i]))
                .collect()
        }
    })
}

impl DeviceState {
    pub fn upload(gpu: &Gpu, st: &State) -> Result<Self, CudaError> {
        let s = &gpu.stream;
        let n = st.len();
        let packed = pack(st);
        let names = buffer_names();
        let arrays: Vec<CudaSlice<f32>> = buffers_of(&packed.f, n)
            .iter()
            .zip(&names)
            .map(|(v, name)| up(s, v, name))
            .collect::<Result<_, _>>()?;
        let [
            du,
            hx,
            hy,
            hz,
            rho_half,
            u_half,
            div_v,
            shear,
            vort,
            pos,
            vel,
            th,
            aux,
            rates,
        ]: [CudaSlice<f32>; N_BUFFERS] = arrays
            .try_into()
            .map_err(|_| CudaError::Invalid("packed state has the wrong array count".into()))?;
        Ok(DeviceState {
            n,
            pos,
            vel,
            th,
            aux,
            hx,
            hy,
            hz,
            rho_half,
            u_half,
            h: match &packed.h {
                Some(h) => Some(up(s, h, "h")?),
                None => None,
            },
            h_const: packed.h_const,
            kind: up(s, &st.kind, "kind")?,
            flags: up(s, &st.flags, "flags")?,
            div_v,
            shear,
            vort,
            rates,
            du,
        })
    }

    /// The f32 device arrays in staging order ([`N_BUFFERS`]): the singles
    /// in [`SINGLES`] order, then the groups.
    pub fn buffers(&self) -> [&CudaSlice<f32>; N_BUFFERS] {
        [
            &self.du,
            &self.hx,
            &self.hy,
            &self.hz,
            &self.rho_half,
            &self.u_half,
            &self.div_v,
            &self.shear,
            &self.vort,
            &self.pos,
            &self.vel,
            &self.th,
            &self.aux,
            &self.rates,
        ]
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
        self.buffers().iter().map(|s| s.num_bytes()).sum::<usize>()
            + self.h.as_ref().map_or(0, |h| h.num_bytes())
            + self.kind.num_bytes()
            + self.flags.num_bytes()
    }

    pub fn ptrs(&self, stream: &Arc<CudaStream>) -> StatePtrs {
        let p = |s: &CudaSlice<f32>| s.device_ptr(stream).0;
        let buffers = self.buffers().map(p);
        // ld4 needs a group's base 16-byte aligned, as every device
        // allocation is.
        debug_assert!(
            buffers[SINGLES.len()..].iter().all(|b| b % 16 == 0),
            "group array not 16-byte aligned"
        );
        state_ptrs(
            &buffers,
            self.h.as_ref().map_or(0, p),
            self.kind.device_ptr(stream).0,
            self.flags.device_ptr(stream).0,
        )
    }

    /// Copies the device state into `st` (see [`unpack`]), synchronously.
    pub fn download(
        &self,
        gpu: &Gpu,
        st: &mut State,
        reference: impl Fn(f32) -> f64 + Sync,
    ) -> Result<(), CudaError> {
        let s = &gpu.stream;
        let n = self.n;
        // Each array straight into its place in one staging vector.
        let mut floats = vec![0.0f32; NF * n];
        let mut at = 0;
        for (d, name) in self.buffers().iter().zip(buffer_names()) {
            let len = d.len();
            s.memcpy_dtoh(*d, &mut floats[at..at + len])
                .map_err(CudaError::driver(format!("download {name}")))?;
            at += len;
        }
        s.synchronize()
            .map_err(CudaError::driver("wait for the state download"))?;
        let h = match &self.h {
            Some(h) => Some(down(s, h, "h")?),
            None => None,
        };
        let kind = down(s, &self.kind, "kind")?;
        let flags = down(s, &self.flags, "flags")?;
        let f = staged(&floats, n).ok_or_else(|| {
            CudaError::Invalid(format!(
                "downloaded {} floats, {n} particles need {}",
                floats.len(),
                NF * n
            ))
        })?;
        let arrays = HostArrays {
            f,
            h: match &h {
                Some(h) => HostH::PerParticle(h),
                None => HostH::Uniform(self.h_const),
            },
            kind: &kind,
            flags: &flags,
        };
        unpack(&arrays, st, reference)
    }
}

/// Names of the device arrays in staging order (for error messages).
pub fn buffer_names() -> [String; N_BUFFERS] {
    std::array::from_fn(|b| {
        if b < SINGLES.len() {
            F32_NAMES[SINGLES[b]].to_string()
        } else {
            let g = GROUPS[b - SINGLES.len()].map(|k| F32_NAMES[k]);
            format!("({})", g.join(", "))
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use aerosph_sph::state::{ParticleInit, ParticleType};

    /// A distinct, exactly representable value per (field, particle).
    fn v(field: u32, i: usize) -> f32 {
        field as f32 * 1000.0 + i as f32 * 0.25 + 0.125
    }

    fn reference(z: f32) -> f64 {
        101_325.0 - 11.7 * z as f64
    }

    /// Every type, every field distinct, and the translation's invariants
    /// held (fixed: zero rates; others: wall velocities equal to vel).
    fn sample_state(n: usize, uniform_h: bool) -> State {
        let mut st = State::new();
        for i in 0..n {
            let kind = ParticleType::ALL[i % 5];
            st.push(ParticleInit {
                pos: [v(1, i), v(2, i), v(3, i)],
                vel: [v(4, i), v(5, i), v(6, i)],
                rho: v(7, i),
                u: v(8, i),
                mass: v(9, i),
                h: if uniform_h { 0.05 } else { v(10, i) },
                kind,
                flags: (i % 7) as u8,
            });
        }
        for i in 0..n {
            st.id[i] = 0x7fc0_0000 + i as u32 * 3; // NaN bit patterns survive
            st.vel_half[i] = [v(11, i), v(12, i), v(13, i)];
            st.rho_half[i] = v(14, i);
            st.u_half[i] = v(15, i);
            st.alpha[i] = v(16, i);
            st.div_v[i] = v(17, i);
            st.shear_rate[i] = v(18, i);
            st.vorticity[i] = v(19, i);
            st.p_pert[i] = v(20, i);
            st.rho_pert[i] = v(21, i);
            st.sound[i] = v(22, i);
            st.p[i] = (reference(st.pos[i][2]) + st.p_pert[i] as f64) as f32;
            if st.kind[i] == FIXED {
                st.acc[i] = [0.0; 3];
                st.drho[i] = 0.0;
                st.du[i] = 0.0;
                st.wall_vel[i] = [v(23, i), v(24, i), v(25, i)];
                st.wall_vel_visc[i] = [v(26, i), v(27, i), v(28, i)];
            } else {
                st.acc[i] = [v(29, i), v(30, i), v(31, i)];
                st.drho[i] = v(32, i);
                st.du[i] = v(33, i);
                st.wall_vel[i] = st.vel[i];
                st.wall_vel_visc[i] = st.vel[i];
            }
        }
        st
    }

    fn view<'a>(p: &'a Packed, st: &'a State) -> HostArrays<'a> {
        HostArrays {
            f: std::array::from_fn(|k| Col::contiguous(&p.f[k])),
            h: match &p.h {
                Some(h) => HostH::PerParticle(h),
                None => HostH::Uniform(p.h_const),
            },
            kind: &st.kind,
            flags: &st.flags,
        }
    }

    #[test]
    fn pack_then_unpack_gives_the_state_back_bit_for_bit() {
        for uniform in [true, false] {
            let st = sample_state(23, uniform);
            let p = pack(&st);
            assert_eq!(p.h.is_none(), uniform);
            // A dirty, wrongly sized target: unpack must overwrite it all.
            let mut out = sample_state(40, !uniform);
            out.p.iter_mut().for_each(|x| *x = f32::NAN);
            unpack(&view(&p, &st), &mut out, reference).expect("lengths agree");
            assert_eq!(out.len(), st.len());
            // NaN ids compare unequal as floats but are u32 here.
            assert_eq!(out, st, "uniform h: {uniform}");
        }
    }

    #[test]
    fn singles_and_groups_hold_every_field_once() {
        let mut seen = [0; NF];
        SINGLES
            .iter()
            .chain(GROUPS.iter().flatten())
            .for_each(|&k| seen[k] += 1);
        assert_eq!(seen, [1; NF]);
        assert_eq!(SINGLES[0], slot::DU, "du is copied first (download.rs)");
    }

    /// What upload and a download do to the layout, without a device:
    /// per-field arrays → device arrays (groups interleaved) → laid end to
    /// end as the staging → fields again.
    #[test]
    fn the_device_layout_round_trips_through_the_staging() {
        for uniform in [true, false] {
            let st = sample_state(19, uniform);
            let p = pack(&st);
            let staging: Vec<f32> = buffers_of(&p.f, st.len()).concat();
            assert_eq!(staging.len(), NF * st.len());
            // The group of x is interleaved: particle 1's x four floats on.
            let (x0, stride) = slot_place(slot::X, st.len());
            assert_eq!((staging[x0], stride), (st.pos[0][0], 4));
            assert_eq!(staging[x0 + 4], st.pos[1][0]);
            let f = staged(&staging, st.len()).expect("staging holds every field");
            for k in 0..NF {
                // Bits: ids are NaN patterns as floats.
                let bits =
                    |v: &mut dyn Iterator<Item = f32>| v.map(f32::to_bits).collect::<Vec<_>>();
                let want = bits(&mut p.f[k].iter().copied());
                assert_eq!(bits(&mut f[k].iter()), want, "{}", F32_NAMES[k]);
            }
            let a = HostArrays {
                f,
                h: match &p.h {
                    Some(h) => HostH::PerParticle(h),
                    None => HostH::Uniform(p.h_const),
                },
                kind: &st.kind,
                flags: &st.flags,
            };
            let mut out = State::new();
            unpack(&a, &mut out, reference).expect("lengths agree");
            assert_eq!(out, st);
            assert!(staged(&staging[..staging.len() - 1], st.len()).is_none());
        }
    }

    #[test]
    fn fixed_particles_carry_wall_velocities_in_the_rate_slots() {
        let st = sample_state(10, true);
        let p = pack(&st);
        for i in 0..10 {
            if st.kind[i] == FIXED {
                assert_eq!(p.f[slot::AX][i], st.wall_vel[i][0]);
                assert_eq!(p.f[slot::AZ][i], st.wall_vel[i][2]);
                assert_eq!(p.f[slot::DRHO][i], st.wall_vel_visc[i][0]);
                assert_eq!(p.f[slot::DU][i], st.wall_vel_visc[i][1]);
                assert_eq!(p.f[slot::FB][i], st.wall_vel_visc[i][2]);
            } else {
                assert_eq!(p.f[slot::AY][i], st.acc[i][1]);
                assert_eq!(p.f[slot::DU][i], st.du[i]);
                assert_eq!(p.f[slot::FB][i], 1.0);
            }
            assert_eq!(p.f[slot::NU][i], 0.0);
            assert_eq!(p.f[slot::ID][i].to_bits(), st.id[i]);
        }
    }

    #[test]
    fn one_different_h_stores_h_per_particle() {
        let mut st = sample_state(6, true);
        assert_eq!(pack(&st).h, None);
        assert_eq!(pack(&st).h_const, 0.05);
        st.h[4] = 0.06;
        let p = pack(&st);
        assert_eq!(p.h.as_deref(), Some(st.h.as_slice()));
        assert_eq!(p.h_const, 0.0);
    }

    #[test]
    fn unpack_refuses_arrays_of_another_length() {
        let st = sample_state(8, false);
        let p = pack(&st);
        let mut a = view(&p, &st);
        a.f[slot::SOUND] = a.f[slot::SOUND].truncated(7);
        let mut out = State::new();
        let e = unpack(&a, &mut out, reference).expect_err("short array");
        assert!(e.to_string().contains("sound"), "{e}");
    }
}
