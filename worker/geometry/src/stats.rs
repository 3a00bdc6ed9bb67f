//! Model statistics for an uploaded STL: what `POST /v1/models` returns.
//!
//! One streaming pass. Watertightness is the edge criterion: vertices are
//! welded exactly (identical coordinates, as exporters write shared
//! vertices), and every edge must be used by exactly two triangles. The
//! pass keeps one 64-bit key per triangle edge (24 bytes per triangle:
//! 240 MB for 10 million triangles), sorted to count edge uses.

use std::io::Read;
use std::path::Path;

use rayon::prelude::*;

use crate::mesh::{Aabb, Triangle, Vec3, cross, dot, sub};
use crate::stl::{self, Location, StlError, StlFormat};
use crate::units::Units;

/// Statistics of one model, in metres.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ModelStats {
    pub format: StlFormat,
    pub units: Units,
    /// Triangles in the file, degenerate ones included.
    pub triangles: u64,
    /// Zero-area triangles, skipped everywhere.
    pub degenerate_triangles: u64,
    pub bbox: Aabb,
    /// Every edge is shared by exactly two triangles.
    pub watertight: bool,
    /// Edges used by one triangle only.
    pub open_edges: u64,
    /// Edges used by three or more triangles.
    pub non_manifold_edges: u64,
    /// Enclosed volume by the divergence theorem; only for watertight models.
    pub volume_m3: Option<f64>,
    pub surface_area_m2: f64,
    pub bytes: u64,
}

/// Analyses an STL file on disk (its size helps format detection).
pub fn analyze_path(path: &Path, units: Units) -> Result<ModelStats, StlError> {
    let file = std::fs::File::open(path).map_err(|source| StlError::Io {
        at: Location::Byte(0),
        error: source,
    })?;
    let len = file.metadata().ok().map(|m| m.len());
    analyze_reader(std::io::BufReader::with_capacity(1 << 16, file), len, units)
}

/// Analyses an STL stream; `len` is its total size when known.
pub fn analyze_reader<R: Read>(
    reader: R,
    len: Option<u64>,
    units: Units,
) -> Result<ModelStats, StlError> {
    let mut acc = Accumulator::default();
    let summary = stl::scan_with_len(reader, len, units, |t| acc.add(&t))?;
    let edges = count_edges(acc.edges);
    let watertight = edges.open == 0 && edges.non_manifold == 0;
    Ok(ModelStats {
        format: summary.format,
        units,
        triangles: summary.triangles,
        degenerate_triangles: summary.degenerate_triangles,
        bbox: acc.bbox,
        watertight,
        open_edges: edges.open,
        non_manifold_edges: edges.non_manifold,
        volume_m3: watertight.then_some(acc.signed_volume_x6.abs() / 6.0),
        surface_area_m2: acc.area,
        bytes: summary.bytes,
    })
}

/// Statistics of an in-memory mesh (format reported as binary).
pub fn analyze_mesh(mesh: &crate::mesh::Mesh) -> ModelStats {
    let mut acc = Accumulator::default();
    for t in &mesh.triangles {
        acc.add(t);
    }
    let edges = count_edges(acc.edges);
    let watertight = edges.open == 0 && edges.non_manifold == 0 && !mesh.is_empty();
    ModelStats {
        format: StlFormat::Binary,
        units: Units::M,
        triangles: mesh.len() as u64,
        degenerate_triangles: 0,
        bbox: mesh.bbox().unwrap_or(Aabb {
            min: [0.0; 3],
            max: [0.0; 3],
        }),
        watertight,
        open_edges: edges.open,
        non_manifold_edges: edges.non_manifold,
        volume_m3: watertight.then_some(acc.signed_volume_x6.abs() / 6.0),
        surface_area_m2: acc.area,
        bytes: 84 + 50 * mesh.len() as u64,
    }
}

struct Accumulator {
    bbox: Aabb,
    origin: Option<Vec3>,
    signed_volume_x6: f64,
    area: f64,
    edges: Vec<u64>,
}

impl Default for Accumulator {
    fn default() -> Self {
        Accumulator {
            bbox: Aabb::empty(),
            origin: None,
            signed_volume_x6: 0.0,
            area: 0.0,
            edges: Vec::new(),
        }
    }
}

impl Accumulator {
    fn add(&mut self, t: &Triangle) {
        for v in t.vertices {
            self.bbox.include(v);
        }
        // Tetrahedra from a point near the model keep the sum well conditioned.
        let o = *self.origin.get_or_insert(t.vertices[0]);
        let [a, b, c] = t.vertices.map(|v| sub(v, o));
        self.signed_volume_x6 += dot(a, cross(b, c));
        self.area += t.area();
        let keys = t.vertices.map(vertex_key);
        for (i, j) in [(0, 1), (1, 2), (2, 0)] {
            self.edges.push(edge_key(keys[i], keys[j]));
        }
    }
}

struct EdgeCounts {
    open: u64,
    non_manifold: u64,
}

fn count_edges(mut edges: Vec<u64>) -> EdgeCounts {
    edges.par_sort_unstable();
    let mut counts = EdgeCounts {
        open: 0,
        non_manifold: 0,
    };
    let mut i = 0;
    while i < edges.len() {
        let mut j = i + 1;
        while j < edges.len() && edges[j] == edges[i] {
            j += 1;
        }
        match j - i {
            1 => counts.open += 1,
            2 => {}
            _ => counts.non_manifold += 1,
        }
        i = j;
    }
    counts
}

/// Exact weld: the bit patterns of the coordinates (−0 folded onto +0).
fn vertex_key(v: Vec3) -> [u64; 3] {
    v.map(|c| if c == 0.0 { 0 } else { c.to_bits() })
}

/// Order-independent 64-bit key of an edge. Two different edges collide
/// with probability ~2⁻⁶⁴ per pair, negligible against 10⁸ edges.
fn edge_key(a: [u64; 3], b: [u64; 3]) -> u64 {
    let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
    let mut h = 0x9e37_79b9_7f4a_7c15u64;
    for w in lo.iter().chain(hi.iter()) {
        h = mix(h ^ *w);
    }
    h
}

fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Mesh;

    fn cube_fixture() -> std::path::PathBuf {
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../tests/fixtures/cube-binary.stl")
    }

    #[test]
    fn unit_cube_from_file() {
        let s = analyze_path(&cube_fixture(), Units::M).unwrap();
        assert_eq!(s.format, StlFormat::Binary);
        assert_eq!(s.triangles, 12);
        assert!(s.watertight);
        assert_eq!(s.open_edges, 0);
        assert!((s.volume_m3.unwrap() - 1.0).abs() < 1e-12);
        assert!((s.surface_area_m2 - 6.0).abs() < 1e-12);
        assert_eq!(s.bbox.max, [1.0, 1.0, 1.0]);
        let s = analyze_path(&cube_fixture(), Units::Cm).unwrap();
        assert!((s.volume_m3.unwrap() - 1e-6).abs() < 1e-18);
    }

    #[test]
    fn open_box_has_open_edges_and_no_volume() {
        let mesh = crate::stl::read_path(&cube_fixture(), Units::M).unwrap();
        let open = Mesh::new(mesh.triangles[2..].to_vec());
        let s = analyze_mesh(&open);
        assert!(!s.watertight);
        // Removing one face (two triangles) leaves its 4 rim edges open.
        assert_eq!(s.open_edges, 4);
        assert_eq!(s.volume_m3, None);
    }

    #[test]
    fn edge_shared_by_four_triangles_is_non_manifold() {
        let mesh = crate::stl::read_path(&cube_fixture(), Units::M).unwrap();
        let mut two = mesh.clone();
        // A second cube touching the first along the edge x=1,y=1.
        two.append(mesh.translated([1.0, 1.0, 0.0]));
        let s = analyze_mesh(&two);
        assert!(!s.watertight);
        assert_eq!(s.open_edges, 0);
        assert_eq!(s.non_manifold_edges, 1);
    }

    #[test]
    fn bad_file_gives_the_stl_error() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("bad.stl");
        let mut bytes = std::fs::read(cube_fixture()).unwrap();
        bytes.truncate(400);
        std::fs::write(&p, &bytes).unwrap();
        let err = analyze_path(&p, Units::M).unwrap_err();
        assert!(
            matches!(err, StlError::Truncated { offset: 400, .. }),
            "{err}"
        );
        let missing = analyze_path(&dir.path().join("nope.stl"), Units::M).unwrap_err();
        assert!(matches!(missing, StlError::Io { .. }));
    }
}
