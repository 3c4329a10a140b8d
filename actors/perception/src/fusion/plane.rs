//! The table: the dominant plane by RANSAC, refined by least squares.

use crate::P3;
use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use serde::{Deserialize, Serialize};

/// A plane n . p + d = 0 with unit normal `n` pointing up (toward the camera side).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Plane {
    /// Unit normal (x, y, z), pointing up.
    pub normal: [f32; 3],
    /// Offset, metres: n . p + d is the height of p above the plane.
    pub d: f32,
}

impl Plane {
    /// The normal as a vector.
    pub fn n(&self) -> Vector3<f32> {
        Vector3::from(self.normal)
    }

    /// Signed height of `p` above the plane.
    pub fn height(&self, p: &P3) -> f32 {
        self.n().dot(&p.coords) + self.d
    }

    /// Angle between the two planes' normals, degrees in [0, 180].
    pub fn angle_to_deg(&self, other: &Plane) -> f32 {
        self.n()
            .dot(&other.n())
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees()
    }
}

/// A tiny deterministic generator, so the plane fit is reproducible.
struct Lcg(u64);

impl Lcg {
    fn below(&mut self, n: usize) -> usize {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 33) as usize) % n.max(1)
    }
}

/// Least-squares plane through points (smallest eigenvector of their covariance).
pub fn fit(points: &[P3]) -> Option<Plane> {
    if points.len() < 3 {
        return None;
    }
    let n = points.len() as f32;
    let c = points.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n;
    let mut cov = Matrix3::zeros();
    for p in points {
        let d = p.coords - c;
        cov += d * d.transpose();
    }
    let eig = SymmetricEigen::new(cov);
    let i = eig.eigenvalues.imin();
    let mut normal = eig.eigenvectors.column(i).into_owned();
    if normal.z < 0.0 {
        normal = -normal;
    }
    Some(Plane {
        normal: normal.into(),
        d: -normal.dot(&c),
    })
}

/// RANSAC: the plane with the most points within `band` (half-width,
/// metres), among planes through random point triples whose normal is within
/// `max_tilt_deg` of `up`; then refined by least squares on its inliers.
pub fn ransac(
    points: &[P3],
    band: f32,
    iterations: usize,
    up: &Vector3<f32>,
    max_tilt_deg: f32,
    seed: u64,
) -> Option<Plane> {
    if points.len() < 3 {
        return None;
    }
    let mut rng = Lcg(seed ^ 0x9e37_79b9);
    let cos_tilt = max_tilt_deg.to_radians().cos();
    // Hypotheses are scored on an even subsample of at most 1500 points;
    // the winner is then refined on all of its inliers.
    let stride = points.len().div_ceil(1500).max(1);
    let sample: Vec<P3> = points.iter().step_by(stride).copied().collect();
    let mut best: Option<(usize, Plane)> = None;
    for _ in 0..iterations {
        let (a, b, c) = (
            points[rng.below(points.len())],
            points[rng.below(points.len())],
            points[rng.below(points.len())],
        );
        let n = (b - a).cross(&(c - a));
        let len = n.norm();
        if len < 1e-9 {
            continue;
        }
        let mut n = n / len;
        if n.dot(up) < 0.0 {
            n = -n;
        }
        if n.dot(up) < cos_tilt {
            continue;
        }
        let plane = Plane {
            normal: n.into(),
            d: -n.dot(&a.coords),
        };
        let inliers = sample
            .iter()
            .filter(|p| plane.height(p).abs() <= band)
            .count();
        if best.is_none_or(|(k, _)| inliers > k) {
            best = Some((inliers, plane));
        }
    }
    let (_, plane) = best?;
    let inliers: Vec<P3> = points
        .iter()
        .filter(|p| plane.height(p).abs() <= band)
        .copied()
        .collect();
    let refined = fit(&inliers)?;
    Some(refined)
}
