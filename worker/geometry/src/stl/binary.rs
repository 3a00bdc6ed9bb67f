//! Binary STL: 80-byte header, u32 triangle count, 50-byte records
//! (normal, three vertices as little-endian f32, u16 attribute).

use std::io::{self, Read};

use super::{Location, StlError, StlFormat, StlSummary};
use crate::mesh::Triangle;

const HEADER: u64 = 84;
const RECORD: u64 = 50;
/// Records read per block; bounds the memory of a pass.
const BLOCK_RECORDS: usize = 1310;

pub(super) fn scan<R: Read>(
    mut r: R,
    total_len: Option<u64>,
    to_metres: f64,
    mut on_triangle: impl FnMut(Triangle),
) -> Result<StlSummary, StlError> {
    let mut header = [0u8; HEADER as usize];
    let got = fill(&mut r, &mut header, 0)?;
    if got < header.len() {
        return Err(StlError::NotStl {
            reason: format!("{got} bytes is too short for a binary STL (84-byte header)"),
        });
    }
    let declared = u32::from_le_bytes([header[80], header[81], header[82], header[83]]) as u64;
    let expected_bytes = HEADER + RECORD * declared;
    if let Some(len) = total_len
        && len != expected_bytes
    {
        return Err(if len >= HEADER && (len - HEADER).is_multiple_of(RECORD) {
            StlError::CountMismatch {
                declared,
                expected_bytes,
                actual_bytes: len,
            }
        } else if len < expected_bytes {
            StlError::Truncated {
                offset: len,
                declared,
                index: (len - HEADER) / RECORD,
            }
        } else {
            StlError::TrailingData {
                declared,
                offset: expected_bytes,
            }
        });
    }
    if declared == 0 {
        return Err(StlError::NoTriangles {
            format: StlFormat::Binary,
        });
    }

    let mut block = vec![0u8; BLOCK_RECORDS * RECORD as usize];
    let mut offset = HEADER;
    let mut index = 0u64;
    let mut degenerate = 0u64;
    while index < declared {
        let n = ((declared - index) as usize).min(BLOCK_RECORDS);
        let want = n * RECORD as usize;
        let got = fill(&mut r, &mut block[..want], offset)?;
        if got < want {
            return Err(StlError::Truncated {
                offset: offset + got as u64,
                declared,
                index: index + (got as u64) / RECORD,
            });
        }
        for rec in block[..want].chunks_exact(RECORD as usize) {
            let mut v = [[0.0f64; 3]; 3];
            for (j, vert) in v.iter_mut().enumerate() {
                for (k, c) in vert.iter_mut().enumerate() {
                    let at = 12 + 12 * j + 4 * k;
                    let x = f32::from_le_bytes([rec[at], rec[at + 1], rec[at + 2], rec[at + 3]]);
                    if !x.is_finite() {
                        return Err(StlError::NonFinite {
                            at: Location::Byte(offset + at as u64),
                            index,
                            value: x.to_string(),
                        });
                    }
                    *c = x as f64 * to_metres;
                }
            }
            let t = Triangle { vertices: v };
            if t.is_degenerate() {
                degenerate += 1;
            } else {
                on_triangle(t);
            }
            index += 1;
            offset += RECORD;
        }
    }
    let mut probe = [0u8; 1];
    if fill(&mut r, &mut probe, offset)? > 0 {
        return Err(StlError::TrailingData { declared, offset });
    }
    Ok(StlSummary {
        format: StlFormat::Binary,
        triangles: declared,
        degenerate_triangles: degenerate,
        bytes: offset,
    })
}

/// Reads until `buf` is full or the stream ends; returns the bytes read.
fn fill<R: Read>(r: &mut R, buf: &mut [u8], offset: u64) -> Result<usize, StlError> {
    let mut filled = 0;
    while filled < buf.len() {
        match r.read(&mut buf[filled..]) {
            Ok(0) => break,
            Ok(k) => filled += k,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(source) => {
                return Err(StlError::Io {
                    at: Location::Byte(offset + filled as u64),
                    error: source,
                });
            }
        }
    }
    Ok(filled)
}
