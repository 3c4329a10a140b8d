//! Per-point normals and surface variation from the k nearest neighbours.

use crate::fusion::voxel_grid::SIDE_SPLIT_DEG;
use crate::kdtree::Index;
use crate::P3;
use nalgebra::{Matrix3, SymmetricEigen, Vector3};

/// Normal (unit, oriented as the fused normal `hint[i]`) and surface
/// variation lambda_min / (sum of eigenvalues) of each point, by principal
/// component analysis of its `k` nearest neighbours on the same side: those
/// whose fused normals lie within [`SIDE_SPLIT_DEG`] of the point's. The
/// other face of a wall thinner than the neighbourhood is a separate surface
/// and would otherwise bend the normal and raise the variation of both.
pub fn estimate(
    points: &[P3],
    index: &Index,
    k: usize,
    hint: &[Vector3<f32>],
) -> (Vec<Vector3<f32>>, Vec<f32>) {
    let cos_split = SIDE_SPLIT_DEG.to_radians().cos();
    let mut normals = Vec::with_capacity(points.len());
    let mut variation = Vec::with_capacity(points.len());
    for (i, p) in points.iter().enumerate() {
        // Twice as many candidates, so that a wall's other face, as near as
        // this one, still leaves k of this side.
        let nb: Vec<usize> = index
            .nearest(p, 2 * k)
            .into_iter()
            .filter(|&j| hint[j].dot(&hint[i]) >= cos_split)
            .take(k)
            .collect();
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
        if n.dot(&hint[i]) < 0.0 {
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
        let up = vec![Vector3::z(); pts.len()];
        let (n, var) = estimate(&pts, &idx, 10, &up);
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
        // Each point seen from outside: a fused normal roughly outward
        // (tilted 30 degrees, as a voxel's mean of pixel normals may be).
        let hints: Vec<Vector3<f32>> = pts
            .iter()
            .map(|p| (p.coords.normalize() + Vector3::new(0.577, 0.0, 0.0)).normalize())
            .collect();
        let (n, _) = estimate(&pts, &idx, 10, &hints);
        for (p, v) in pts.iter().zip(&n) {
            let angle = v
                .dot(&p.coords.normalize())
                .clamp(-1.0, 1.0)
                .acos()
                .to_degrees();
            assert!(angle < 5.0, "{angle}");
        }
    }

    #[test]
    fn the_faces_of_a_thin_wall_keep_their_own_normals_and_stay_flat() {
        // A 3 mm wall: two 5 mm grids at x = 0 and x = 3 mm, the outer face
        // fused facing +x, the inner facing -x.
        let mut pts = Vec::new();
        let mut hints = Vec::new();
        for (x, facing) in [(0.003, 1.0), (0.0, -1.0)] {
            for i in -4..=4 {
                for j in -4..=4 {
                    pts.push(Point3::new(x, i as f32 * 0.005, j as f32 * 0.005));
                    hints.push(Vector3::new(facing, 0.0, 0.0));
                }
            }
        }
        let idx = Index::new(&pts);
        let (n, var) = estimate(&pts, &idx, 10, &hints);
        for k in 0..pts.len() {
            assert!(n[k].dot(&hints[k]) > 0.999, "point {k}: {:?}", n[k]);
            assert!(var[k] < 1e-3, "point {k}: variation {}", var[k]);
        }
        // Mixed, as one sheet, the centre point's neighbourhood spans both faces.
        let mixed = vec![Vector3::x(); pts.len()];
        let (_, var) = estimate(&pts, &idx, 10, &mixed);
        assert!(var[40] > 1e-3, "{}", var[40]);
    }
}
