//! Between the cores' nalgebra types and the messages' plain arrays.

use crate::ShellError;
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use vantage_perception::{FusionOutput, Plane};
use vantage_scene::objects::{library, ObjectModel};
use vantage_schemas::{Cloud, FusedHeader, Point, Pose};

/// A pose as a message field.
pub fn to_pose(iso: &Isometry3<f64>) -> Pose {
    let q = iso.rotation.quaternion();
    Pose {
        position_m: iso.translation.vector.into(),
        orientation_xyzw: [q.i, q.j, q.k, q.w],
    }
}

/// A checked message's pose (its quaternion is unit: see `Pose::validate`).
pub fn from_pose(p: &Pose) -> Isometry3<f64> {
    let [x, y, z, w] = p.orientation_xyzw;
    Isometry3::from_parts(
        Translation3::from(p.position_m),
        UnitQuaternion::new_unchecked(Quaternion::new(w, x, y, z)),
    )
}

/// The object of a request by its built-in index.
pub fn object_by_id(id: u32) -> Result<ObjectModel, ShellError> {
    library()
        .into_iter()
        .nth(id as usize)
        .ok_or(ShellError::UnknownObject(id))
}

/// A fused message back into the cores' plain data.
pub fn fused_output(fused: &Cloud<'_, FusedHeader>) -> FusionOutput {
    let p3 = |p: &Point| Point3::new(p.x, p.y, p.z);
    let h = fused.header();
    FusionOutput {
        object: fused.object().iter().map(p3).collect(),
        object_normals: fused
            .object_normals()
            .iter()
            .map(|n| Vector3::new(n.x, n.y, n.z))
            .collect(),
        table: fused.table().iter().map(p3).collect(),
        plane: Plane {
            normal: [h.plane[0], h.plane[1], h.plane[2]],
            d: h.plane[3],
        },
        unexplored: fused.unexplored().iter().map(p3).collect(),
        first_centroid: Point3::from(h.first_centroid),
        voxel_size_m: h.voxel_size_m,
        frames: h.frames as usize,
    }
}
