//! What can go wrong in the scene crate: a mesh refused, a camera misconfigured,
//! an object not found or not graspable, a cloud not written.

use crate::mesh::MeshError;
use std::path::PathBuf;

/// A scene error, naming the object, file or field it concerns.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// A mesh file or built mesh was refused.
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// A camera parameter is outside what a depth camera can be.
    #[error("camera: {field} = {value}: {rule}")]
    Camera {
        /// The parameter's name.
        field: &'static str,
        /// Its value as given.
        value: String,
        /// The rule it breaks.
        rule: &'static str,
    },
    /// parry refused the object's triangles.
    #[error("building the object's BVH: {0}")]
    Bvh(#[from] parry3d::shape::TriMeshBuilderError),
    /// An object name that is neither built in nor a mesh file.
    #[error("unknown object `{spec}`: use a built-in name ({known}) or a mesh file such as mug.obj@0.05")]
    UnknownObject {
        /// What was asked for.
        spec: String,
        /// The built-in names, comma-separated.
        known: String,
    },
    /// A mesh spec whose `@scale` is not a number.
    #[error("object `{spec}`: scale `{scale}` is not a number")]
    BadScale {
        /// What was asked for.
        spec: String,
        /// The scale as written.
        scale: String,
    },
    /// No rest of the object fits between the gripper's fingers.
    #[error("object `{object}` cannot be grasped by an {gripper_mm:.0} mm gripper in any rest (its narrowest convex part is {narrowest_mm:.0} mm across in any rest and yaw)")]
    Ungraspable {
        /// The object's name.
        object: String,
        /// The gripper's opening.
        gripper_mm: f64,
        /// The least horizontal width of any convex part, over rests and yaws.
        narrowest_mm: f64,
    },
    /// A cloud file name whose extension names no format vantage writes.
    #[error("{}: unknown cloud format `.{extension}`: use .ply or .pcd", path.display())]
    CloudFormat {
        /// The file asked for.
        path: PathBuf,
        /// Its extension.
        extension: String,
    },
    /// Writing a cloud file failed.
    #[error("{}: writing {format}: {source}", path.display())]
    Write {
        /// The file being written.
        path: PathBuf,
        /// `PLY` or `PCD`.
        format: &'static str,
        /// What the writer reported.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}
