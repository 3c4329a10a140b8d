//! Information gain of a view (docs/method.md section 9): how many
//! unexplored points a camera would see, behind a depth buffer of the
//! measured object points (what is known to be solid hides what lies behind
//! it). The information-gain baseline moves to the best view; the encoder
//! can give every direction's count to the policy as part of its state.

use crate::fusion::FusionOutput;
use crate::P3;
use nalgebra::Isometry3;

/// A coarse pinhole camera for counting what a view would reveal: a small
/// image is enough to count, and keeps a direction's count cheap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainCamera {
    /// Columns, pixels (the baseline's 80).
    pub width: usize,
    /// Rows, pixels (the baseline's 60).
    pub height: usize,
    /// Horizontal field of view, degrees.
    pub hfov_deg: f32,
    /// Vertical field of view, degrees.
    pub vfov_deg: f32,
    /// Nearest depth seen, metres.
    pub min_range_m: f32,
    /// Farthest depth seen, metres.
    pub max_range_m: f32,
}

/// An axis-aligned box, world frame, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Region {
    /// Smallest x, y, z.
    pub min: [f32; 3],
    /// Largest x, y, z.
    pub max: [f32; 3],
}

impl Region {
    /// The box around `points` grown by `margin` on every side (None without points).
    fn around(points: &[P3], margin: f32) -> Option<Region> {
        let first = points.first()?;
        let mut r = Region {
            min: [first.x, first.y, first.z],
            max: [first.x, first.y, first.z],
        };
        for p in points {
            for i in 0..3 {
                r.min[i] = r.min[i].min(p[i]);
                r.max[i] = r.max[i].max(p[i]);
            }
        }
        for i in 0..3 {
            r.min[i] -= margin;
            r.max[i] += margin;
        }
        Some(r)
    }

    /// Whether `p` lies inside (borders included).
    fn contains(&self, p: &P3) -> bool {
        (0..3).all(|i| p[i] >= self.min[i] && p[i] <= self.max[i])
    }
}

/// How many of the `unexplored` points a camera at `world_to_camera`
/// would see: in its image and range, and no farther than `tolerance`
/// behind the nearest of the `object` points in the same pixel.
pub fn revealed(
    object: &[P3],
    unexplored: &[P3],
    world_to_camera: &Isometry3<f32>,
    camera: &GainCamera,
    tolerance: f32,
) -> usize {
    let (w, h) = (camera.width, camera.height);
    let fx = w as f32 / 2.0 / (camera.hfov_deg.to_radians() / 2.0).tan();
    let fy = h as f32 / 2.0 / (camera.vfov_deg.to_radians() / 2.0).tan();
    let project = |p: &P3| -> Option<(usize, f32)> {
        let q = world_to_camera * p;
        if q.z < camera.min_range_m || q.z > camera.max_range_m {
            return None;
        }
        let u = (q.x / q.z * fx + w as f32 / 2.0).floor();
        let v = (q.y / q.z * fy + h as f32 / 2.0).floor();
        if u < 0.0 || v < 0.0 || u >= w as f32 || v >= h as f32 {
            return None;
        }
        Some((v as usize * w + u as usize, q.z))
    };
    let mut zbuf = vec![f32::INFINITY; w * h];
    for p in object {
        if let Some((k, z)) = project(p) {
            zbuf[k] = zbuf[k].min(z);
        }
    }
    unexplored
        .iter()
        .filter_map(project)
        .filter(|&(k, z)| z <= zbuf[k] + tolerance)
        .count()
}

/// The views one move away in each of the eight directions, as the encoder
/// needs them for the gains: each camera pose (world into camera), None
/// where the move leaves the workspace.
#[derive(Debug, Clone, PartialEq)]
pub struct NextViews {
    /// Per direction (N, NE, E, ... NW), the camera one move that way.
    pub world_to_camera: [Option<Isometry3<f32>>; 8],
    /// The camera those views are counted with.
    pub camera: GainCamera,
}

/// Each direction's count of the unexplored points near the object (within
/// `margin` of the object cloud's box: where its hidden faces can be, not
/// the free space at the unexplored box's edges), as a share of the largest
/// count among the eight (0 where its move leaves the workspace, all 0 when
/// no view reveals anything): relative, so that a large object's counts and
/// a small one's read alike.
pub fn gains(fused: &FusionOutput, next: &NextViews, margin: f32) -> [f32; 8] {
    let tolerance = fused.voxel_size_m;
    let Some(box_) = Region::around(&fused.object, margin) else {
        return [0.0; 8];
    };
    // Filtered once, counted from eight views.
    let near: Vec<P3> = fused
        .unexplored
        .iter()
        .copied()
        .filter(|p| box_.contains(p))
        .collect();
    let count = |p: &Isometry3<f32>| revealed(&fused.object, &near, p, &next.camera, tolerance);
    let counts = next
        .world_to_camera
        .map(|pose| pose.as_ref().map_or(0, count));
    let most = counts.iter().copied().max().unwrap_or(0);
    counts.map(|n| {
        if most == 0 {
            0.0
        } else {
            n as f32 / most as f32
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Point3, Translation3, UnitQuaternion, Vector3};

    fn camera() -> GainCamera {
        GainCamera {
            width: 80,
            height: 60,
            hfov_deg: 58.0,
            vfov_deg: 45.0,
            min_range_m: 0.1,
            max_range_m: 2.0,
        }
    }

    /// A camera at `eye` on the x axis looking along -x or +x at the origin.
    fn looking_at_origin_from(x: f32) -> Isometry3<f32> {
        // Camera z forward towards the origin, y down (world -z).
        let forward = Vector3::new(-x.signum(), 0.0, 0.0);
        let down = -Vector3::z();
        let right = down.cross(&forward);
        let m = nalgebra::Matrix3::from_columns(&[right, down, forward]);
        let rot = UnitQuaternion::from_matrix(&m);
        Isometry3::from_parts(Translation3::new(x, 0.0, 0.0), rot).inverse()
    }

    #[test]
    fn a_wall_hides_what_lies_behind_it_and_a_view_from_behind_sees_it() {
        // A wall of object points at x = 0 and unexplored points 5 cm
        // beyond it (x = -0.05): from +x they are hidden, from -x in view.
        let mut wall = Vec::new();
        let mut hidden = Vec::new();
        for i in -10..=10 {
            for j in -10..=10 {
                let (y, z) = (i as f32 * 0.005, j as f32 * 0.005);
                wall.push(Point3::new(0.0, y, z));
                hidden.push(Point3::new(-0.05, y, z));
            }
        }
        let f = FusionOutput::of(wall, hidden);
        let seen = |from: f32| {
            let pose = looking_at_origin_from(from);
            revealed(&f.object, &f.unexplored, &pose, &camera(), 0.0075)
        };
        let (front, back) = (seen(0.4), seen(-0.4));
        assert!(front < 20, "the wall hides them: {front}");
        assert!(back > 300, "seen from behind: {back}");

        let next = NextViews {
            world_to_camera: [
                Some(looking_at_origin_from(0.4)),
                Some(looking_at_origin_from(-0.4)),
                None,
                None,
                None,
                None,
                None,
                None,
            ],
            camera: camera(),
        };
        let g = gains(&f, &next, 0.06);
        assert_eq!(g[1], 1.0);
        assert!(g[0] < 0.1);
        assert!(g[2..].iter().all(|&x| x == 0.0));
        let empty = FusionOutput::of(Vec::new(), Vec::new());
        assert_eq!(gains(&empty, &next, 0.06), [0.0; 8]);
        // The hidden points lie 5 cm behind the wall: a 4 cm margin leaves
        // them out of the count, so nothing is revealed anywhere.
        assert_eq!(gains(&f, &next, 0.04), [0.0; 8]);
        let near = Region::around(&f.object, 0.04).unwrap();
        assert!(f.unexplored.iter().all(|p| !near.contains(p)));
        assert!(Region::around(&f.object, 0.06)
            .unwrap()
            .contains(&f.unexplored[0]));
    }
}
