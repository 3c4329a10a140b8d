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
            "obj" => load_obj(&data).map_err(err)?,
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

fn load_obj(data: &[u8]) -> Result<Mesh, String> {
    let text = obj_text(data)?;
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    let (models, _) = tobj::load_obj_buf(&mut text.as_bytes(), &options, |_| {
        // Materials do not matter to geometry.
        Ok((Vec::new(), Default::default()))
    })
    .map_err(|e| format!("not a valid OBJ file: {e}"))?;
    let mut mesh = Mesh::default();
    for model in models {
        let m = model.mesh;
        let base = mesh.vertices.len() as u32;
        mesh.vertices.extend(
            m.positions
                .chunks_exact(3)
                .map(|c| Point3::new(c[0], c[1], c[2])),
        );
        mesh.triangles.extend(
            m.indices
                .chunks_exact(3)
                .map(|c| [c[0] + base, c[1] + base, c[2] + base]),
        );
    }
    Ok(mesh)
}

/// The OBJ file's text, checked line by line so that an error names its
/// line (tobj's errors do not): vertices of at least three finite numbers,
/// faces of at least three references to vertices the file has. A UTF-8
/// byte-order mark is skipped, and a comment need not be UTF-8 (exporters
/// write Latin-1 names into them); any other line must be.
fn obj_text(data: &[u8]) -> Result<String, String> {
    let data = data.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(data);
    let lines = || data.split(|&b| b == b'\n');
    let vertices = lines()
        .filter(|l| l.trim_ascii_start().split(u8::is_ascii_whitespace).next() == Some(b"v"))
        .count() as i64;
    let mut text = String::with_capacity(data.len());
    let mut seen = 0i64;
    for (i, raw) in lines().enumerate() {
        let at = |m: String| format!("line {}: {m}", i + 1);
        if raw.trim_ascii_start().first() == Some(&b'#') {
            text.push('\n');
            continue;
        }
        let line = std::str::from_utf8(raw).map_err(|e| {
            at(format!(
                "not text (byte {} is not UTF-8)",
                e.valid_up_to() + 1
            ))
        })?;
        check_obj_statement(line, vertices, &mut seen).map_err(at)?;
        text.push_str(line);
        text.push('\n');
    }
    Ok(text)
}

/// One OBJ line's vertex or face, checked; `seen` counts the vertices read
/// so far (negative indices count back from it), `vertices` the file's.
fn check_obj_statement(line: &str, vertices: i64, seen: &mut i64) -> Result<(), String> {
    let mut words = line.split_whitespace();
    match words.next() {
        Some("v") => {
            let coords: Vec<&str> = words.collect();
            if coords.len() < 3 {
                return Err(format!(
                    "a vertex needs x, y and z, found `{}`",
                    line.trim()
                ));
            }
            if let Some(c) = coords[..3]
                .iter()
                .find(|c| !c.parse::<f32>().is_ok_and(f32::is_finite))
            {
                return Err(format!("vertex coordinate `{c}` is not a finite number"));
            }
            *seen += 1;
        }
        Some("f") => {
            let refs: Vec<&str> = words.collect();
            if refs.len() < 3 {
                return Err(format!(
                    "a face needs at least 3 vertices, found {}",
                    refs.len()
                ));
            }
            let known = |k: i64| (1..=vertices).contains(&k) || (k < 0 && -k <= *seen);
            if let Some(r) = refs.iter().find(|r| {
                let index = r.split('/').next().unwrap_or_default();
                !index.parse::<i64>().is_ok_and(known)
            }) {
                return Err(format!(
                    "face vertex `{r}` is not one of the file's {vertices} vertices"
                ));
            }
        }
        _ => {}
    }
    Ok(())
}

fn load_stl(data: &[u8]) -> Result<Mesh, String> {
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
        let broken: [(&str, &[u8], &str); 5] = [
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
                "line 5: face vertex `7` is not one of the file's 3",
            ),
            (
                "back.obj",
                b"v 0 0 0\nf -1 -2 -3\nv 1 0 0\nv 0 1 0\n",
                "line 2: face vertex `-2`",
            ),
            (
                "bytes.obj",
                b"v 0 0 0\nv 1 0 \xff\nv 0 1 0\nf 1 2 3\n",
                "line 2: not text",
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
    }
}
