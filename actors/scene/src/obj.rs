//! Reading Wavefront OBJ meshes: their vertices and faces, nothing else.
//!
//! Our own reader, not a crate's, so that every error names its line:
//! physics and the renderer need positions and polygons only, and the rest
//! of the format (texture coordinates, normals, groups, materials, curves,
//! lines) is skipped whatever it holds. What exporters write that a strict
//! reader refuses loads: a byte-order mark, Latin-1 bytes outside vertex
//! and face lines, CRLF or CR line ends, `\` continuations, comments after
//! a statement, vertex colours and a vertex's w, faces before the vertices
//! they name. Vertices no face names are dropped.

use crate::mesh::Mesh;
use nalgebra::Point3;

/// The mesh an OBJ file's bytes hold, polygons split into triangle fans.
pub(crate) fn parse(data: &[u8]) -> Result<Mesh, String> {
    let mut vertices = Vec::new();
    // Faces are resolved once every vertex is read: a face may name
    // vertices that come after it (positive indices count from the file's
    // first vertex), or before it (negative ones count back from there).
    let mut faces: Vec<(usize, Vec<i64>)> = Vec::new();
    for (line, text) in logical_lines(data) {
        let at = |m: String| format!("line {line}: {m}");
        let statement = text.split(|&b| b == b'#').next().unwrap_or_default();
        let mut words = statement
            .split(u8::is_ascii_whitespace)
            .filter(|w| !w.is_empty());
        match words.next() {
            Some(b"v") => vertices.push(vertex(words).map_err(at)?),
            Some(b"f") => faces.push((line, face(words, vertices.len()).map_err(at)?)),
            _ => {}
        }
    }
    let count = vertices.len();
    let mut triangles = Vec::new();
    for (line, refs) in faces {
        // Negative indices were resolved when read: only positive ones
        // can name a vertex the file lacks.
        if let Some(k) = refs.iter().find(|&&k| k >= count as i64) {
            return Err(format!(
                "line {line}: face vertex {} is not one of the file's {count} vertices",
                k + 1
            ));
        }
        let refs: Vec<u32> = refs.iter().map(|&k| k as u32).collect();
        triangles.extend((1..refs.len() - 1).map(|i| [refs[0], refs[i], refs[i + 1]]));
    }
    Ok(referenced_only(&vertices, &triangles))
}

/// The mesh of the vertices its faces use, numbered in the order the faces
/// first use them: a stray vertex no face names is not part of the surface
/// (it would widen the hull), and the order is the one tobj gave, which
/// the convex hull's faces, and so the rests physics settles in, follow.
fn referenced_only(vertices: &[Point3<f32>], triangles: &[[u32; 3]]) -> Mesh {
    let mut renumbered = vec![u32::MAX; vertices.len()];
    let mut mesh = Mesh::default();
    for t in triangles {
        let t = t.map(|k| {
            let new = &mut renumbered[k as usize];
            if *new == u32::MAX {
                *new = mesh.vertices.len() as u32;
                mesh.vertices.push(vertices[k as usize]);
            }
            *new
        });
        mesh.triangles.push(t);
    }
    mesh
}

/// The file's statements with the number of the line each starts on:
/// byte-order marks skipped, `\n`, `\r\n` or a lone `\r` ending a line, a
/// line ending in `\` continued on the next.
fn logical_lines(data: &[u8]) -> Vec<(usize, Vec<u8>)> {
    let mut data = data;
    while let Some(rest) = data.strip_prefix(b"\xEF\xBB\xBF") {
        data = rest;
    }
    let end = if data.contains(&b'\n') { b'\n' } else { b'\r' };
    let mut out: Vec<(usize, Vec<u8>)> = Vec::new();
    let mut continued = false;
    for (i, raw) in data.split(|&b| b == end).enumerate() {
        let raw = raw.strip_suffix(b"\r").unwrap_or(raw);
        let trimmed = raw.trim_ascii_end();
        let (body, continues) = match trimmed.strip_suffix(b"\\") {
            Some(body) => (body, true),
            None => (raw, false),
        };
        match out.last_mut() {
            Some((_, text)) if continued => {
                text.push(b' ');
                text.extend_from_slice(body);
            }
            _ => out.push((i + 1, body.to_vec())),
        }
        continued = continues;
    }
    out
}

/// A `v` statement's position: its first three numbers (a fourth, w, is
/// for rational curves, and three more are an exporter's colour).
fn vertex<'a>(words: impl Iterator<Item = &'a [u8]>) -> Result<Point3<f32>, String> {
    let words: Vec<&[u8]> = words.take(3).collect();
    if words.len() < 3 {
        return Err(format!(
            "a vertex needs x, y and z, found {} number(s)",
            words.len()
        ));
    }
    let mut xyz = [0f32; 3];
    for (c, w) in xyz.iter_mut().zip(&words) {
        let text = String::from_utf8_lossy(w);
        *c = text
            .parse::<f32>()
            .ok()
            .filter(|c| c.is_finite())
            .ok_or_else(|| format!("vertex coordinate `{text}` is not a finite number"))?;
    }
    Ok(Point3::from(xyz))
}

/// An `f` statement's vertices, 0-based (negative ones resolved against
/// the `seen` vertices read so far; positive ones checked once all are).
fn face<'a>(words: impl Iterator<Item = &'a [u8]>, seen: usize) -> Result<Vec<i64>, String> {
    let mut refs = Vec::new();
    for w in words {
        // `v`, `v/vt`, `v//vn` or `v/vt/vn`: the position is all we use.
        let text = String::from_utf8_lossy(w);
        let index = text.split('/').next().unwrap_or_default();
        let k = match index.parse::<i64>() {
            Ok(k) if k > 0 => k - 1,
            Ok(k) if k < 0 && k.unsigned_abs() <= seen as u64 => seen as i64 + k,
            Ok(k) if k < 0 => {
                return Err(format!(
                    "face vertex {k} counts back past the first vertex ({seen} read so far)"
                ))
            }
            _ => return Err(format!("face vertex `{text}` is not a vertex number")),
        };
        refs.push(k);
    }
    if refs.len() < 3 {
        return Err(format!(
            "a face needs at least 3 vertices, found {}",
            refs.len()
        ));
    }
    Ok(refs)
}
