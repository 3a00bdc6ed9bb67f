//! NVRTC compilation of the kernel sources, with compiled PTX cached on
//! disk by a hash of everything that determines it (source, options,
//! NVRTC version). Works without a GPU or driver: only libnvrtc is needed,
//! which is what the CI compile check relies on.

use crate::kernels::{self, KernelSource};
use cudarc::nvrtc::{CompileOptions, sys as nvrtc_sys};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// A kernel family compiled to PTX.
#[derive(Debug, Clone)]
pub struct CompiledModule {
    pub name: &'static str,
    pub ptx: String,
    /// Whether it came from the on-disk cache.
    pub cached: bool,
}

#[derive(Debug, thiserror::Error)]
pub enum CompileError {
    #[error("NVRTC (libnvrtc.so.13) is not loadable")]
    NoNvrtc,
    #[error("NVRTC failed to compile {file} for {arch}:\n{log}")]
    Nvrtc {
        file: String,
        arch: String,
        log: String,
    },
}

/// True when libnvrtc can be opened.
pub fn nvrtc_present() -> bool {
    // SAFETY: only tries to dlopen the library by its known names.
    unsafe { nvrtc_sys::is_culib_present() }
}

/// NVRTC's (major, minor) version; part of the cache key.
pub fn nvrtc_version() -> Result<(i32, i32), CompileError> {
    if !nvrtc_present() {
        return Err(CompileError::NoNvrtc);
    }
    let (mut major, mut minor) = (0, 0);
    // SAFETY: writes two ints through valid pointers.
    let rc = unsafe { nvrtc_sys::nvrtcVersion(&mut major, &mut minor) };
    if rc != nvrtc_sys::nvrtcResult::NVRTC_SUCCESS {
        return Err(CompileError::NoNvrtc);
    }
    Ok((major, minor))
}

/// The options every kernel family is compiled with. IEEE division and
/// square root, no fast-math: the device must agree with the CPU backend
/// to float32 rounding, and the force kernel is memory/latency bound, so
/// approximate intrinsics would buy little.
fn options(arch: &str) -> Vec<String> {
    options_with(arch, &tuning_defines())
}

/// [`options`] with the given tuning macros instead of the environment's;
/// `$AEROSPH_CUDA_LINEINFO=1` adds line information (for a profiler's
/// source view; it changes no instruction).
fn options_with(arch: &str, defines: &[String]) -> Vec<String> {
    let mut opts = vec![
        format!("--gpu-architecture={arch}"),
        "--std=c++17".into(),
        "--fmad=true".into(),
        "--prec-div=true".into(),
        "--prec-sqrt=true".into(),
        "--ftz=false".into(),
        "--extra-device-vectorization".into(),
    ];
    if std::env::var("AEROSPH_CUDA_LINEINFO").is_ok_and(|v| v == "1") {
        opts.push("--generate-line-info".into());
    }
    opts.extend(defines.iter().map(|d| format!("-D{d}")));
    opts
}

/// Kernel tuning knobs from `$AEROSPH_CUDA_DEFINES`, e.g.
/// `HFC_BATCH=16 NBR_TRIM=0` (or `HFC_BATCH=16,NBR_TRIM=0`): macros the kernels read with a default
/// (`#ifndef`), so that a benchmark can compare variants in one GPU session
/// without rebuilding the binary. Only `NAME=integer` or `NAME` entries are
/// taken (anything else is ignored with a warning: it must not reach the
/// compiler's command line). They enter the PTX cache key like every option.
pub fn tuning_defines() -> Vec<String> {
    let Ok(v) = std::env::var("AEROSPH_CUDA_DEFINES") else {
        return Vec::new();
    };
    parse_defines(&v)
}

fn parse_defines(v: &str) -> Vec<String> {
    let mut out = Vec::new();
    // Commas separate too, so that one shell word can carry several.
    for d in v
        .split(|c: char| c.is_whitespace() || c == ',')
        .filter(|d| !d.is_empty())
    {
        let (name, value) = d.split_once('=').unwrap_or((d, ""));
        let name_ok = name.chars().next().is_some_and(|c| c.is_ascii_uppercase())
            && name
                .chars()
                .all(|c| c.is_ascii_uppercase() || c.is_ascii_digit() || c == '_');
        let value_ok = value.is_empty() || value.parse::<i64>().is_ok();
        if name_ok && value_ok {
            out.push(d.to_string());
        } else {
            tracing::warn!(
                entry = d,
                "AEROSPH_CUDA_DEFINES: ignored (want NAME or NAME=integer)"
            );
        }
    }
    out
}

/// Where compiled PTX is kept: `$AEROSPH_CUDA_CACHE`, else
/// `$XDG_CACHE_HOME/aerosph/ptx`, else `~/.cache/aerosph/ptx`, else the
/// system temp dir.
pub fn default_cache_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("AEROSPH_CUDA_CACHE") {
        return PathBuf::from(d);
    }
    if let Some(d) = std::env::var_os("XDG_CACHE_HOME") {
        return PathBuf::from(d).join("aerosph").join("ptx");
    }
    if let Some(home) = std::env::var_os("HOME") {
        return PathBuf::from(home)
            .join(".cache")
            .join("aerosph")
            .join("ptx");
    }
    std::env::temp_dir().join("aerosph-ptx")
}

fn cache_key(src: &KernelSource, arch: &str, version: (i32, i32)) -> String {
    let mut h = Sha256::new();
    h.update(format!("nvrtc {}.{}\n", version.0, version.1));
    for o in options(arch) {
        h.update(o.as_bytes());
        h.update(b"\n");
    }
    h.update(src.full_text().as_bytes());
    hex::encode(h.finalize())
}

/// Compiles one family for `arch` (e.g. `compute_90`), without the cache.
pub fn compile_uncached(src: &KernelSource, arch: &str) -> Result<String, CompileError> {
    compile_variant(src, arch, &tuning_defines())
}

/// [`compile_uncached`] with these tuning macros (`NAME` or `NAME=integer`,
/// as `$AEROSPH_CUDA_DEFINES` takes them) instead of the environment's.
pub fn compile_variant(
    src: &KernelSource,
    arch: &str,
    defines: &[String],
) -> Result<String, CompileError> {
    if !nvrtc_present() {
        return Err(CompileError::NoNvrtc);
    }
    let opts = CompileOptions {
        options: options_with(arch, defines),
        name: Some(src.file.to_string()),
        ..Default::default()
    };
    match cudarc::nvrtc::compile_ptx_with_opts(src.full_text(), opts) {
        Ok(ptx) => Ok(ptx.to_src()),
        Err(e) => {
            let log = match &e {
                cudarc::nvrtc::CompileError::CompileError { log, .. } => {
                    log.to_string_lossy().into_owned()
                }
                other => other.to_string(),
            };
            Err(CompileError::Nvrtc {
                file: src.file.to_string(),
                arch: arch.to_string(),
                log,
            })
        }
    }
}

/// Compiles one family, reading and filling the PTX cache in `cache_dir`.
/// A cache that cannot be written only costs a recompile next time.
pub fn compile_cached(
    src: &KernelSource,
    arch: &str,
    cache_dir: &Path,
) -> Result<CompiledModule, CompileError> {
    let version = nvrtc_version()?;
    let key = cache_key(src, arch, version);
    let path = cache_dir.join(format!("{}-{key}.ptx", src.name));
    if let Ok(ptx) = std::fs::read_to_string(&path) {
        if ptx.contains(".entry") {
            return Ok(CompiledModule {
                name: src.name,
                ptx,
                cached: true,
            });
        }
    }
    let ptx = compile_uncached(src, arch)?;
    if let Err(e) = write_atomically(&path, &ptx) {
        tracing::warn!(path = %path.display(), error = %e, "could not cache compiled PTX");
    }
    Ok(CompiledModule {
        name: src.name,
        ptx,
        cached: false,
    })
}

fn write_atomically(path: &Path, text: &str) -> std::io::Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let tmp = path.with_extension(format!("tmp{}", std::process::id()));
    std::fs::write(&tmp, text)?;
    std::fs::rename(&tmp, path)
}

/// Compiles every kernel family (used at backend start and by the CI check).
pub fn compile_all(
    arch: &str,
    cache_dir: Option<&Path>,
) -> Result<Vec<CompiledModule>, CompileError> {
    kernels::ALL
        .iter()
        .map(|src| match cache_dir {
            Some(dir) => compile_cached(src, arch, dir),
            None => compile_uncached(src, arch).map(|ptx| CompiledModule {
                name: src.name,
                ptx,
                cached: false,
            }),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::parse_defines;

    #[test]
    fn tuning_defines_take_only_names_and_integers() {
        assert_eq!(
            parse_defines(" HFC_BATCH=16  NBR_TRIM=0 FLAG "),
            ["HFC_BATCH=16", "NBR_TRIM=0", "FLAG"]
        );
        assert_eq!(
            parse_defines("HFC_LIST=96,HFC_FAST_MATH=1 NBR_TRIM=0,"),
            ["HFC_LIST=96", "HFC_FAST_MATH=1", "NBR_TRIM=0"]
        );
        // Shell or compiler syntax never reaches NVRTC.
        assert!(parse_defines("X=1;rm --use_fast_math lower=1 A=b A=1.5").is_empty());
    }
}
