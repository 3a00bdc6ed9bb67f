//! The checkpoint file, `checkpoints/latest.ckpt`: backend-neutral,
//! versioned, compressed and checksummed.
//!
//! ```text
//! "AEROCKPT"            8 bytes, magic
//! format version        u32 LE (FORMAT_VERSION)
//! header length H       u32 LE, then H bytes of JSON [`Header`]
//!                       (solver version, sim time, step, particles)
//! section count         u32 LE, then each section:
//!   name length u8, name (UTF-8), raw length u64 LE, frame count u32 LE,
//!   per frame: raw length u32 LE, compressed length u32 LE, zstd frame
//! CRC-32                u32 LE of every byte before it
//! "CKPTDONE"            8 bytes, end mark
//! ```
//!
//! Sections are the particle arrays of `aerosph_sph::State` (raw
//! little-endian element bytes, see `arrays`) and `run`, the JSON of the
//! run's cursor, bridge and products. Frames of at most [`FRAME_BYTES`] are
//! compressed in parallel; the header is readable without decompressing,
//! so the uploader can declare the sim time and step.

use std::io::{Read, Write};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

pub const MAGIC: &[u8; 8] = b"AEROCKPT";
pub const END: &[u8; 8] = b"CKPTDONE";
/// Bumped whenever the layout or a section's meaning changes.
pub const FORMAT_VERSION: u32 = 2;
/// Raw bytes per compressed frame: the unit of parallel (de)compression.
pub const FRAME_BYTES: usize = 4 << 20;
/// zstd level: level 1 keeps a 4 M particle checkpoint within its budget.
const LEVEL: i32 = 1;
/// Bounds on what a reader accepts before allocating.
const MAX_HEADER_BYTES: u32 = 1 << 20;
const MAX_SECTIONS: u32 = 256;
const MAX_SECTION_BYTES: u64 = 1 << 40;

/// What the file says about itself, readable without decompressing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// `solve::solver_version()` of the worker that wrote it.
    pub solver_version: String,
    pub sim_time_s: f64,
    pub step: u64,
    pub particles: u64,
    /// The backend that wrote it (informative: any backend resumes it).
    pub backend: String,
    pub job_id: String,
}

#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("not a checkpoint file (no AEROCKPT magic)")]
    BadMagic,
    #[error("checkpoint format version {found}; this worker reads version {FORMAT_VERSION}")]
    FormatVersion { found: u32 },
    #[error("checkpoint written by solver {found:?}; this worker runs {expected:?}")]
    SolverVersion { found: String, expected: String },
    #[error("checksum mismatch: the checkpoint is corrupt or truncated")]
    Checksum,
    #[error("the checkpoint is truncated ({0})")]
    Truncated(&'static str),
    #[error("malformed checkpoint: {0}")]
    Malformed(String),
    #[error("the checkpoint does not fit this job: {0}")]
    Mismatch(String),
    #[error("{what}: {source}")]
    Io {
        what: String,
        #[source]
        source: std::io::Error,
    },
    #[error("checkpoint JSON: {0}")]
    Json(#[from] serde_json::Error),
}

impl CheckpointError {
    pub fn io(what: impl Into<String>, source: std::io::Error) -> Self {
        CheckpointError::Io {
            what: what.into(),
            source,
        }
    }
}

/// One named run of bytes.
pub struct Section<'a> {
    pub name: &'a str,
    pub bytes: &'a [u8],
}

/// A writer that keeps the CRC-32 of what passes through it.
struct Crc<W: Write> {
    inner: W,
    crc: crc32fast::Hasher,
    written: u64,
}

impl<W: Write> Write for Crc<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.crc.update(&buf[..n]);
        self.written += n as u64;
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// Writes a whole checkpoint; returns the bytes written.
pub fn write<W: Write>(
    out: W,
    header: &Header,
    sections: &[Section<'_>],
) -> Result<u64, CheckpointError> {
    let io = |e| CheckpointError::io("writing a checkpoint", e);
    let mut w = Crc {
        inner: out,
        crc: crc32fast::Hasher::new(),
        written: 0,
    };
    let head = serde_json::to_vec(header)?;
    w.write_all(MAGIC).map_err(io)?;
    w.write_all(&FORMAT_VERSION.to_le_bytes()).map_err(io)?;
    w.write_all(&(head.len() as u32).to_le_bytes())
        .map_err(io)?;
    w.write_all(&head).map_err(io)?;
    w.write_all(&(sections.len() as u32).to_le_bytes())
        .map_err(io)?;
    for s in sections {
        write_section(&mut w, s)?;
    }
    let crc = w.crc.clone().finalize();
    let mut inner = w.inner;
    inner.write_all(&crc.to_le_bytes()).map_err(io)?;
    inner.write_all(END).map_err(io)?;
    inner.flush().map_err(io)?;
    Ok(w.written + 12)
}

fn write_section<W: Write>(w: &mut W, s: &Section<'_>) -> Result<(), CheckpointError> {
    let io = |e| CheckpointError::io("writing a checkpoint", e);
    let name = s.name.as_bytes();
    if name.is_empty() || name.len() > 255 {
        return Err(CheckpointError::Malformed(format!(
            "section name {:?}",
            s.name
        )));
    }
    let frames: Vec<(usize, Vec<u8>)> = s
        .bytes
        .par_chunks(FRAME_BYTES)
        .map(|chunk| {
            zstd::bulk::compress(chunk, LEVEL)
                .map(|c| (chunk.len(), c))
                .map_err(|e| CheckpointError::io(format!("compressing {}", s.name), e))
        })
        .collect::<Result<_, _>>()?;
    w.write_all(&[name.len() as u8]).map_err(io)?;
    w.write_all(name).map_err(io)?;
    w.write_all(&(s.bytes.len() as u64).to_le_bytes())
        .map_err(io)?;
    w.write_all(&(frames.len() as u32).to_le_bytes())
        .map_err(io)?;
    for (raw, c) in &frames {
        w.write_all(&(*raw as u32).to_le_bytes()).map_err(io)?;
        w.write_all(&(c.len() as u32).to_le_bytes()).map_err(io)?;
        w.write_all(c).map_err(io)?;
    }
    Ok(())
}

/// A byte cursor over a whole file, failing as "truncated" past its end.
struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Cursor<'a> {
    fn take(&mut self, n: usize, what: &'static str) -> Result<&'a [u8], CheckpointError> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&e| e <= self.bytes.len())
            .ok_or(CheckpointError::Truncated(what))?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u32(&mut self, what: &'static str) -> Result<u32, CheckpointError> {
        let b = self.take(4, what)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    fn u64(&mut self, what: &'static str) -> Result<u64, CheckpointError> {
        let b = self.take(8, what)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(u64::from_le_bytes(a))
    }
}

/// Magic, format version and header of a file's first bytes.
fn parse_header(c: &mut Cursor<'_>) -> Result<Header, CheckpointError> {
    if c.take(MAGIC.len(), "magic")? != MAGIC {
        return Err(CheckpointError::BadMagic);
    }
    let version = c.u32("format version")?;
    if version != FORMAT_VERSION {
        return Err(CheckpointError::FormatVersion { found: version });
    }
    let len = c.u32("header length")?;
    if len > MAX_HEADER_BYTES {
        return Err(CheckpointError::Malformed(format!("a {len} byte header")));
    }
    Ok(serde_json::from_slice(c.take(len as usize, "header")?)?)
}

/// Reads only the header (the first bytes) of a checkpoint.
pub fn read_header<R: Read>(r: R) -> Result<Header, CheckpointError> {
    let mut head = Vec::new();
    r.take(16 + u64::from(MAX_HEADER_BYTES))
        .read_to_end(&mut head)
        .map_err(|e| CheckpointError::io("reading a checkpoint's header", e))?;
    parse_header(&mut Cursor {
        bytes: &head,
        at: 0,
    })
}

/// A section as stored: its raw length and compressed frames.
pub struct StoredSection<'a> {
    pub raw_len: u64,
    frames: Vec<(u32, &'a [u8])>,
}

impl StoredSection<'_> {
    /// Decompresses into `out`, which must be exactly `raw_len` bytes.
    pub fn decompress_into(&self, name: &str, out: &mut [u8]) -> Result<(), CheckpointError> {
        if out.len() as u64 != self.raw_len {
            return Err(CheckpointError::Mismatch(format!(
                "section {name} holds {} bytes, {} expected",
                self.raw_len,
                out.len()
            )));
        }
        let mut parts = Vec::with_capacity(self.frames.len());
        let mut rest = out;
        for &(raw, frame) in &self.frames {
            let (head, tail) = rest.split_at_mut(raw as usize);
            parts.push((head, frame));
            rest = tail;
        }
        parts.into_par_iter().try_for_each(|(dst, frame)| {
            let n = zstd::bulk::Decompressor::new()
                .and_then(|mut d| d.decompress_to_buffer(frame, dst))
                .map_err(|e| CheckpointError::Malformed(format!("section {name}: {e}")))?;
            if n == dst.len() {
                Ok(())
            } else {
                Err(CheckpointError::Malformed(format!(
                    "section {name}: a frame decompressed to {n} bytes, not {}",
                    dst.len()
                )))
            }
        })
    }

    pub fn decompress(&self, name: &str) -> Result<Vec<u8>, CheckpointError> {
        let mut out = vec![0u8; self.raw_len as usize];
        self.decompress_into(name, &mut out)?;
        Ok(out)
    }
}

/// A whole checkpoint file, verified: the header and its sections by name.
pub struct Parsed<'a> {
    pub header: Header,
    pub sections: Vec<(String, StoredSection<'a>)>,
}

impl<'a> Parsed<'a> {
    pub fn section(&self, name: &str) -> Result<&StoredSection<'a>, CheckpointError> {
        self.sections
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, s)| s)
            .ok_or_else(|| CheckpointError::Malformed(format!("no section {name}")))
    }
}

/// Verifies and indexes a whole file: magic, format version, the solver
/// version (`expected_solver`), then the checksum, then the sections.
pub fn parse<'a>(bytes: &'a [u8], expected_solver: &str) -> Result<Parsed<'a>, CheckpointError> {
    let mut c = Cursor { bytes, at: 0 };
    let header = parse_header(&mut c)?;
    if header.solver_version != expected_solver {
        return Err(CheckpointError::SolverVersion {
            found: header.solver_version,
            expected: expected_solver.to_string(),
        });
    }
    let body_end = bytes
        .len()
        .checked_sub(12)
        .filter(|&e| e >= c.at && &bytes[e + 4..] == END)
        .ok_or(CheckpointError::Truncated("no end mark"))?;
    let stored = u32::from_le_bytes([
        bytes[body_end],
        bytes[body_end + 1],
        bytes[body_end + 2],
        bytes[body_end + 3],
    ]);
    if crc32fast::hash(&bytes[..body_end]) != stored {
        return Err(CheckpointError::Checksum);
    }
    let mut c = Cursor {
        bytes: &bytes[..body_end],
        at: c.at,
    };
    let count = c.u32("section count")?;
    if count > MAX_SECTIONS {
        return Err(CheckpointError::Malformed(format!("{count} sections")));
    }
    let mut sections = Vec::with_capacity(count as usize);
    for _ in 0..count {
        let n = c.take(1, "section name")?[0] as usize;
        let name = std::str::from_utf8(c.take(n, "section name")?)
            .map_err(|_| CheckpointError::Malformed("a section name is not UTF-8".into()))?
            .to_string();
        let raw_len = c.u64("section length")?;
        let frames_n = c.u32("frame count")?;
        if raw_len > MAX_SECTION_BYTES || u64::from(frames_n) > raw_len {
            return Err(CheckpointError::Malformed(format!("section {name} sizes")));
        }
        let mut frames = Vec::with_capacity(frames_n.min(1 << 16) as usize);
        let mut sum = 0u64;
        for _ in 0..frames_n {
            let raw = c.u32("frame length")?;
            let len = c.u32("frame length")?;
            if raw as usize > FRAME_BYTES {
                return Err(CheckpointError::Malformed(format!(
                    "section {name} frame size"
                )));
            }
            sum += u64::from(raw);
            frames.push((raw, c.take(len as usize, "frame")?));
        }
        if sum != raw_len {
            return Err(CheckpointError::Malformed(format!(
                "section {name}: frames hold {sum} of {raw_len} bytes"
            )));
        }
        sections.push((name, StoredSection { raw_len, frames }));
    }
    if c.at != body_end {
        return Err(CheckpointError::Malformed(
            "bytes after the last section".into(),
        ));
    }
    Ok(Parsed { header, sections })
}
