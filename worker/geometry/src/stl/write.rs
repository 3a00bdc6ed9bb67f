//! STL writers. Coordinates are written in metres.

use std::io::{self, Write};

use crate::mesh::Mesh;

/// Binary STL. The header deliberately does not begin with `solid`.
/// Coordinates are rounded to f32, as the format requires.
pub fn write_binary<W: Write>(mut w: W, mesh: &Mesh) -> io::Result<()> {
    let count = u32::try_from(mesh.triangles.len()).map_err(|_| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            "binary STL holds at most 2^32-1 triangles",
        )
    })?;
    let mut header = [b' '; 80];
    let text = b"aerosph binary STL, metres";
    header[..text.len()].copy_from_slice(text);
    w.write_all(&header)?;
    w.write_all(&count.to_le_bytes())?;
    let mut rec = [0u8; 50];
    for t in &mesh.triangles {
        let n = t.unit_normal();
        let values = n.iter().chain(t.vertices.iter().flatten());
        for (i, v) in values.enumerate() {
            rec[4 * i..4 * i + 4].copy_from_slice(&(*v as f32).to_le_bytes());
        }
        w.write_all(&rec)?;
    }
    w.flush()
}

/// ASCII STL with full f64 precision (reads back bit-exact).
pub fn write_ascii<W: Write>(mut w: W, mesh: &Mesh, name: &str) -> io::Result<()> {
    // The name runs to the end of the line; keep it on one line.
    let name: String = name
        .chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect();
    writeln!(w, "solid {name}")?;
    for t in &mesh.triangles {
        let n = t.unit_normal();
        writeln!(w, "  facet normal {:e} {:e} {:e}", n[0], n[1], n[2])?;
        writeln!(w, "    outer loop")?;
        for v in &t.vertices {
            writeln!(w, "      vertex {:e} {:e} {:e}", v[0], v[1], v[2])?;
        }
        writeln!(w, "    endloop")?;
        writeln!(w, "  endfacet")?;
    }
    writeln!(w, "endsolid {name}")?;
    w.flush()
}
