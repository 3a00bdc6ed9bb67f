//! Triangle soup in metres, and axis-aligned boxes.

/// A point or vector in metres.
pub type Vec3 = [f64; 3];

pub(crate) fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(crate) fn add(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

pub(crate) fn scale(a: Vec3, s: f64) -> Vec3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

pub(crate) fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(crate) fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub(crate) fn norm(a: Vec3) -> f64 {
    dot(a, a).sqrt()
}

/// One triangle; the vertex order gives the outward normal by the right-hand rule.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triangle {
    pub vertices: [Vec3; 3],
}

impl Triangle {
    pub fn new(a: Vec3, b: Vec3, c: Vec3) -> Self {
        Triangle {
            vertices: [a, b, c],
        }
    }

    /// Twice-area normal (not normalised).
    pub fn area_normal(&self) -> Vec3 {
        let [a, b, c] = self.vertices;
        cross(sub(b, a), sub(c, a))
    }

    pub fn area(&self) -> f64 {
        0.5 * norm(self.area_normal())
    }

    /// Unit normal, or zero for a degenerate triangle.
    pub fn unit_normal(&self) -> Vec3 {
        let n = self.area_normal();
        let l = norm(n);
        if l > 0.0 { scale(n, 1.0 / l) } else { [0.0; 3] }
    }

    /// Zero area, or an area negligible against the squared longest edge
    /// (which is where the cross product is pure rounding noise).
    pub fn is_degenerate(&self) -> bool {
        let [a, b, c] = self.vertices;
        let longest = [sub(b, a), sub(c, b), sub(a, c)]
            .iter()
            .map(|e| dot(*e, *e))
            .fold(0.0_f64, f64::max);
        let twice_area = norm(self.area_normal());
        longest == 0.0 || twice_area.is_nan() || twice_area <= 1e-12 * longest
    }
}

/// A triangle soup in metres. Degenerate triangles are never stored by the reader.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub triangles: Vec<Triangle>,
}

impl Mesh {
    pub fn new(triangles: Vec<Triangle>) -> Self {
        Mesh { triangles }
    }

    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// Bounding box, or `None` for an empty mesh.
    pub fn bbox(&self) -> Option<Aabb> {
        let mut b = Aabb::empty();
        for t in &self.triangles {
            for v in t.vertices {
                b.include(v);
            }
        }
        if b.is_valid() { Some(b) } else { None }
    }

    /// Applies `f` to every vertex.
    pub fn map_vertices(&self, f: impl Fn(Vec3) -> Vec3) -> Mesh {
        Mesh {
            triangles: self
                .triangles
                .iter()
                .map(|t| Triangle {
                    vertices: t.vertices.map(&f),
                })
                .collect(),
        }
    }

    /// Moves every vertex by `d`.
    pub fn translated(&self, d: Vec3) -> Mesh {
        self.map_vertices(|v| add(v, d))
    }

    /// Appends all triangles of `other`.
    pub fn append(&mut self, other: Mesh) {
        self.triangles.extend(other.triangles);
    }
}

/// Axis-aligned box.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Aabb {
    /// The box containing nothing; `include` grows it.
    pub fn empty() -> Self {
        Aabb {
            min: [f64::INFINITY; 3],
            max: [f64::NEG_INFINITY; 3],
        }
    }

    pub fn include(&mut self, p: Vec3) {
        for ((lo, hi), c) in self.min.iter_mut().zip(self.max.iter_mut()).zip(p) {
            *lo = lo.min(c);
            *hi = hi.max(c);
        }
    }

    pub fn is_valid(&self) -> bool {
        (0..3).all(|k| self.min[k] <= self.max[k])
    }

    pub fn size(&self) -> Vec3 {
        sub(self.max, self.min)
    }

    pub fn centre(&self) -> Vec3 {
        scale(add(self.min, self.max), 0.5)
    }

    pub fn contains(&self, p: Vec3) -> bool {
        (0..3).all(|k| p[k] >= self.min[k] && p[k] <= self.max[k])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triangle_area_and_degeneracy() {
        let t = Triangle::new([0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 3.0, 0.0]);
        assert_eq!(t.area(), 3.0);
        assert_eq!(t.unit_normal(), [0.0, 0.0, 1.0]);
        assert!(!t.is_degenerate());
        let line = Triangle::new([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [2.0, 2.0, 2.0]);
        assert!(line.is_degenerate());
        let point = Triangle::new([1.0; 3], [1.0; 3], [1.0; 3]);
        assert!(point.is_degenerate());
    }

    #[test]
    fn bbox_of_mesh() {
        let m = Mesh::new(vec![Triangle::new(
            [0.0, -1.0, 2.0],
            [3.0, 0.0, 0.0],
            [1.0, 5.0, -4.0],
        )]);
        let b = m.bbox().unwrap();
        assert_eq!(b.min, [0.0, -1.0, -4.0]);
        assert_eq!(b.max, [3.0, 5.0, 2.0]);
        assert!(Mesh::default().bbox().is_none());
    }
}
