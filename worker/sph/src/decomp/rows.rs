//! Row operations on a [`State`]: picking a subset of particles and joining
//! states, the host-side building blocks of halo copies, migration and
//! gathering. Every per-particle array of `State` is listed once, in
//! `for_each_field!`; a test checks `select` against `State::permute` (which
//! the state's owner keeps complete), so a new array in `State` cannot be
//! silently dropped here.

use crate::state::State;

macro_rules! for_each_field {
    ($m:ident, $($args:tt)*) => {
        $m!($($args)*, pos, vel, rho, u, p, mass, h, kind, flags, id, vel_half, rho_half,
            u_half, alpha, acc, drho, du, div_v, shear_rate, vorticity, p_pert, rho_pert,
            sound, wall_vel, wall_vel_visc)
    };
}

macro_rules! select_fields {
    ($src:expr, $idx:expr, $dst:ident, $($f:ident),*) => {
        $( $dst.$f = $idx.iter().map(|&k| $src.$f[k as usize]).collect(); )*
    };
}

macro_rules! append_fields {
    ($src:expr, $dst:ident, $($f:ident),*) => {
        $( $dst.$f.extend_from_slice(&$src.$f); )*
    };
}

macro_rules! append_one_fields {
    ($src:expr, $i:expr, $dst:ident, $($f:ident),*) => {
        $( $dst.$f.push($src.$f[$i]); )*
    };
}

/// The particles `idx` of `src`, in that order.
pub fn select(src: &State, idx: &[u32]) -> State {
    let mut out = State::default();
    for_each_field!(select_fields, src, idx, out);
    out
}

/// Appends all particles of `src` to `dst`.
pub fn append(dst: &mut State, src: &State) {
    for_each_field!(append_fields, src, dst);
}

/// Appends particle `i` of `src` to `dst`.
pub fn append_one(dst: &mut State, src: &State, i: usize) {
    for_each_field!(append_one_fields, src, i, dst);
}

/// Concatenates `parts` and orders the result by particle id.
pub fn gather_by_id<'a>(parts: impl IntoIterator<Item = &'a State>) -> State {
    let mut all = State::default();
    for p in parts {
        append(&mut all, p);
    }
    let mut order: Vec<u32> = (0..all.len() as u32).collect();
    order.sort_unstable_by_key(|&k| all.id[k as usize]);
    select(&all, &order)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state::{ParticleInit, ParticleType};

    /// A state whose every array holds distinct values.
    fn distinct(n: usize) -> State {
        let mut s = State::new();
        for i in 0..n {
            let f = i as f32;
            s.push(ParticleInit {
                pos: [f, f + 0.1, f + 0.2],
                vel: [f + 0.3, f + 0.4, f + 0.5],
                rho: 1.0 + f,
                u: 2.0 + f,
                mass: 3.0 + f,
                h: 4.0 + f,
                kind: ParticleType::ALL[i % 5],
                flags: (i % 2) as u8,
            });
        }
        macro_rules! bump_scalars {
            ($($f:ident),*) => { $( for (k, v) in s.$f.iter_mut().enumerate() { *v = 10.0 + k as f32; } )* };
        }
        macro_rules! bump_vectors {
            ($($f:ident),*) => { $( for (k, v) in s.$f.iter_mut().enumerate() { *v = [20.0 + k as f32, 0.5, -1.0]; } )* };
        }
        bump_scalars!(
            rho_half, u_half, alpha, drho, du, div_v, shear_rate, vorticity, p_pert, rho_pert,
            sound
        );
        bump_vectors!(vel_half, acc, wall_vel, wall_vel_visc);
        s
    }

    #[test]
    fn select_matches_permute_on_every_array() {
        let s = distinct(9);
        let idx = [7u32, 2, 2, 0, 8];
        let mut by_permute = s.clone();
        by_permute.permute(&idx);
        let picked = select(&s, &idx);
        assert_eq!(picked, by_permute);
        picked.validate().unwrap_or_else(|e| panic!("{e}"));
    }

    #[test]
    fn append_and_gather_restore_the_whole_state_in_id_order() {
        let s = distinct(11);
        let a = select(&s, &[10, 3, 5, 0]);
        let b = select(&s, &[9, 1, 2]);
        let mut c = State::default();
        for i in [8usize, 7, 6, 4] {
            append_one(&mut c, &s, i);
        }
        let whole = gather_by_id([&a, &b, &c]);
        assert_eq!(whole, s);
    }
}
