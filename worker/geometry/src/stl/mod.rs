//! STL files: a streaming reader (binary and ASCII, detected from the
//! content) and writers for both forms.
//!
//! The reader holds at most one line or one 64 KiB block at a time, so a
//! 10-million-triangle file is read in bounded memory through [`scan`].
//! Coordinates are converted to metres; degenerate (zero-area) triangles
//! are counted and skipped.

mod ascii;
mod binary;
mod write;

use std::fmt;
use std::io::{self, Read};

use crate::mesh::{Mesh, Triangle};
use crate::units::Units;

pub use write::{write_ascii, write_binary};

/// Which of the two STL encodings a file uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StlFormat {
    Binary,
    Ascii,
}

impl fmt::Display for StlFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            StlFormat::Binary => "binary",
            StlFormat::Ascii => "ASCII",
        })
    }
}

/// Where in the file an error was found: a byte offset (binary) or a
/// 1-based line number (ASCII).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Location {
    Byte(u64),
    Line(u64),
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Byte(b) => write!(f, "byte {b}"),
            Location::Line(l) => write!(f, "line {l}"),
        }
    }
}

/// Why an STL file was rejected. Every message names the place.
#[derive(Debug, thiserror::Error)]
pub enum StlError {
    /// The cause is part of the message (not a `source`), so a plain
    /// `to_string()` says everything on one line.
    #[error("I/O error at {at}: {error}")]
    Io { at: Location, error: io::Error },
    #[error("not an STL file: {reason}")]
    NotStl { reason: String },
    #[error(
        "binary STL truncated at byte {offset}: header declares {declared} triangles, file ends inside triangle {index}"
    )]
    Truncated {
        offset: u64,
        declared: u64,
        index: u64,
    },
    #[error(
        "binary STL header declares {declared} triangles ({expected_bytes} bytes) but the file has {actual_bytes} bytes"
    )]
    CountMismatch {
        declared: u64,
        expected_bytes: u64,
        actual_bytes: u64,
    },
    #[error(
        "binary STL has data after the {declared} triangles its header declares, starting at byte {offset}"
    )]
    TrailingData { declared: u64, offset: u64 },
    #[error("non-finite vertex coordinate {value} in triangle {index} at {at}")]
    NonFinite {
        at: Location,
        index: u64,
        value: String,
    },
    #[error("{format} STL contains no triangles")]
    NoTriangles { format: StlFormat },
    #[error("all {triangles} triangles of the STL have zero area")]
    OnlyDegenerate { triangles: u64 },
    #[error("ASCII STL syntax error at line {line}: expected {expected}, found {found}")]
    Syntax {
        line: u64,
        expected: &'static str,
        found: String,
    },
    #[error("ASCII STL ends unexpectedly at line {line}: expected {expected}")]
    UnexpectedEof { line: u64, expected: &'static str },
    #[error("ASCII STL line {line} is longer than {max} bytes")]
    LineTooLong { line: u64, max: usize },
}

impl StlError {
    /// Where the problem is, when it has a place.
    pub fn location(&self) -> Option<Location> {
        match self {
            StlError::Io { at, .. } | StlError::NonFinite { at, .. } => Some(*at),
            StlError::Truncated { offset, .. } | StlError::TrailingData { offset, .. } => {
                Some(Location::Byte(*offset))
            }
            StlError::CountMismatch { actual_bytes, .. } => Some(Location::Byte(*actual_bytes)),
            StlError::Syntax { line, .. }
            | StlError::UnexpectedEof { line, .. }
            | StlError::LineTooLong { line, .. } => Some(Location::Line(*line)),
            StlError::NotStl { .. }
            | StlError::NoTriangles { .. }
            | StlError::OnlyDegenerate { .. } => None,
        }
    }
}

/// What a pass over a file found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct StlSummary {
    pub format: StlFormat,
    /// Triangles in the file, degenerate ones included.
    pub triangles: u64,
    /// Zero-area triangles that were skipped.
    pub degenerate_triangles: u64,
    /// Bytes read.
    pub bytes: u64,
}

/// Bytes looked at to tell ASCII from binary.
const SNIFF_BYTES: usize = 1024;

/// Reads an STL stream of unknown length, calling `on_triangle` for every
/// non-degenerate triangle (in metres).
pub fn scan<R: Read>(
    reader: R,
    units: Units,
    on_triangle: impl FnMut(Triangle),
) -> Result<StlSummary, StlError> {
    scan_with_len(reader, None, units, on_triangle)
}

/// As [`scan`]; a known total length (e.g. from file metadata) lets a
/// binary file whose header begins with `solid` be recognised by its size,
/// and a size/count disagreement be reported before reading.
pub fn scan_with_len<R: Read>(
    mut reader: R,
    total_len: Option<u64>,
    units: Units,
    on_triangle: impl FnMut(Triangle),
) -> Result<StlSummary, StlError> {
    let prefix = read_prefix(&mut reader, SNIFF_BYTES)?;
    let total_len = total_len.or(if prefix.len() < SNIFF_BYTES {
        Some(prefix.len() as u64)
    } else {
        None
    });
    let format = detect(&prefix, total_len)?;
    let stream = io::Cursor::new(prefix).chain(reader);
    let summary = match format {
        StlFormat::Binary => binary::scan(stream, total_len, units.to_metres(), on_triangle),
        StlFormat::Ascii => ascii::scan(stream, units.to_metres(), on_triangle),
    }?;
    if summary.degenerate_triangles == summary.triangles {
        return Err(StlError::OnlyDegenerate {
            triangles: summary.triangles,
        });
    }
    Ok(summary)
}

/// Reads a whole STL stream into a [`Mesh`] (degenerate triangles dropped).
pub fn read<R: Read>(reader: R, units: Units) -> Result<Mesh, StlError> {
    let mut triangles = Vec::new();
    scan(reader, units, |t| triangles.push(t))?;
    Ok(Mesh::new(triangles))
}

/// Reads an STL file into a [`Mesh`], using its size for format detection.
pub fn read_path(path: &std::path::Path, units: Units) -> Result<Mesh, StlError> {
    let file = std::fs::File::open(path).map_err(|source| StlError::Io {
        at: Location::Byte(0),
        error: source,
    })?;
    let len = file.metadata().ok().map(|m| m.len());
    let mut triangles = Vec::new();
    scan_with_len(
        io::BufReader::with_capacity(1 << 16, file),
        len,
        units,
        |t| triangles.push(t),
    )?;
    Ok(Mesh::new(triangles))
}

fn read_prefix<R: Read>(reader: &mut R, n: usize) -> Result<Vec<u8>, StlError> {
    let mut buf = vec![0u8; n];
    let mut filled = 0;
    while filled < n {
        match reader.read(&mut buf[filled..]) {
            Ok(0) => break,
            Ok(k) => filled += k,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(source) => {
                return Err(StlError::Io {
                    at: Location::Byte(filled as u64),
                    error: source,
                });
            }
        }
    }
    buf.truncate(filled);
    Ok(buf)
}

/// Tells ASCII from binary. A file is ASCII when it begins with `solid`
/// and the first thing after that line is `facet` or `endsolid`; binary
/// headers that begin with `solid` (many exporters write them) fail that
/// test, and a known length of exactly 84 + 50·n for the declared n always
/// means binary.
fn detect(prefix: &[u8], total_len: Option<u64>) -> Result<StlFormat, StlError> {
    if let (Some(len), true) = (total_len, prefix.len() >= 84) {
        let declared = u32::from_le_bytes([prefix[80], prefix[81], prefix[82], prefix[83]]) as u64;
        if len == 84 + 50 * declared {
            return Ok(StlFormat::Binary);
        }
    }
    let start = prefix
        .iter()
        .position(|b| !b.is_ascii_whitespace())
        .unwrap_or(prefix.len());
    let body = &prefix[start..];
    let starts_solid = body.len() >= 5 && body[..5].eq_ignore_ascii_case(b"solid");
    if starts_solid {
        let after_first_line = body
            .iter()
            .position(|&b| b == b'\n')
            .map(|nl| &body[nl + 1..])
            .unwrap_or(&[]);
        let s = after_first_line
            .iter()
            .position(|b| !b.is_ascii_whitespace())
            .unwrap_or(after_first_line.len());
        let word: Vec<u8> = after_first_line[s..]
            .iter()
            .take_while(|b| b.is_ascii_alphabetic())
            .map(|b| b.to_ascii_lowercase())
            .collect();
        // Binary data after a `solid` header is never all printable.
        if word == b"facet" || word == b"endsolid" || looks_like_text(prefix) {
            return Ok(StlFormat::Ascii);
        }
    }
    if prefix.len() < 84 {
        return Err(StlError::NotStl {
            reason: format!(
                "{} bytes is too short for a binary STL (84-byte header) and it is not ASCII STL",
                prefix.len()
            ),
        });
    }
    if looks_like_text(prefix) {
        return Err(StlError::NotStl {
            reason: "text file that does not begin with 'solid'".to_string(),
        });
    }
    Ok(StlFormat::Binary)
}

fn looks_like_text(bytes: &[u8]) -> bool {
    bytes
        .iter()
        .all(|&b| b == b'\t' || b == b'\n' || b == b'\r' || (0x20..0x7f).contains(&b))
}

#[cfg(test)]
mod tests;
