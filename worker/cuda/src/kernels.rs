//! The kernel sources, embedded at build time. Each `.cu` file holds one
//! family of stages and `#include`s the headers it needs: the shared ones
//! (`layout`, `params`, `math`, `grid`, `walk_lane`, `walk_rows`,
//! `reductions`) and one header per physics term under `physics/`. NVRTC
//! runs with no include path, so [`KernelSource::full_text`] inlines the
//! includes here (each header once, as its `#pragma once` asks); the host
//! tests' C++ compiler resolves the same includes from the files.

use crate::error::CompileError;

/// One kernel family's source file.
#[derive(Debug, Clone, Copy)]
pub struct KernelSource {
    /// Module name, e.g. `sp`.
    pub name: &'static str,
    /// File name under `worker/cuda/kernels/`.
    pub file: &'static str,
    pub text: &'static str,
}

macro_rules! header {
    ($path:literal) => {
        ($path, include_str!(concat!("../kernels/", $path)))
    };
}

/// Every header a kernel source may include, by its path under
/// `worker/cuda/kernels/`.
pub const HEADERS: &[(&str, &str)] = &[
    header!("layout.cuh"),
    header!("params.cuh"),
    header!("math.cuh"),
    header!("grid.cuh"),
    header!("walk_lane.cuh"),
    header!("walk_rows.cuh"),
    header!("reductions.cuh"),
    header!("physics/conductivity.cuh"),
    header!("physics/delta_sph.cuh"),
    header!("physics/eos.cuh"),
    header!("physics/inlet.cuh"),
    header!("physics/fan.cuh"),
    header!("physics/gravity.cuh"),
    header!("physics/pressure.cuh"),
    header!("physics/sps.cuh"),
    header!("physics/switch.cuh"),
    header!("physics/timestep.cuh"),
    header!("physics/velocity_gradient.cuh"),
    header!("physics/viscosity.cuh"),
    header!("physics/wall.cuh"),
    header!("physics/wendland.cuh"),
];

impl KernelSource {
    /// The text NVRTC compiles: the file with every `#include "…"` of a
    /// header replaced by the header's text (its own includes first, each
    /// header once), with `#line` markers so that errors name the right
    /// file and line.
    pub fn full_text(&self) -> Result<String, CompileError> {
        let mut out = String::new();
        let mut seen = Vec::new();
        inline_includes(self.file, self.text, &mut seen, &mut out)?;
        Ok(out)
    }
}

/// Appends `text` (the file `path`) to `out` with its includes inlined.
fn inline_includes(
    path: &str,
    text: &str,
    seen: &mut Vec<String>,
    out: &mut String,
) -> Result<(), CompileError> {
    out.push_str(&format!("#line 1 \"{path}\"\n"));
    for (k, line) in text.lines().enumerate() {
        let directive = line.trim_start();
        if directive.starts_with("#pragma once") {
            out.push('\n');
            continue;
        }
        let Some(name) = directive
            .strip_prefix("#include \"")
            .and_then(|r| r.split_once('"'))
            .map(|(name, _)| name)
        else {
            out.push_str(line);
            out.push('\n');
            continue;
        };
        let target = resolve(path, name);
        if !seen.contains(&target) {
            let (_, header) = HEADERS.iter().find(|(p, _)| *p == target).ok_or_else(|| {
                CompileError::MissingHeader {
                    file: path.to_string(),
                    header: target.clone(),
                }
            })?;
            seen.push(target.clone());
            inline_includes(&target, header, seen, out)?;
        }
        out.push_str(&format!("#line {} \"{path}\"\n", k + 2));
    }
    Ok(())
}

/// The path under `kernels/` that `#include "name"` in `from` names (as a
/// C compiler resolves it: relative to the including file's folder).
fn resolve(from: &str, name: &str) -> String {
    let mut parts: Vec<&str> = from.split('/').collect();
    parts.pop();
    for part in name.split('/') {
        match part {
            ".." => {
                parts.pop();
            }
            "." => {}
            p => parts.push(p),
        }
    }
    parts.join("/")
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
pub const STATS: KernelSource = family!("stats");
pub const DEVICES: KernelSource = family!("devices");
/// The passive tracers' sample and predict stages.
pub const TRACERS: KernelSource = family!("tracers");

/// Every family, in stage order.
pub const ALL: &[KernelSource] = &[BC, SP, DC, HFC, US, DIAG, STATS, DEVICES, TRACERS];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn includes_resolve_like_a_c_compiler() {
        assert_eq!(resolve("dc.cu", "physics/eos.cuh"), "physics/eos.cuh");
        assert_eq!(resolve("physics/wall.cuh", "eos.cuh"), "physics/eos.cuh");
        assert_eq!(resolve("physics/eos.cuh", "../params.cuh"), "params.cuh");
    }

    #[test]
    fn every_header_is_inlined_once_and_used() {
        let mut used = Vec::new();
        for src in ALL {
            let text = src
                .full_text()
                .unwrap_or_else(|e| panic!("{}: {e}", src.file));
            assert!(
                !text.lines().any(|l| l.trim_start().starts_with("#include")),
                "{}: an include left",
                src.file
            );
            for (path, _) in HEADERS {
                let n = text.matches(&format!("#line 1 \"{path}\"\n")).count();
                assert!(n <= 1, "{}: {path} inlined {n} times", src.file);
                if n == 1 && !used.contains(path) {
                    used.push(*path);
                }
            }
        }
        assert_eq!(used.len(), HEADERS.len(), "a header no family includes");
    }

    #[test]
    fn an_unknown_include_is_an_error() {
        let src = KernelSource {
            name: "t",
            file: "t.cu",
            text: "#include \"nowhere.cuh\"\n",
        };
        assert!(matches!(
            src.full_text(),
            Err(CompileError::MissingHeader { header, .. }) if header == "nowhere.cuh"
        ));
    }
}
