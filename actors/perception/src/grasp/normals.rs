//! Per-point normals and surface variation from the k nearest neighbours.

use crate::kdtree::Index;
use crate::P3;
use nalgebra::{Matrix3, SymmetricEigen, Vector3};

/// Normal (unit, oriented toward `toward[i]`) and surface variation
/// lambda_min / (sum of eigenvalues) of each point, by principal component
/// analysis of its `k` nearest neighbours.
pub fn estimate(
    points: &[P3],
    index: &Index,
    k: usize,
    toward: &[P3],
) -> (Vec<Vector3<f32>>, Vec<f32>) {
    let mut normals = Vec::with_capacity(points.len());
    let mut variation = Vec::with_capacity(points.len());
    for (i, p) in points.iter().enumerate() {
        let nb = index.nearest(p, k);
        let c = nb
            .iter()
            .fold(Vector3::zeros(), |a, &j| a + points[j].coords)
            / nb.len().max(1) as f32;
        let mut cov = Matrix3::zeros();
        for &j in &nb {
            let d = points[j].coords - c;
            cov += d * d.transpose();
        }
        let eig = SymmetricEigen::new(cov);
        let m = eig.eigenvalues.imin();
        let mut n: Vector3<f32> = eig.eigenvectors.column(m).into_owned();
        if n.dot(&(toward[i] - p)) < 0.0 {
            n = -n;
        }
        let sum = eig.eigenvalues.sum();
        normals.push(n);
        variation.push(if sum > 0.0 {
            eig.eigenvalues[m].max(0.0) / sum
        } else {
            0.0
        });
    }
    (normals, variation)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    #[test]
    fn box_face_normals_point_out_of_the_face() {
        // The top face of a box: a 10 mm grid at z = 0.05; the camera above.
        let mut pts = Vec::new();
        for i in -5..=5 {
            for j in -5..=5 {
                pts.push(Point3::new(i as f32 * 0.01, j as f32 * 0.01, 0.05));
            }
        }
        let idx = Index::new(&pts);
        let eye = vec![Point3::new(0.1, 0.0, 0.6); pts.len()];
        let (n, var) = estimate(&pts, &idx, 10, &eye);
        for (k, v) in n.iter().enumerate() {
            let angle = v.dot(&Vector3::z()).clamp(-1.0, 1.0).acos().to_degrees();
            assert!(angle < 5.0, "point {k}: {angle} degrees off");
            assert!(var[k] < 1e-3);
        }
    }

    #[test]
    fn sphere_normals_are_radial() {
        // A 5 cm sphere sampled evenly (Fibonacci lattice, ~7 mm apart, like a cloud on the 7.5 mm voxel grid).
        let r = 0.05;
        let n = 600;
        let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
        let pts: Vec<P3> = (0..n)
            .map(|i| {
                let z = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
                let rho = (1.0 - z * z).sqrt();
                let a = golden * i as f32;
                Point3::new(r * rho * a.cos(), r * rho * a.sin(), r * z)
            })
            .collect();
        let idx = Index::new(&pts);
        // Each point seen from outside, along its radius.
        let eyes: Vec<P3> = pts.iter().map(|p| P3::from(p.coords * 10.0)).collect();
        let (n, _) = estimate(&pts, &idx, 10, &eyes);
        for (p, v) in pts.iter().zip(&n) {
            let angle = v
                .dot(&p.coords.normalize())
                .clamp(-1.0, 1.0)
                .acos()
                .to_degrees();
            assert!(angle < 5.0, "{angle}");
        }
    }
}
