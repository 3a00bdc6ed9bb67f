//! The device layout of a CPU state as CudaBackend's upload makes it,
//! written for a host program of `tests/host/` (the arrays, and `struct
//! P` as byte offsets into them). Shared by host_parity.rs and
//! host_tracers.rs through `#[path]`, outside `support` so the other host
//! tests need not compile it.

use aerosph_cuda::state::{Packed, buffers_of, pack, state_ptrs};
use aerosph_sph::config::SimConfig;
use aerosph_sph::state::State;
use cudarc::driver::DeviceRepr;

/// The bytes of a by-value kernel argument.
pub fn raw<T: DeviceRepr>(v: &T) -> &[u8] {
    // SAFETY: the params.rs structs are repr(C) plain data without padding
    // (their sizes are checked against the C structs by
    // nvrtc_compile::struct_layouts_match_nvrtc and by stages.cpp).
    unsafe { std::slice::from_raw_parts((v as *const T).cast::<u8>(), std::mem::size_of::<T>()) }
}

pub fn push_f32(out: &mut Vec<u8>, v: &[f32]) {
    out.extend(v.iter().flat_map(|x| x.to_le_bytes()));
}

/// The device layout of `input` as CudaBackend's upload makes it (h
/// materialised under adaptive h), with where each array starts.
pub struct Layout {
    pub packed: Packed,
    pub h_at: Option<usize>,
    pub kind_at: usize,
    pub flags_at: usize,
    pub bytes: usize,
}

pub fn layout(input: &State, config: &SimConfig) -> (Layout, Vec<u8>) {
    let n = input.len();
    let mut packed = pack(input);
    if config.physics.adapt_h && packed.h.is_none() {
        packed.h = Some(vec![packed.h_const; n]);
        packed.h_const = 0.0;
    }
    let mut arrays = Vec::new();
    let mut starts = Vec::new();
    for b in buffers_of(&packed.f, n) {
        starts.push(arrays.len() as u64);
        push_f32(&mut arrays, &b);
    }
    let h_at = packed.h.as_ref().map(|h| {
        let at = arrays.len();
        push_f32(&mut arrays, h);
        at
    });
    let kind_at = arrays.len();
    arrays.extend(&input.kind);
    let flags_at = arrays.len();
    arrays.extend(&input.flags);
    let bytes = arrays.len();
    let buffers = starts.try_into().expect("one start per buffer");
    let ptrs = state_ptrs(
        &buffers,
        h_at.unwrap_or(0) as u64,
        kind_at as u64,
        flags_at as u64,
    );
    let mut head = Vec::new();
    head.extend(raw(&ptrs));
    head.extend((bytes as u64).to_le_bytes());
    head.extend(arrays);
    let l = Layout {
        packed,
        h_at,
        kind_at,
        flags_at,
        bytes,
    };
    (l, head)
}
