use super::*;
use crate::mesh::{Mesh, Triangle};
use proptest::prelude::*;

fn cube(edge: f64) -> Mesh {
    let p = |i: usize| {
        [
            (i & 1) as f64 * edge,
            ((i >> 1) & 1) as f64 * edge,
            ((i >> 2) & 1) as f64 * edge,
        ]
    };
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let mut tris = Vec::new();
    for q in quads {
        tris.push(Triangle::new(p(q[0]), p(q[1]), p(q[2])));
        tris.push(Triangle::new(p(q[0]), p(q[2]), p(q[3])));
    }
    Mesh::new(tris)
}

fn binary_bytes(mesh: &Mesh) -> Vec<u8> {
    let mut v = Vec::new();
    write_binary(&mut v, mesh).unwrap();
    v
}

fn ascii_bytes(mesh: &Mesh) -> Vec<u8> {
    let mut v = Vec::new();
    write_ascii(&mut v, mesh, "test part").unwrap();
    v
}

fn scan_bytes(bytes: &[u8], len: Option<u64>) -> Result<(StlSummary, Vec<Triangle>), StlError> {
    let mut tris = Vec::new();
    let s = scan_with_len(bytes, len, Units::M, |t| tris.push(t))?;
    Ok((s, tris))
}

#[test]
fn binary_round_trip_is_exact() {
    let m = cube(3.0);
    let bytes = binary_bytes(&m);
    assert_eq!(bytes.len(), 84 + 50 * 12);
    let (s, tris) = scan_bytes(&bytes, None).unwrap();
    assert_eq!(s.format, StlFormat::Binary);
    assert_eq!(s.triangles, 12);
    assert_eq!(s.bytes, bytes.len() as u64);
    assert_eq!(tris, m.triangles);
}

#[test]
fn ascii_round_trip_is_exact() {
    let m = Mesh::new(vec![
        Triangle::new(
            [0.1, -2.5e-7, 3.0],
            [1.0 / 3.0, 2.0, 1e5],
            [-7.25, 0.0, 1.0],
        ),
        Triangle::new([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
    ]);
    let bytes = ascii_bytes(&m);
    let (s, tris) = scan_bytes(&bytes, None).unwrap();
    assert_eq!(s.format, StlFormat::Ascii);
    assert_eq!(s.triangles, 2);
    assert_eq!(tris, m.triangles);
    // And ASCII → binary → read agrees to f32 precision.
    let again = binary_bytes(&Mesh::new(tris));
    let (_, tris2) = scan_bytes(&again, None).unwrap();
    for (a, b) in tris2.iter().zip(&m.triangles) {
        for (va, vb) in a.vertices.iter().zip(b.vertices.iter()) {
            for k in 0..3 {
                assert!((va[k] - vb[k]).abs() <= 1e-6 * vb[k].abs().max(1.0));
            }
        }
    }
}

#[test]
fn binary_whose_header_begins_with_solid_is_binary() {
    let mut bytes = binary_bytes(&cube(1.0));
    bytes[..20].copy_from_slice(b"solid exported_part ");
    for len in [None, Some(bytes.len() as u64)] {
        let (s, tris) = scan_bytes(&bytes, len).unwrap();
        assert_eq!(s.format, StlFormat::Binary);
        assert_eq!(tris.len(), 12);
    }
    // Even with a newline and the word "facet" in the header, the exact
    // size decides.
    bytes[20..40].copy_from_slice(b"\nfacet normal 0 0 1\n");
    let (s, _) = scan_bytes(&bytes, Some(bytes.len() as u64)).unwrap();
    assert_eq!(s.format, StlFormat::Binary);
}

#[test]
fn units_convert_to_metres() {
    let bytes = binary_bytes(&cube(1000.0));
    let m = read(&bytes[..], Units::Mm).unwrap();
    assert_eq!(m.bbox().unwrap().max, [1.0, 1.0, 1.0]);
    let m = read(&ascii_bytes(&cube(10.0))[..], Units::Ft).unwrap();
    assert!((m.bbox().unwrap().max[2] - 3.048).abs() < 1e-12);
}

#[test]
fn truncated_binary_names_the_byte() {
    let bytes = binary_bytes(&cube(1.0));
    let cut = &bytes[..84 + 50 * 5 + 17];
    match scan_bytes(cut, None).unwrap_err() {
        StlError::Truncated {
            offset,
            declared,
            index,
        } => {
            assert_eq!(offset, cut.len() as u64);
            assert_eq!(declared, 12);
            assert_eq!(index, 5);
        }
        e => panic!("unexpected {e}"),
    }
    let err = scan_bytes(cut, Some(cut.len() as u64)).unwrap_err();
    assert!(
        matches!(err, StlError::Truncated { offset: 351, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("byte 351"), "{err}");
}

#[test]
fn count_disagreeing_with_size_is_reported() {
    let mut bytes = binary_bytes(&cube(1.0));
    bytes[80..84].copy_from_slice(&13u32.to_le_bytes());
    let err = scan_bytes(&bytes, Some(bytes.len() as u64)).unwrap_err();
    assert!(
        matches!(
            err,
            StlError::CountMismatch {
                declared: 13,
                expected_bytes: 734,
                actual_bytes: 684
            }
        ),
        "{err}"
    );
    // A stream longer than the sniffed prefix, of unknown length: the
    // extra data is found after the declared triangles.
    let mut big = cube(1.0);
    for i in 0..4 {
        big.append(cube(1.0).translated([2.0 * (i + 1) as f64, 0.0, 0.0]));
    }
    let mut bytes = binary_bytes(&big);
    bytes[80..84].copy_from_slice(&59u32.to_le_bytes());
    let err = scan_bytes(&bytes, None).unwrap_err();
    assert!(
        matches!(
            err,
            StlError::TrailingData {
                declared: 59,
                offset: 3034
            }
        ),
        "{err}"
    );
}

#[test]
fn non_finite_vertices_are_located() {
    let mut bytes = binary_bytes(&cube(1.0));
    // Triangle 2, vertex 1, y coordinate.
    let at = 84 + 50 * 2 + 12 + 12 + 4;
    bytes[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    match scan_bytes(&bytes, None).unwrap_err() {
        StlError::NonFinite { at: loc, index, .. } => {
            assert_eq!(loc, Location::Byte(at as u64));
            assert_eq!(index, 2);
        }
        e => panic!("unexpected {e}"),
    }
    let text = String::from_utf8(ascii_bytes(&cube(1.0))).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    // Line 11 (1-based) is the first vertex of the second facet.
    assert!(lines[10].trim_start().starts_with("vertex"));
    lines[10] = "      vertex 0 inf 1".to_string();
    let err = scan_bytes(lines.join("\n").as_bytes(), None).unwrap_err();
    assert!(
        matches!(
            err,
            StlError::NonFinite {
                at: Location::Line(11),
                index: 1,
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("line 11"));
}

#[test]
fn files_without_triangles_are_rejected() {
    let mut bytes = binary_bytes(&Mesh::default());
    assert_eq!(bytes.len(), 84);
    assert!(matches!(
        scan_bytes(&bytes, None).unwrap_err(),
        StlError::NoTriangles {
            format: StlFormat::Binary
        }
    ));
    bytes.clear();
    bytes.extend_from_slice(b"solid empty\nendsolid empty\n");
    assert!(matches!(
        scan_bytes(&bytes, None).unwrap_err(),
        StlError::NoTriangles {
            format: StlFormat::Ascii
        }
    ));
}

#[test]
fn things_that_are_not_stl() {
    for junk in [
        &b""[..],
        b"hello",
        b"{\"this\": \"is json, a long enough text to pass eighty-four bytes of header length....\"}",
        b"\x89PNG\r\n\x1a\n",
    ] {
        let err = scan_bytes(junk, None).unwrap_err();
        assert!(matches!(err, StlError::NotStl { .. }), "{junk:?}: {err}");
    }
}

#[test]
fn ascii_syntax_errors_name_the_line() {
    let text = "solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1\nendloop\n";
    let err = scan_bytes(text.as_bytes(), None).unwrap_err();
    assert!(
        matches!(
            err,
            StlError::Syntax {
                line: 7,
                expected: "a vertex coordinate",
                ..
            }
        ),
        "{err}"
    );
    let text =
        "solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 x\n";
    let err = scan_bytes(text.as_bytes(), None).unwrap_err();
    assert!(matches!(err, StlError::Syntax { line: 6, .. }), "{err}");
    let text = "solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n";
    let err = scan_bytes(text.as_bytes(), None).unwrap_err();
    assert!(
        matches!(
            err,
            StlError::UnexpectedEof {
                line: 8,
                expected: "'facet' or 'endsolid'"
            }
        ),
        "{err}"
    );
    let long = format!("solid a\n{}\n", "x".repeat(70_000));
    let err = scan_bytes(long.as_bytes(), None).unwrap_err();
    assert!(
        matches!(err, StlError::LineTooLong { line: 2, .. }),
        "{err}"
    );
}

#[test]
fn degenerate_triangles_are_counted_and_skipped() {
    let mut m = cube(1.0);
    m.triangles
        .push(Triangle::new([0.0; 3], [1.0, 1.0, 1.0], [2.0, 2.0, 2.0]));
    m.triangles
        .push(Triangle::new([5.0; 3], [5.0; 3], [5.0; 3]));
    for bytes in [binary_bytes(&m), ascii_bytes(&m)] {
        let (s, tris) = scan_bytes(&bytes, None).unwrap();
        assert_eq!(s.triangles, 14);
        assert_eq!(s.degenerate_triangles, 2);
        assert_eq!(tris.len(), 12);
    }
    let only = Mesh::new(vec![Triangle::new([1.0; 3], [1.0; 3], [2.0; 3])]);
    assert!(matches!(
        scan_bytes(&binary_bytes(&only), None).unwrap_err(),
        StlError::OnlyDegenerate { triangles: 1 }
    ));
}

#[test]
fn names_in_any_encoding_are_accepted() {
    let mut bytes = b"solid Stadi\xf3n (latin-1)\r\n".to_vec();
    let body = String::from_utf8(ascii_bytes(&cube(1.0))).unwrap();
    let body = body.split_once('\n').unwrap().1.replace('\n', "\r\n");
    bytes.extend_from_slice(body.as_bytes());
    let (s, tris) = scan_bytes(&bytes, None).unwrap();
    assert_eq!(s.format, StlFormat::Ascii);
    assert_eq!(tris.len(), 12);
}

#[test]
fn several_solids_and_mixed_case_are_accepted() {
    let one = String::from_utf8(ascii_bytes(&cube(1.0))).unwrap();
    let two = format!(
        "{one}{}",
        one.to_uppercase().replace("E+", "e+").replace("E-", "e-")
    );
    let (s, _) = scan_bytes(two.as_bytes(), None).unwrap();
    assert_eq!(s.triangles, 24);
}

#[test]
fn fixture_files_read_identically() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures");
    let b = read_path(&dir.join("cube-binary.stl"), Units::M).unwrap();
    let a = read_path(&dir.join("cube-ascii.stl"), Units::M).unwrap();
    assert_eq!(b.len(), 12);
    assert_eq!(a, b);
    assert_eq!(b.bbox().unwrap().max, [1.0, 1.0, 1.0]);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..2000), known in any::<bool>()) {
        let len = known.then_some(bytes.len() as u64);
        let _ = scan_bytes(&bytes, len);
    }

    #[test]
    fn random_text_after_solid_never_panics(body in "[ -~\n]{0,600}") {
        let text = format!("solid x\n{body}");
        let _ = scan_bytes(text.as_bytes(), None);
    }

    #[test]
    fn truncations_of_real_files_never_panic_and_fail(cut_frac in 0.0f64..1.0, ascii in any::<bool>(), known in any::<bool>()) {
        let m = cube(2.0);
        let bytes = if ascii { ascii_bytes(&m) } else { binary_bytes(&m) };
        // An ASCII file cut inside the name after `endsolid` is still whole.
        let whole = if ascii {
            bytes.windows(8).rposition(|w| w == b"endsolid").unwrap() + 7
        } else {
            bytes.len() - 1
        };
        let part = &bytes[..((whole as f64) * cut_frac) as usize];
        let len = known.then_some(part.len() as u64);
        prop_assert!(scan_bytes(part, len).is_err());
    }

    #[test]
    fn truncations_of_the_fixture_files_fail_cleanly(cut_frac in 0.0f64..1.0, ascii in any::<bool>(), known in any::<bool>()) {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures");
        let bytes = std::fs::read(dir.join(if ascii { "cube-ascii.stl" } else { "cube-binary.stl" })).unwrap();
        let whole = if ascii {
            bytes.windows(8).rposition(|w| w == b"endsolid").unwrap() + 7
        } else {
            bytes.len() - 1
        };
        let part = &bytes[..((whole as f64) * cut_frac) as usize];
        let len = known.then_some(part.len() as u64);
        let err = scan_bytes(part, len).unwrap_err();
        // Every message is one line.
        prop_assert!(!err.to_string().contains('\n'));
    }

    #[test]
    fn corrupted_bytes_of_real_files_never_panic(pos in 0usize..684, byte in any::<u8>(), ascii in any::<bool>()) {
        let m = cube(2.0);
        let mut bytes = if ascii { ascii_bytes(&m) } else { binary_bytes(&m) };
        let p = pos % bytes.len();
        bytes[p] = byte;
        let _ = scan_bytes(&bytes, Some(bytes.len() as u64));
    }
}
