//! The one place where vantage's nalgebra types meet parry's and rapier's glam
//! types (`glamx`). Everything else in vantage speaks nalgebra.

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use parry3d::math::{Pose, Rotation, Vector};

/// nalgebra vector to a glam vector.
pub fn vec_to_glam(v: &Vector3<f32>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

/// nalgebra point to a glam vector (parry's points are vectors).
pub fn point_to_glam(p: &Point3<f32>) -> Vector {
    Vector::new(p.x, p.y, p.z)
}

/// glam vector to a nalgebra vector.
pub fn vec_from_glam(v: Vector) -> Vector3<f32> {
    Vector3::new(v.x, v.y, v.z)
}

/// glam vector to a nalgebra point.
pub fn point_from_glam(v: Vector) -> Point3<f32> {
    Point3::new(v.x, v.y, v.z)
}

/// nalgebra f64 isometry to a parry/rapier (f32) pose.
pub fn pose_to_glam(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion();
    Pose::from_parts(
        Vector::new(t.x as f32, t.y as f32, t.z as f32),
        Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize(),
    )
}

/// parry/rapier pose to a nalgebra f64 isometry.
pub fn pose_from_glam(pose: &Pose) -> Isometry3<f64> {
    let t = pose.translation;
    let r = pose.rotation;
    Isometry3::from_parts(
        Translation3::new(t.x as f64, t.y as f64, t.z as f64),
        UnitQuaternion::from_quaternion(Quaternion::new(
            r.w as f64, r.x as f64, r.y as f64, r.z as f64,
        )),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn poses_round_trip() {
        let iso = Isometry3::new(Vector3::new(0.1, -0.2, 0.3), Vector3::new(0.3, 0.5, -0.7));
        let back = pose_from_glam(&pose_to_glam(&iso));
        assert!((back.translation.vector - iso.translation.vector).norm() < 1e-6);
        assert!(back.rotation.angle_to(&iso.rotation) < 1e-6);
        let p = Point3::new(0.05f32, 0.0, 0.02);
        let a = iso.cast::<f32>() * p;
        let b = point_from_glam(pose_to_glam(&iso).transform_point(point_to_glam(&p)));
        assert!((a - b).norm() < 1e-6);
    }
}
