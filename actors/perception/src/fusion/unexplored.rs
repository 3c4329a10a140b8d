//! The unexplored region (docs/method.md section 5): virtual points on a grid in a
//! box around the object, removed once a camera has shown them free or on a
//! surface. What remains is hidden behind the object or never seen.

use super::{DepthView, Plane};
use crate::P3;

/// Does this view show `p` to be free space or on a surface? It must project
/// inside the image, lie within the camera's range, and the measured depth at
/// its pixel must reach at least its own depth minus `tolerance` (the ray got
/// to it or past it). A pixel without a return counts as a ray that went past.
pub fn seen(
    view: &DepthView,
    inverse_pose: &nalgebra::Isometry3<f32>,
    p: &P3,
    tolerance: f32,
) -> bool {
    let c = inverse_pose * p;
    if c.z < view.min_range_m || c.z > view.max_range_m {
        return false;
    }
    let u = view.fx * c.x / c.z + view.cx;
    let v = view.fy * c.y / c.z + view.cy;
    if u < 0.0 || v < 0.0 || u >= view.width as f32 || v >= view.height as f32 {
        return false;
    }
    let measured = view.depth[v as usize * view.width as usize + u as usize];
    measured == 0.0 || measured >= c.z - tolerance
}

/// Fills a box of `size` (x, y, z) resting on `plane`, centred (in x, y) on
/// `centre`, with points every `spacing`.
pub fn fill(centre: &P3, plane: &Plane, size: [f32; 3], spacing: f32) -> Vec<P3> {
    let n = plane.n();
    let count = |s: f32| ((s / spacing).floor() as i32).max(1);
    let (nx, ny, nz) = (count(size[0]), count(size[1]), count(size[2]));
    let mut out = Vec::with_capacity((nx * ny * nz) as usize);
    for i in 0..nx {
        let x = centre.x - size[0] / 2.0 + (i as f32 + 0.5) * spacing;
        for j in 0..ny {
            let y = centre.y - size[1] / 2.0 + (j as f32 + 0.5) * spacing;
            // Table height under (x, y) from the plane equation.
            let z0 = if n.z.abs() > 1e-6 {
                -(plane.d + n.x * x + n.y * y) / n.z
            } else {
                0.0
            };
            for k in 0..nz {
                out.push(P3::new(x, y, z0 + (k as f32 + 0.5) * spacing));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Point3, Vector3};

    #[test]
    fn in_front_removed_behind_kept_outside_frustum_kept() {
        // Camera at the origin looking along +z (world = camera frame); every
        // pixel measures a wall 1 m away.
        let (w, h) = (64u32, 48u32);
        let depth = vec![1.0f32; (w * h) as usize];
        let view = DepthView {
            width: w,
            height: h,
            fx: 50.0,
            fy: 50.0,
            cx: 32.0,
            cy: 24.0,
            depth: &depth,
            camera_pose: Isometry3::identity(),
            min_range_m: 0.2,
            max_range_m: 3.0,
        };
        let inv = Isometry3::<f32>::identity();
        let tol = 0.0075;
        assert!(
            seen(&view, &inv, &Point3::new(0.0, 0.0, 0.5), tol),
            "in front of the wall: free"
        );
        assert!(
            seen(&view, &inv, &Point3::new(0.0, 0.0, 1.005), tol),
            "on the wall: seen"
        );
        assert!(
            !seen(&view, &inv, &Point3::new(0.0, 0.0, 1.2), tol),
            "behind the wall: hidden"
        );
        assert!(
            !seen(&view, &inv, &Point3::new(5.0, 0.0, 0.5), tol),
            "outside the frustum"
        );
        assert!(
            !seen(&view, &inv, &Point3::new(0.0, 0.0, 0.1), tol),
            "closer than the minimum range"
        );
        let _ = Vector3::<f32>::zeros();
    }

    #[test]
    fn fill_rests_on_the_plane() {
        let plane = Plane {
            normal: [0.0, 0.0, 1.0],
            d: -0.01,
        };
        let pts = fill(&Point3::new(0.1, 0.0, 0.0), &plane, [0.25; 3], 0.0075);
        assert_eq!(pts.len(), 33 * 33 * 33);
        let zmin = pts.iter().map(|p| p.z).fold(f32::MAX, f32::min);
        assert!((zmin - (0.01 + 0.00375)).abs() < 1e-6);
        let xmax = pts.iter().map(|p| p.x).fold(f32::MIN, f32::max);
        assert!(xmax <= 0.1 + 0.125);
    }
}
