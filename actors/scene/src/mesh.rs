//! Triangle meshes: procedural builders, validation, and loading from OBJ/STL.

use nalgebra::{Isometry3, Point3, Vector3};
use std::fmt;
use std::path::Path;

/// A triangle mesh in metres, counter-clockwise triangles seen from outside.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Mesh {
    /// Vertex positions, metres.
    pub vertices: Vec<Point3<f32>>,
    /// Vertex indices of each triangle, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

/// Why a mesh was refused, with the file it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshError {
    /// Where the mesh came from: its file's path, or a name for a built mesh.
    pub source: String,
    /// What is wrong with it.
    pub message: String,
}

impl fmt::Display for MeshError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.source, self.message)
    }
}

impl std::error::Error for MeshError {}

/// Bounds a loaded mesh must respect after scaling: smaller than a sand grain
/// or larger than the table is a wrong scale, not an object.
pub const MIN_EXTENT_M: f32 = 0.005;
/// Upper bound on the longest side of a mesh's bounding box, metres.
pub const MAX_EXTENT_M: f32 = 0.5;

impl Mesh {
    /// Adds `other`'s vertices and triangles (indices shifted): one mesh of both.
    pub fn append(&mut self, other: &Mesh) {
        let base = self.vertices.len() as u32;
        self.vertices.extend_from_slice(&other.vertices);
        self.triangles.extend(
            other
                .triangles
                .iter()
                .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
        );
    }

    /// A copy with every vertex moved by `iso`.
    pub fn transformed(&self, iso: &Isometry3<f32>) -> Mesh {
        Mesh {
            vertices: self.vertices.iter().map(|p| iso * p).collect(),
            triangles: self.triangles.clone(),
        }
    }

    /// Axis-aligned bounds (min, max); `None` for an empty mesh.
    pub fn aabb(&self) -> Option<(Point3<f32>, Point3<f32>)> {
        let first = *self.vertices.first()?;
        Some(
            self.vertices
                .iter()
                .fold((first, first), |(lo, hi), p| (lo.inf(p), hi.sup(p))),
        )
    }

    /// Sides of the axis-aligned bounding box along x, y, z, metres (zero for an empty mesh).
    pub fn extents(&self) -> Vector3<f32> {
        self.aabb()
            .map(|(lo, hi)| hi - lo)
            .unwrap_or_else(Vector3::zeros)
    }

    /// Signed volume (positive for a closed, outward-oriented mesh).
    pub fn volume(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.vertices[i as usize].coords.cast::<f64>());
                a.dot(&b.cross(&c)) / 6.0
            })
            .sum()
    }

    /// Checks that the mesh can be used: not empty, indices in range, every
    /// coordinate finite, no degenerate-only mesh, extents within bounds.
    pub fn validate(&self, source: &str) -> Result<(), MeshError> {
        let err = |message: String| MeshError {
            source: source.to_string(),
            message,
        };
        if self.vertices.is_empty() || self.triangles.is_empty() {
            return Err(err(format!(
                "the mesh is empty ({} vertices, {} triangles)",
                self.vertices.len(),
                self.triangles.len()
            )));
        }
        if let Some(i) = self
            .vertices
            .iter()
            .position(|p| !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()))
        {
            // Counted from 1 in the loaded mesh, which need not be the
            // file's order (the OBJ loader merges and reorders vertices).
            let p = self.vertices[i];
            return Err(err(format!(
                "a vertex has a coordinate that is not finite: ({}, {}, {}), vertex {} as loaded",
                p.x,
                p.y,
                p.z,
                i + 1
            )));
        }
        let n = self.vertices.len() as u32;
        if let Some(t) = self
            .triangles
            .iter()
            .position(|t| t.iter().any(|&i| i >= n))
        {
            return Err(err(format!(
                "triangle {t} refers to vertex {:?}, but the mesh has {n} vertices",
                self.triangles[t]
            )));
        }
        let area: f64 = self
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.vertices[i as usize].coords.cast::<f64>());
                (b - a).cross(&(c - a)).norm() / 2.0
            })
            .sum();
        if area <= 0.0 {
            return Err(err("every triangle is degenerate (zero area)".to_string()));
        }
        let e = self.extents();
        let largest = e.max();
        if !(MIN_EXTENT_M..=MAX_EXTENT_M).contains(&largest) {
            return Err(err(format!(
                "the mesh is {:.4} x {:.4} x {:.4} m; an object must be between {MIN_EXTENT_M} and {MAX_EXTENT_M} m across (check the scale, e.g. mug.obj@0.001 for millimetres)",
                e.x, e.y, e.z
            )));
        }
        Ok(())
    }

    /// An axis-aligned box centred at the origin.
    pub fn cuboid(half: Vector3<f32>) -> Mesh {
        let (x, y, z) = (half.x, half.y, half.z);
        let vertices = vec![
            Point3::new(-x, -y, -z),
            Point3::new(x, -y, -z),
            Point3::new(x, y, -z),
            Point3::new(-x, y, -z),
            Point3::new(-x, -y, z),
            Point3::new(x, -y, z),
            Point3::new(x, y, z),
            Point3::new(-x, y, z),
        ];
        let triangles = vec![
            [0, 2, 1],
            [0, 3, 2],
            [4, 5, 6],
            [4, 6, 7],
            [0, 1, 5],
            [0, 5, 4],
            [1, 2, 6],
            [1, 6, 5],
            [2, 3, 7],
            [2, 7, 6],
            [3, 0, 4],
            [3, 4, 7],
        ];
        Mesh {
            vertices,
            triangles,
        }
    }

    /// A solid of revolution about +z. `profile` is a polyline of (radius, z)
    /// that starts and ends on the axis (radius 0) and runs counter-clockwise
    /// in the (r, z) half-plane (up the outside, down the inside), so the
    /// surface is closed and outward-oriented.
    pub fn revolve(profile: &[(f32, f32)], segments: usize) -> Mesh {
        let segments = segments.max(3);
        let mut mesh = Mesh::default();
        // Ring index per profile vertex: one vertex on the axis, else a ring.
        let mut rings: Vec<Vec<u32>> = Vec::with_capacity(profile.len());
        for &(r, z) in profile {
            if r.abs() < 1e-9 {
                rings.push(vec![mesh.vertices.len() as u32]);
                mesh.vertices.push(Point3::new(0.0, 0.0, z));
            } else {
                let ring = (0..segments)
                    .map(|k| {
                        let a = k as f32 / segments as f32 * std::f32::consts::TAU;
                        mesh.vertices.push(Point3::new(r * a.cos(), r * a.sin(), z));
                        mesh.vertices.len() as u32 - 1
                    })
                    .collect();
                rings.push(ring);
            }
        }
        for w in rings.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            for k in 0..segments {
                let k1 = (k + 1) % segments;
                match (a.len(), b.len()) {
                    (1, 1) => {}
                    (1, _) => mesh.triangles.push([a[0], b[k], b[k1]]),
                    (_, 1) => mesh.triangles.push([a[k], a[k1], b[0]]),
                    _ => {
                        mesh.triangles.push([a[k], a[k1], b[k1]]);
                        mesh.triangles.push([a[k], b[k1], b[k]]);
                    }
                }
            }
        }
        mesh
    }

    /// A closed cylinder along +z from z = 0 to `height`.
    pub fn cylinder(radius: f32, height: f32, segments: usize) -> Mesh {
        Mesh::revolve(
            &[(0.0, 0.0), (radius, 0.0), (radius, height), (0.0, height)],
            segments,
        )
    }

    /// Loads an OBJ or STL file (by extension) and scales it uniformly.
    pub fn load(path: &Path, scale: f32) -> Result<Mesh, MeshError> {
        let source = path.display().to_string();
        let err = |message: String| MeshError {
            source: source.clone(),
            message,
        };
        if !(scale.is_finite() && scale > 0.0) {
            return Err(err(format!("scale {scale} must be a positive number")));
        }
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .unwrap_or_default();
        // A device or a pipe (/dev/zero) would be read for ever.
        if std::fs::metadata(path).is_ok_and(|m| !m.is_file()) {
            return Err(err("not a regular file".into()));
        }
        let data = std::fs::read(path).map_err(|e| err(format!("cannot read the mesh: {e}")))?;
        let mut mesh = match ext.as_str() {
            "obj" => crate::obj::parse(&data).map_err(err)?,
            "stl" => load_stl(&data).map_err(err)?,
            other => {
                return Err(err(format!(
                    "unknown mesh format `.{other}`: use an .obj or .stl file"
                )))
            }
        };
        for p in &mut mesh.vertices {
            p.coords *= scale;
        }
        mesh.validate(&source)?;
        Ok(mesh)
    }
}

/// An STL file's mesh. stl_io tells binary from ASCII and reads either;
/// first, what it would misread or report only as "failed to fill whole
/// buffer": a binary file whose triangle count disagrees with its length,
/// and an ASCII one behind a byte-order mark.
fn load_stl(data: &[u8]) -> Result<Mesh, String> {
    let data = data.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(data);
    let ascii = data.trim_ascii_start().starts_with(b"solid")
        && data.windows(5).take(1000).any(|w| w == b"facet");
    if !ascii {
        binary_stl_size(data)?;
    }
    let mut cursor = std::io::Cursor::new(data);
    let stl = stl_io::read_stl(&mut cursor).map_err(|e| format!("not a valid STL file: {e}"))?;
    Ok(Mesh {
        vertices: stl
            .vertices
            .iter()
            .map(|v| Point3::new(v[0], v[1], v[2]))
            .collect(),
        triangles: stl
            .faces
            .iter()
            .map(|f| {
                [
                    f.vertices[0] as u32,
                    f.vertices[1] as u32,
                    f.vertices[2] as u32,
                ]
            })
            .collect(),
    })
}

/// A binary STL's size checked against the triangle count in its header
/// (80 bytes of header, a 4-byte count, 50 bytes a triangle).
fn binary_stl_size(data: &[u8]) -> Result<(), String> {
    let Some(count) = data.get(80..84) else {
        return Err(format!(
            "not a valid STL file: {} bytes, shorter than a binary STL's 84-byte header and count",
            data.len()
        ));
    };
    let count = u32::from_le_bytes([count[0], count[1], count[2], count[3]]) as u64;
    let held = (data.len() as u64 - 84) / 50;
    if held < count {
        return Err(format!(
            "not a valid STL file: its header says {count} triangles, but its {} bytes hold {held}",
            data.len()
        ));
    }
    // Trailing bytes are tolerated; whole triangles beyond the count are a
    // count an exporter got wrong, and reading only `count` would lose them.
    if held > count && (data.len() as u64 - 84).is_multiple_of(50) {
        return Err(format!(
            "not a valid STL file: its header says {count} triangles, but it holds {held}"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir() -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("vantage-mesh-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn builders_are_closed_and_outward() {
        let b = Mesh::cuboid(Vector3::new(0.1, 0.2, 0.3));
        assert!((b.volume() - 0.2 * 0.4 * 0.6).abs() < 1e-6);
        let c = Mesh::cylinder(0.05, 0.1, 64);
        let exact = std::f64::consts::PI * 0.05f64.powi(2) * 0.1;
        assert!((c.volume() - exact).abs() / exact < 0.01, "{}", c.volume());
        // A tube with a bottom: outside up, rim, inside down.
        let tube = Mesh::revolve(
            &[
                (0.0, 0.0),
                (0.04, 0.0),
                (0.04, 0.1),
                (0.035, 0.1),
                (0.035, 0.005),
                (0.0, 0.005),
            ],
            48,
        );
        let v = tube.volume();
        let exact = std::f64::consts::PI * (0.04f64.powi(2) * 0.1 - 0.035f64.powi(2) * 0.095);
        assert!(
            v > 0.0 && (v - exact).abs() / exact < 0.02,
            "{v} vs {exact}"
        );
    }

    #[test]
    fn broken_meshes_give_clear_errors() {
        let d = dir();
        let e = Mesh::load(&d.join("missing.obj"), 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("missing.obj: cannot read the mesh"), "{e}");

        std::fs::write(d.join("empty.obj"), "# nothing\n").unwrap();
        let e = Mesh::load(&d.join("empty.obj"), 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("the mesh is empty"), "{e}");

        std::fs::write(d.join("nan.obj"), "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
        let e = Mesh::load(&d.join("nan.obj"), 0.1).unwrap_err().to_string();
        assert!(
            e.contains("nan.obj: line 2: vertex coordinate `nan` is not a finite number"),
            "{e}"
        );

        std::fs::write(d.join("text.stl"), "this is not a mesh at all").unwrap();
        let e = Mesh::load(&d.join("text.stl"), 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("text.stl: not a valid STL file"), "{e}");

        let mut binary = vec![0u8; 80];
        binary.extend(100u32.to_le_bytes());
        binary.extend([0u8; 50 * 3]);
        std::fs::write(d.join("short.stl"), &binary).unwrap();
        let e = Mesh::load(&d.join("short.stl"), 1.0)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("header says 100 triangles, but its 234 bytes hold 3"),
            "{e}"
        );
        binary[80..84].copy_from_slice(&1u32.to_le_bytes());
        std::fs::write(d.join("more.stl"), &binary).unwrap();
        let e = Mesh::load(&d.join("more.stl"), 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("header says 1 triangles, but it holds 3"), "{e}");
        std::fs::write(d.join("tiny.stl"), [0u8; 50]).unwrap();
        let e = Mesh::load(&d.join("tiny.stl"), 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("50 bytes, shorter than a binary STL's"), "{e}");

        std::fs::write(d.join("img.png"), [0u8; 10]).unwrap();
        let e = Mesh::load(&d.join("img.png"), 1.0).unwrap_err().to_string();
        assert!(e.contains("unknown mesh format `.png`"), "{e}");

        std::fs::write(d.join("huge.obj"), "v 0 0 0\nv 10 0 0\nv 0 10 0\nf 1 2 3\n").unwrap();
        let e = Mesh::load(&d.join("huge.obj"), 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("check the scale"), "{e}");
        assert!(Mesh::load(&d.join("huge.obj"), 0.01).is_ok());
        std::fs::remove_dir_all(d).ok();
    }

    #[test]
    fn obj_errors_name_their_line_and_exporters_quirks_load() {
        let d = dir().join("quirks");
        std::fs::create_dir_all(&d).unwrap();
        let load = |name: &str, bytes: &[u8]| {
            std::fs::write(d.join(name), bytes).unwrap();
            Mesh::load(&d.join(name), 0.01).map_err(|e| e.to_string())
        };
        let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n";
        let broken: [(&str, &[u8], &str); 6] = [
            (
                "short.obj",
                b"v 0 0 0\nv 1 0\nv 0 1 0\nf 1 2 3\n",
                "short.obj: line 2: a vertex needs x, y and z",
            ),
            (
                "word.obj",
                b"v 0 0 0\nv 1 0 0\nv 0 one 0\nf 1 2 3\n",
                "line 3: vertex coordinate `one`",
            ),
            (
                "index.obj",
                b"v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 7\n",
                "line 5: face vertex 7 is not one of the file's 3 vertices",
            ),
            (
                "back.obj",
                b"v 0 0 0\nf -1 -2 -3\nv 1 0 0\nv 0 1 0\n",
                "line 2: face vertex -2 counts back past the first vertex",
            ),
            (
                "bytes.obj",
                b"v 0 0 0\nv 1 0 \xff\nv 0 1 0\nf 1 2 3\n",
                "line 2: vertex coordinate",
            ),
            (
                "slash.obj",
                b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1 a/1 3\n",
                "line 4: face vertex `a/1` is not a vertex number",
            ),
        ];
        for (name, bytes, expected) in broken {
            let e = load(name, bytes).unwrap_err();
            assert!(e.contains(expected), "{name}: {e}");
        }
        // A byte-order mark, a Latin-1 comment, CRLF ends and v/vt/vn faces.
        let mut quirky = b"\xEF\xBB\xBF# made by Ren\xe9\r\n".to_vec();
        quirky.extend(tri.replace('\n', "\r\n").into_bytes());
        let m = load("quirky.obj", &quirky).unwrap();
        assert_eq!((m.vertices.len(), m.triangles.len()), (4, 4));
        let slashes = tri.replace("f 1 2 3", "vt 0 0\nvn 0 0 1\nf 1/1/1 2/1/1 3//1");
        let m = load("slashes.obj", slashes.as_bytes()).unwrap();
        assert_eq!(m.triangles.len(), 4);
        // Faces first and a group between, a `\` continuation, comments
        // after statements, a vertex's w and colours (ignored, not divided
        // by), Latin-1 in a group's name, old Mac CR line ends.
        let exported = b"o t\xe9t\xe9\nf 1 2 3\nf 1 2 4\ng b\nf 1 3 4 # side\nf 2 \\\n 3 4\n\
            v 0 0 0 2.0\nv 1 0 0 0.5 0.5 0.5\nv 0 1 0\nv 0 0 1 # apex\n";
        let m = load("exported.obj", exported).unwrap();
        assert_eq!((m.vertices.len(), m.triangles.len()), (4, 4));
        assert_eq!(m.vertices[1].x, 0.01, "scaled by 0.01, not divided by w");
        let m = load("mac.obj", tri.replace('\n', "\r").as_bytes()).unwrap();
        assert_eq!(m.triangles.len(), 4);
        // A vertex no face names is not part of the surface.
        let stray = format!("{tri}v 9 9 9\n");
        assert_eq!(
            load("stray.obj", stray.as_bytes()).unwrap().vertices.len(),
            4
        );
        // A quad is two triangles.
        let quad = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nf 1 2 3 4\nf 1 2 5\nf 2 3 5\nf 3 4 5\nf 4 1 5\n";
        assert_eq!(
            load("quad.obj", quad.as_bytes()).unwrap().triangles.len(),
            6
        );
    }
}
