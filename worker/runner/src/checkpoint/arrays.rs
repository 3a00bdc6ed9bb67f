//! The particle arrays of `aerosph_sph::State` as checkpoint sections: each
//! array's elements as raw little-endian bytes (f32, u32, u8, [f32; 3]),
//! named by field. Every field of the state is listed here, in both
//! directions; the round-trip test fails if one is missed.

use aerosph_sph::State;

use super::format::{CheckpointError, Parsed, Section};

#[cfg(target_endian = "big")]
compile_error!("checkpoints store the arrays' native bytes, which must be little-endian");

/// The raw bytes of every array, by name.
pub fn sections(s: &State) -> Vec<Section<'_>> {
    use bytemuck::cast_slice as b;
    vec![
        Section {
            name: "pos",
            bytes: b(&s.pos),
        },
        Section {
            name: "vel",
            bytes: b(&s.vel),
        },
        Section {
            name: "rho",
            bytes: b(&s.rho),
        },
        Section {
            name: "u",
            bytes: b(&s.u),
        },
        Section {
            name: "p",
            bytes: b(&s.p),
        },
        Section {
            name: "mass",
            bytes: b(&s.mass),
        },
        Section {
            name: "h",
            bytes: b(&s.h),
        },
        Section {
            name: "kind",
            bytes: &s.kind,
        },
        Section {
            name: "flags",
            bytes: &s.flags,
        },
        Section {
            name: "id",
            bytes: b(&s.id),
        },
        Section {
            name: "vel_half",
            bytes: b(&s.vel_half),
        },
        Section {
            name: "rho_half",
            bytes: b(&s.rho_half),
        },
        Section {
            name: "u_half",
            bytes: b(&s.u_half),
        },
        Section {
            name: "alpha",
            bytes: b(&s.alpha),
        },
        Section {
            name: "acc",
            bytes: b(&s.acc),
        },
        Section {
            name: "drho",
            bytes: b(&s.drho),
        },
        Section {
            name: "du",
            bytes: b(&s.du),
        },
        Section {
            name: "div_v",
            bytes: b(&s.div_v),
        },
        Section {
            name: "shear_rate",
            bytes: b(&s.shear_rate),
        },
        Section {
            name: "vorticity",
            bytes: b(&s.vorticity),
        },
        Section {
            name: "p_pert",
            bytes: b(&s.p_pert),
        },
        Section {
            name: "rho_pert",
            bytes: b(&s.rho_pert),
        },
        Section {
            name: "sound",
            bytes: b(&s.sound),
        },
        Section {
            name: "wall_vel",
            bytes: b(&s.wall_vel),
        },
        Section {
            name: "wall_vel_visc",
            bytes: b(&s.wall_vel_visc),
        },
    ]
}

/// One array from its section: at most `n` elements (the header's
/// particle count bounds the allocation; `State::validate` checks the rest).
fn array<T: bytemuck::Pod + bytemuck::Zeroable>(
    parsed: &Parsed<'_>,
    name: &str,
    n: usize,
) -> Result<Vec<T>, CheckpointError> {
    let section = parsed.section(name)?;
    let size = std::mem::size_of::<T>() as u64;
    let len = section.raw_len / size;
    if section.raw_len % size != 0 || len > n as u64 {
        return Err(CheckpointError::Mismatch(format!(
            "array {name} holds {} bytes, not up to {n} elements of {size} bytes",
            section.raw_len
        )));
    }
    let mut v = vec![T::zeroed(); len as usize];
    section.decompress_into(name, bytemuck::cast_slice_mut(&mut v))?;
    Ok(v)
}

/// The state of `n` particles from a parsed checkpoint.
pub fn state(p: &Parsed<'_>, n: usize) -> Result<State, CheckpointError> {
    Ok(State {
        pos: array(p, "pos", n)?,
        vel: array(p, "vel", n)?,
        rho: array(p, "rho", n)?,
        u: array(p, "u", n)?,
        p: array(p, "p", n)?,
        mass: array(p, "mass", n)?,
        h: array(p, "h", n)?,
        kind: array(p, "kind", n)?,
        flags: array(p, "flags", n)?,
        id: array(p, "id", n)?,
        vel_half: array(p, "vel_half", n)?,
        rho_half: array(p, "rho_half", n)?,
        u_half: array(p, "u_half", n)?,
        alpha: array(p, "alpha", n)?,
        acc: array(p, "acc", n)?,
        drho: array(p, "drho", n)?,
        du: array(p, "du", n)?,
        div_v: array(p, "div_v", n)?,
        shear_rate: array(p, "shear_rate", n)?,
        vorticity: array(p, "vorticity", n)?,
        p_pert: array(p, "p_pert", n)?,
        rho_pert: array(p, "rho_pert", n)?,
        sound: array(p, "sound", n)?,
        wall_vel: array(p, "wall_vel", n)?,
        wall_vel_visc: array(p, "wall_vel_visc", n)?,
    })
}
