//! ASCII STL: `solid name` / `facet normal n n n` / `outer loop` /
//! 3 × `vertex x y z` / `endloop` / `endfacet` / … / `endsolid name`.
//! Several solids in one file are accepted (some exporters write them).

use std::io::{self, BufRead, BufReader, Read};

use super::{Location, StlError, StlFormat, StlSummary};
use crate::mesh::Triangle;

/// Longest line accepted; keeps memory bounded on hostile input.
const MAX_LINE: usize = 64 * 1024;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum State {
    /// Start of file or after `endsolid`: `solid` (or end of file after one solid).
    Solid,
    /// Inside a solid: `facet` or `endsolid`.
    FacetOrEnd,
    Normal,
    NormalCoord(u8),
    Outer,
    Loop,
    Vertex(u8),
    VertexCoord(u8, u8),
    EndLoop,
    EndFacet,
}

impl State {
    fn expected(self) -> &'static str {
        match self {
            State::Solid => "'solid'",
            State::FacetOrEnd => "'facet' or 'endsolid'",
            State::Normal => "'normal'",
            State::NormalCoord(_) => "a normal component",
            State::Outer => "'outer'",
            State::Loop => "'loop'",
            State::Vertex(_) => "'vertex'",
            State::VertexCoord(..) => "a vertex coordinate",
            State::EndLoop => "'endloop'",
            State::EndFacet => "'endfacet'",
        }
    }
}

pub(super) fn scan<R: Read>(
    r: R,
    to_metres: f64,
    mut on_triangle: impl FnMut(Triangle),
) -> Result<StlSummary, StlError> {
    let mut r = BufReader::with_capacity(1 << 16, r);
    let mut line_buf = Vec::with_capacity(256);
    let mut line_no = 0u64;
    let mut bytes = 0u64;
    let mut state = State::Solid;
    let mut solids = 0u64;
    let mut vertices = [[0.0f64; 3]; 3];
    let mut triangles = 0u64;
    let mut degenerate = 0u64;

    loop {
        line_buf.clear();
        let n = read_line(&mut r, &mut line_buf, line_no + 1, bytes)?;
        if n == 0 {
            break;
        }
        bytes += n as u64;
        line_no += 1;
        // Names may be in any encoding; keywords and numbers are ASCII.
        let line = String::from_utf8_lossy(&line_buf);
        let mut tokens = line.split_ascii_whitespace();
        while let Some(tok) = tokens.next() {
            let word = tok.to_ascii_lowercase();
            state = match (state, word.as_str()) {
                (State::Solid, "solid") => {
                    solids += 1;
                    // The rest of the line is the solid's name.
                    break_line(&mut tokens);
                    State::FacetOrEnd
                }
                (State::FacetOrEnd, "facet") => State::Normal,
                (State::FacetOrEnd, "endsolid") => {
                    break_line(&mut tokens);
                    State::Solid
                }
                (State::Normal, "normal") => State::NormalCoord(0),
                (State::NormalCoord(k), _) => {
                    // Normals are recomputed from the vertices; a NaN normal
                    // (written by some exporters for slivers) is harmless.
                    number(tok, line_no, state)?;
                    if k == 2 {
                        State::Outer
                    } else {
                        State::NormalCoord(k + 1)
                    }
                }
                (State::Outer, "outer") => State::Loop,
                (State::Loop, "loop") => State::Vertex(0),
                (State::Vertex(j), "vertex") => State::VertexCoord(j, 0),
                (State::VertexCoord(j, k), _) => {
                    let x = number(tok, line_no, state)?;
                    if !x.is_finite() {
                        return Err(StlError::NonFinite {
                            at: Location::Line(line_no),
                            index: triangles,
                            value: tok.to_string(),
                        });
                    }
                    vertices[j as usize][k as usize] = x * to_metres;
                    match (j, k) {
                        (2, 2) => State::EndLoop,
                        (_, 2) => State::Vertex(j + 1),
                        _ => State::VertexCoord(j, k + 1),
                    }
                }
                (State::EndLoop, "endloop") => State::EndFacet,
                (State::EndFacet, "endfacet") => {
                    let t = Triangle { vertices };
                    triangles += 1;
                    if t.is_degenerate() {
                        degenerate += 1;
                    } else {
                        on_triangle(t);
                    }
                    State::FacetOrEnd
                }
                (s, _) => {
                    return Err(StlError::Syntax {
                        line: line_no,
                        expected: s.expected(),
                        found: shown(tok),
                    });
                }
            };
        }
    }
    if state != State::Solid || solids == 0 {
        return Err(StlError::UnexpectedEof {
            line: line_no.max(1),
            expected: if solids == 0 {
                "'solid'"
            } else {
                state.expected()
            },
        });
    }
    if triangles == 0 {
        return Err(StlError::NoTriangles {
            format: StlFormat::Ascii,
        });
    }
    Ok(StlSummary {
        format: StlFormat::Ascii,
        triangles,
        degenerate_triangles: degenerate,
        bytes,
    })
}

fn break_line<'a>(tokens: &mut impl Iterator<Item = &'a str>) {
    for _ in tokens.by_ref() {}
}

fn number(tok: &str, line: u64, state: State) -> Result<f64, StlError> {
    tok.parse::<f64>().map_err(|_| StlError::Syntax {
        line,
        expected: state.expected(),
        found: shown(tok),
    })
}

/// A token as shown in a message: quoted, escaped, at most 40 characters.
fn shown(tok: &str) -> String {
    let short: String = tok.chars().take(40).collect();
    if short.len() < tok.len() {
        format!("{short:?}…")
    } else {
        format!("{short:?}")
    }
}

/// Reads one line (with its `\n`) into `buf`, refusing lines over `MAX_LINE`.
fn read_line<R: BufRead>(
    r: &mut R,
    buf: &mut Vec<u8>,
    line: u64,
    offset: u64,
) -> Result<usize, StlError> {
    let mut total = 0;
    loop {
        let chunk = match r.fill_buf() {
            Ok(c) => c,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(source) => {
                return Err(StlError::Io {
                    at: Location::Byte(offset + total as u64),
                    error: source,
                });
            }
        };
        if chunk.is_empty() {
            return Ok(total);
        }
        let (take, done) = match chunk.iter().position(|&b| b == b'\n') {
            Some(i) => (i + 1, true),
            None => (chunk.len(), false),
        };
        if buf.len() + take > MAX_LINE {
            return Err(StlError::LineTooLong {
                line,
                max: MAX_LINE,
            });
        }
        buf.extend_from_slice(&chunk[..take]);
        r.consume(take);
        total += take;
        if done {
            return Ok(total);
        }
    }
}
