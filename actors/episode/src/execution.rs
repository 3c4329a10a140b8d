//! Rules of grasp execution that the in-process evaluator and the closed
//! loop share, so that both execute an episode's grasp alike.

use nalgebra::Isometry3;

/// Grasps executed at most per episode: the first and two re-plans.
pub const GRASP_ATTEMPTS: usize = 3;

/// Whether a failed attempt moved the object so far that the fused cloud no
/// longer shows it where it is: more than 5 mm or 3 degrees (half a 7.5 mm
/// voxel is within the cloud's own error).
pub fn object_moved(before: &Isometry3<f64>, after: &Isometry3<f64>) -> bool {
    (before.translation.vector - after.translation.vector).norm() > 0.005
        || before.rotation.angle_to(&after.rotation).to_degrees() > 3.0
}
