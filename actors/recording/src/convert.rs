//! The loop's plain message fields as Foxglove's well-known messages.

use foxglove::bytes::Bytes;
use foxglove::messages::{
    packed_element_field::NumericType, Color, CubePrimitive, FrameTransform, PackedElementField,
    PointCloud, Pose as FoxPose, Quaternion, SceneEntity, Timestamp, Vector3,
};
use vantage_schemas::{Point, Pose};

/// The world frame every recorded pose is in.
pub const WORLD: &str = "world";

/// Unix-epoch nanoseconds as a Foxglove timestamp.
pub fn timestamp(unix_ns: u64) -> Timestamp {
    let sec = (unix_ns / 1_000_000_000).min(u32::MAX as u64) as u32;
    Timestamp::new(sec, (unix_ns % 1_000_000_000) as u32)
}

/// A message pose as Foxglove's.
pub fn pose(p: &Pose) -> FoxPose {
    let [x, y, z] = p.position_m;
    let [qx, qy, qz, qw] = p.orientation_xyzw;
    FoxPose {
        position: Some(Vector3 { x, y, z }),
        orientation: Some(Quaternion {
            x: qx,
            y: qy,
            z: qz,
            w: qw,
        }),
    }
}

/// The transform of `child` in the world at `unix_ns`.
pub fn transform(child: &str, p: &Pose, unix_ns: u64) -> FrameTransform {
    let fp = pose(p);
    FrameTransform {
        timestamp: Some(timestamp(unix_ns)),
        parent_frame_id: WORLD.into(),
        child_frame_id: child.into(),
        translation: fp.position,
        rotation: fp.orientation,
    }
}

/// Bytes per recorded point: x, y, z as little-endian f32.
pub const POINT_STRIDE: usize = 12;

/// `points` (those `keep` accepts) as a cloud in `frame`.
pub fn cloud(frame: &str, unix_ns: u64, points: impl Iterator<Item = Point>) -> PointCloud {
    let mut data = Vec::new();
    for p in points {
        for c in [p.x, p.y, p.z] {
            data.extend_from_slice(&c.to_le_bytes());
        }
    }
    let field = |name: &str, offset: u32| PackedElementField {
        name: name.into(),
        offset,
        r#type: NumericType::Float32 as i32,
    };
    PointCloud {
        timestamp: Some(timestamp(unix_ns)),
        frame_id: frame.into(),
        pose: Some(pose(&Pose::IDENTITY)),
        point_stride: POINT_STRIDE as u32,
        fields: vec![field("x", 0), field("y", 4), field("z", 8)],
        data: Bytes::from(data),
    }
}

/// A recorded cloud's points back as (x, y, z), when its layout is the one
/// [`cloud`] writes.
pub fn cloud_points(cloud: &PointCloud) -> Result<Vec<[f32; 3]>, String> {
    let xyz = ["x", "y", "z"].map(|n| cloud.fields.iter().find(|f| f.name == n));
    let offsets = match xyz {
        [Some(x), Some(y), Some(z)]
            if [x, y, z]
                .iter()
                .all(|f| f.r#type == NumericType::Float32 as i32) =>
        {
            [x.offset, y.offset, z.offset].map(|o| o as usize)
        }
        _ => return Err("the cloud has no float32 x, y and z fields".into()),
    };
    let stride = cloud.point_stride as usize;
    if stride < 4 || offsets.iter().any(|&o| o + 4 > stride) {
        return Err(format!(
            "point stride {stride} does not hold the fields at offsets {offsets:?}"
        ));
    }
    if !cloud.data.len().is_multiple_of(stride) {
        return Err(format!(
            "{} bytes of data are not a whole number of {stride}-byte points",
            cloud.data.len()
        ));
    }
    let f = |b: &[u8], o: usize| f32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]);
    Ok(cloud
        .data
        .chunks_exact(stride)
        .map(|b| offsets.map(|o| f(b, o)))
        .collect())
}

/// An RGBA colour, components in 0..=1.
pub fn color(r: f64, g: f64, b: f64, a: f64) -> Color {
    Color { r, g, b, a }
}

/// A grasp's colour by its quality: red at 0 degrees, through yellow, to
/// green at the threshold and above.
pub fn quality_color(quality_deg: f64, threshold_deg: f64) -> Color {
    let t = (quality_deg / threshold_deg.max(1e-9)).clamp(0.0, 1.0);
    let (r, g) = if t < 0.5 {
        (1.0, 2.0 * t)
    } else {
        (2.0 * (1.0 - t), 1.0)
    };
    color(r, g, 0.0, 0.8)
}

/// A box of `size` metres at `at` (in the entity's frame).
pub fn cube(at: FoxPose, size: [f64; 3], c: Color) -> CubePrimitive {
    let [x, y, z] = size;
    CubePrimitive {
        pose: Some(at),
        size: Some(Vector3 { x, y, z }),
        color: Some(c),
    }
}

/// An entity in the world frame, replaced by the next with the same id.
pub fn entity(id: String, unix_ns: u64) -> SceneEntity {
    SceneEntity {
        timestamp: Some(timestamp(unix_ns)),
        frame_id: WORLD.into(),
        id,
        ..Default::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cloud_reads_back_as_written() {
        let pts = [Point::new(1.0, -2.0, 3.5), Point::new(0.0, 0.25, -1.0)];
        let c = cloud("camera", 5, pts.iter().copied());
        assert_eq!(c.data.len(), 2 * POINT_STRIDE);
        let back = cloud_points(&c).unwrap();
        assert_eq!(back, vec![[1.0, -2.0, 3.5], [0.0, 0.25, -1.0]]);
        let mut odd = c.clone();
        odd.data = Bytes::from(vec![0u8; 13]);
        assert!(cloud_points(&odd).unwrap_err().contains("whole number"));
    }

    #[test]
    fn quality_colours_run_red_to_green() {
        let red = quality_color(0.0, 150.0);
        let green = quality_color(170.0, 150.0);
        assert_eq!((red.r, red.g), (1.0, 0.0));
        assert_eq!((green.r, green.g), (0.0, 1.0));
    }
}
