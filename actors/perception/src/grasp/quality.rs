//! The antipodal quality of a contact pair (docs/method.md section 6): the 3D
//! gradient-angle metric. With d the unit vector from p_i to p_j, a_i the
//! angle between the outward normal n_i and -d and a_j the angle between n_j
//! and d (both 0 for a perfect antipodal pair), q = 180 - (a_i + a_j) degrees,
//! clipped at 0.

use nalgebra::{Point3, Vector3};

/// The quality, degrees in [0, 180], of contacts `pi` and `pj` with outward unit normals
/// `ni` and `nj` (0 when the points coincide).
pub fn quality(pi: &Point3<f32>, ni: &Vector3<f32>, pj: &Point3<f32>, nj: &Vector3<f32>) -> f32 {
    let d = pj - pi;
    let len = d.norm();
    if len < 1e-9 {
        return 0.0;
    }
    let d = d / len;
    let ai = ni.dot(&(-d)).clamp(-1.0, 1.0).acos().to_degrees();
    let aj = nj.dot(&d).clamp(-1.0, 1.0).acos().to_degrees();
    (180.0 - (ai + aj)).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn opposite_faces_are_perfect_and_one_face_is_zero() {
        // Opposite faces of a 5 cm box: normals point outward, away from each other.
        let (a, b) = (
            Point3::new(-0.025, 0.0, 0.02),
            Point3::new(0.025, 0.0, 0.02),
        );
        let q = quality(
            &a,
            &Vector3::new(-1.0, 0.0, 0.0),
            &b,
            &Vector3::new(1.0, 0.0, 0.0),
        );
        assert!(q > 170.0, "{q}");
        // Two points on one face: normals both up, perpendicular to d -> 180 - 180 = 0.
        let (c, d) = (Point3::new(0.0, 0.0, 0.05), Point3::new(0.02, 0.0, 0.05));
        assert_eq!(quality(&c, &Vector3::z(), &d, &Vector3::z()), 0.0);
        // Normals pointing inward (squeezing toward each other from inside) are the worst.
        assert_eq!(
            quality(
                &a,
                &Vector3::new(1.0, 0.0, 0.0),
                &b,
                &Vector3::new(-1.0, 0.0, 0.0)
            ),
            0.0
        );
    }
}
