//! The kernel sources, embedded at build time. Each `.cu` file holds one
//! family of stages; `common.cuh` (constants, the smoothing kernel, the
//! parameter block) is prepended to each, since NVRTC runs with no include
//! path.

/// One kernel family's source file.
#[derive(Debug, Clone, Copy)]
pub struct KernelSource {
    /// Module name, e.g. `sp`.
    pub name: &'static str,
    /// File name under `worker/cuda/kernels/`.
    pub file: &'static str,
    pub text: &'static str,
}

pub const COMMON: &str = include_str!("../kernels/common.cuh");

impl KernelSource {
    /// The text NVRTC compiles: the common header, then the file, with
    /// `#line` markers so that errors name the right file and line.
    pub fn full_text(&self) -> String {
        format!(
            "#line 1 \"common.cuh\"\n{COMMON}\n#line 1 \"{}\"\n{}",
            self.file, self.text
        )
    }
}

macro_rules! family {
    ($name:literal) => {
        KernelSource {
            name: $name,
            file: concat!($name, ".cu"),
            text: include_str!(concat!("../kernels/", $name, ".cu")),
        }
    };
}

pub const BC: KernelSource = family!("bc");
pub const SP: KernelSource = family!("sp");
pub const DC: KernelSource = family!("dc");
pub const HFC: KernelSource = family!("hfc");
pub const US: KernelSource = family!("us");
pub const DIAG: KernelSource = family!("diag");

/// Every family, in stage order.
pub const ALL: &[KernelSource] = &[BC, SP, DC, HFC, US, DIAG];
