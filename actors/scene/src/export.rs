//! Point clouds to files that Open3D, PCL and CloudCompare open: PLY (binary
//! little-endian, via ply-rs-bw) and PCD (binary, via pcd-rs), chosen by the
//! file's extension.

use crate::SceneError;
use nalgebra::Isometry3;
use ply_rs_bw::ply::{
    Addable, DefaultElement, ElementDef, Encoding, Ply, Property, PropertyDef, PropertyType,
    ScalarType,
};
use std::path::Path;
use vantage_schemas::Point;

/// A cloud to write: organised (`width * height` points, all-zero where a
/// pixel had no return) or not (`height` = 1).
pub struct CloudFile<'a> {
    /// The points, metres; (0, 0, 0) is a pixel without a return (PLY drops it, PCD writes NaN).
    pub points: &'a [Point],
    /// Points per row (PCD's WIDTH).
    pub width: u32,
    /// Rows (PCD's HEIGHT); 1 for an unorganised cloud.
    pub height: u32,
    /// Sensor pose in the points' frame (PCD's VIEWPOINT; a PLY comment).
    pub viewpoint: Isometry3<f64>,
}

fn is_return(p: &Point) -> bool {
    !(p.x == 0.0 && p.y == 0.0 && p.z == 0.0)
}

/// Writes `cloud` to `path` (`.ply` or `.pcd`); returns the points written.
pub fn write(path: &Path, cloud: &CloudFile) -> Result<usize, SceneError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "ply" => write_ply(path, cloud),
        "pcd" => write_pcd(path, cloud),
        other => Err(SceneError::CloudFormat {
            path: path.to_path_buf(),
            extension: other.to_string(),
        }),
    }
}

fn write_error(
    path: &Path,
    format: &'static str,
    source: Box<dyn std::error::Error + Send + Sync>,
) -> SceneError {
    SceneError::Write {
        path: path.to_path_buf(),
        format,
        source,
    }
}

fn write_ply(path: &Path, cloud: &CloudFile) -> Result<usize, SceneError> {
    let mut ply = Ply::<DefaultElement>::new();
    ply.header.encoding = Encoding::BinaryLittleEndian;
    let t = cloud.viewpoint.translation.vector;
    let q = cloud.viewpoint.rotation.quaternion();
    ply.header.comments.push("written by vantage".to_string());
    ply.header.comments.push(format!(
        "viewpoint {} {} {} {} {} {} {}",
        t.x, t.y, t.z, q.w, q.i, q.j, q.k
    ));
    let mut vertex = ElementDef::new("vertex".to_string());
    for axis in ["x", "y", "z"] {
        vertex.properties.add(PropertyDef::new(
            axis.to_string(),
            PropertyType::Scalar(ScalarType::Float),
        ));
    }
    ply.header.elements.add(vertex);
    // PLY has no notion of an organised cloud: only returns are written.
    let points: Vec<DefaultElement> = cloud
        .points
        .iter()
        .filter(|p| is_return(p))
        .map(|p| {
            let mut e = DefaultElement::new();
            e.insert("x".to_string(), Property::Float(p.x));
            e.insert("y".to_string(), Property::Float(p.y));
            e.insert("z".to_string(), Property::Float(p.z));
            e
        })
        .collect();
    let n = points.len();
    ply.payload.insert("vertex".to_string(), points);
    let failed = |e: std::io::Error| write_error(path, "PLY", e.into());
    let mut out = std::io::BufWriter::new(std::fs::File::create(path).map_err(failed)?);
    ply_rs_bw::writer::Writer::new()
        .write_ply(&mut out, &mut ply)
        .map_err(failed)?;
    Ok(n)
}

fn write_pcd(path: &Path, cloud: &CloudFile) -> Result<usize, SceneError> {
    use pcd_rs::{DataKind, DynRecord, DynWriter, Field, Schema, ValueKind, ViewPoint, WriterInit};
    let t = cloud.viewpoint.translation.vector;
    let q = cloud.viewpoint.rotation.quaternion();
    let failed = |e: pcd_rs::Error| write_error(path, "PCD", e.into());
    let schema = Schema::from_iter([
        ("x", ValueKind::F32, 1),
        ("y", ValueKind::F32, 1),
        ("z", ValueKind::F32, 1),
    ]);
    let mut writer: DynWriter<_> = WriterInit {
        width: cloud.width as u64,
        height: cloud.height as u64,
        viewpoint: ViewPoint {
            tx: t.x,
            ty: t.y,
            tz: t.z,
            qw: q.w,
            qx: q.i,
            qy: q.j,
            qz: q.k,
        },
        data_kind: DataKind::Binary,
        schema: Some(schema),
        version: None,
    }
    .create(path)
    .map_err(failed)?;
    // PCL's convention for an organised cloud: NaN where a pixel had no return.
    for p in cloud.points {
        let v = if is_return(p) {
            [p.x, p.y, p.z]
        } else {
            [f32::NAN; 3]
        };
        writer
            .push(&DynRecord(v.iter().map(|&c| Field::F32(vec![c])).collect()))
            .map_err(failed)?;
    }
    writer.finish().map_err(failed)?;
    Ok(cloud.points.iter().filter(|p| is_return(p)).count())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ply_and_pcd_headers_and_sizes() {
        let d = std::env::temp_dir().join(format!("vantage-export-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let points = vec![
            Point::new(0.1, 0.2, 0.3),
            Point::default(),
            Point::new(-0.1, 0.0, 1.0),
            Point::new(0.0, 0.5, 0.5),
        ];
        let cloud = CloudFile {
            points: &points,
            width: 2,
            height: 2,
            viewpoint: Isometry3::identity(),
        };
        assert_eq!(write(&d.join("c.ply"), &cloud).unwrap(), 3);
        let ply = std::fs::read(d.join("c.ply")).unwrap();
        let head = String::from_utf8_lossy(&ply[..200.min(ply.len())]).to_string();
        assert!(
            head.starts_with("ply\nformat binary_little_endian 1.0"),
            "{head}"
        );
        assert!(head.contains("element vertex 3"), "{head}");
        let end = ply.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
        assert_eq!(ply.len() - end, 3 * 12);

        assert_eq!(write(&d.join("c.pcd"), &cloud).unwrap(), 3);
        let pcd = std::fs::read(d.join("c.pcd")).unwrap();
        let text = String::from_utf8_lossy(&pcd).to_string();
        for line in [
            "FIELDS x y z",
            "WIDTH 2",
            "HEIGHT 2",
            "POINTS 4",
            "DATA binary",
        ] {
            assert!(text.contains(line), "{line} missing in {text}");
        }
        assert!(write(&d.join("c.xyz"), &cloud)
            .unwrap_err()
            .to_string()
            .contains("unknown cloud format"));
        std::fs::remove_dir_all(d).ok();
    }
}
