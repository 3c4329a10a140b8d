//! Antipodal grasp synthesis (docs/method.md section 6): normals from the k nearest
//! neighbours, candidate pairs within the gripper's width found through the
//! kd-tree, the antipodal quality, contact patch and curvature checks, and the
//! gripper's collision check over sampled approach directions.

pub mod collision;
pub mod normals;
pub mod plan;
pub mod quality;

pub use collision::{Collision, GripperModel, Obstacles};
pub use plan::{
    estimate_mass, plan, plan_unchecked, same_contacts, HoldModel, MassEstimate, PlannedGrasp,
};

use crate::fusion::FusionOutput;
use crate::kdtree::Index;
use crate::P3;
use nalgebra::{
    Isometry3, Matrix3, Rotation3, SymmetricEigen, Translation3, UnitQuaternion, Vector3,
};
use serde::{Deserialize, Serialize};
use std::fmt;

/// Grasp synthesis settings; defaults are docs/method.md's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GraspConfig {
    /// Voxel size, metres (default 7.5 mm, as fusion's): the grid of the
    /// planner's mass estimate. Pairs thinner than two of the cloud's own
    /// voxels (`FusionOutput::voxel_size_m`) are judged at the contact across.
    pub voxel_size_m: f32,
    /// Nearest object points whose PCA gives each normal (default 10).
    pub normal_neighbours: usize,
    /// Shortest distance between a pair's contacts, metres (default 5 mm).
    pub min_width_m: f32,
    /// Longest distance between a pair's contacts: the gripper's opening, metres (default 80 mm).
    pub max_gripper_width_m: f32,
    /// Quality at or above which a pair is good, degrees (default 150).
    pub quality_threshold_deg: f32,
    /// A contact needs this many object points within `patch_radius_m`...
    pub patch_min_points: usize,
    /// Radius of the contact patch, metres (default 10 mm).
    pub patch_radius_m: f32,
    /// ...and a surface variation below this.
    pub max_surface_variation: f32,
    /// Approach directions tried around the closing axis (default 12; none from below the table).
    pub approach_samples: usize,
    /// Fewer object points than this: no synthesis.
    pub min_points: usize,
    /// At most this many pairs go through the collision check, best first.
    pub max_pairs_checked: usize,
    /// The gripper's geometry, for the collision check.
    pub gripper: GripperModel,
    /// What planning a grasp for execution assumes (grip, friction, density).
    pub hold: HoldModel,
}

impl Default for GraspConfig {
    fn default() -> Self {
        Self {
            voxel_size_m: 0.0075,
            normal_neighbours: 10,
            min_width_m: 0.002,
            max_gripper_width_m: 0.080,
            quality_threshold_deg: 150.0,
            patch_min_points: 5,
            patch_radius_m: 0.010,
            max_surface_variation: 0.05,
            approach_samples: 12,
            min_points: 20,
            max_pairs_checked: 400,
            gripper: GripperModel::default(),
            hold: HoldModel::default(),
        }
    }
}

/// A good grasp.
#[derive(Debug, Clone, PartialEq)]
pub struct Grasp {
    /// Antipodal quality of the pair, degrees, at least `quality_threshold_deg`.
    pub quality_deg: f32,
    /// The two contact points, world frame.
    pub contacts: [P3; 2],
    /// Gripper frame into world: x closing axis, z approach, origin between the contacts.
    pub pose: Isometry3<f32>,
    /// Distance between the contacts, metres.
    pub width_m: f32,
    /// Pairs at or above the threshold.
    pub candidates: usize,
    /// Pairs collision-checked, best first, up to and including this one.
    pub checked: usize,
}

/// Why there is no good grasp.
#[derive(Debug, Clone, PartialEq)]
pub enum GraspError {
    /// The object cloud has fewer points than `min_points`.
    TooFewPoints {
        /// Object points in the cloud.
        points: usize,
        /// The least synthesis needs (`min_points`).
        needed: usize,
    },
    /// No pair of valid contacts reached the threshold.
    NoPairAboveThreshold {
        /// Best quality of any pair, degrees.
        best_quality_deg: f32,
        /// The threshold, degrees.
        threshold_deg: f32,
    },
    /// Every good pair checked collided in all its approach directions.
    AllCollided {
        /// Good pairs found.
        candidates: usize,
        /// Good pairs collision-checked (at most `max_pairs_checked`).
        checked: usize,
        /// Quality of the best good pair, degrees.
        best_quality_deg: f32,
    },
}

impl GraspError {
    /// The best quality seen, for reports (0 when there were too few points).
    pub fn best_quality(&self) -> f32 {
        match self {
            GraspError::TooFewPoints { .. } => 0.0,
            GraspError::NoPairAboveThreshold {
                best_quality_deg, ..
            }
            | GraspError::AllCollided {
                best_quality_deg, ..
            } => *best_quality_deg,
        }
    }
}

impl fmt::Display for GraspError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GraspError::TooFewPoints { points, needed } => {
                write!(f, "too few points: {points} object points, at least {needed} needed")
            }
            GraspError::NoPairAboveThreshold {
                best_quality_deg,
                threshold_deg,
            } => write!(f, "no pair above threshold: best quality {best_quality_deg:.1} < {threshold_deg:.0}"),
            GraspError::AllCollided {
                candidates,
                checked,
                ..
            } => write!(f, "all collided: {checked} of {candidates} good pairs checked, every gripper pose collides"),
        }
    }
}

impl std::error::Error for GraspError {}

/// The object's major axis: the principal direction of its points.
pub(crate) fn major_axis(points: &[P3]) -> Vector3<f32> {
    let c = points.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / points.len().max(1) as f32;
    let mut cov = Matrix3::zeros();
    for p in points {
        let d = p.coords - c;
        cov += d * d.transpose();
    }
    let eig = SymmetricEigen::new(cov);
    eig.eigenvectors.column(eig.eigenvalues.imax()).into_owned()
}

/// The pairs of a cloud that reach the quality threshold, best first, with
/// what the collision checks need.
pub(crate) struct Pairs<'a> {
    /// The fused cloud.
    pub fused: &'a FusionOutput,
    /// kd-tree over the object points.
    pub index: Index,
    /// Pairs at or above the threshold, best first.
    pub good: Vec<GoodPair>,
}

/// A pair of contacts at or above the quality threshold.
#[derive(Debug, Clone, Copy)]
pub(crate) struct GoodPair {
    /// Antipodal quality, degrees.
    pub quality: f32,
    /// The contacts: object point i, and object point j or, for a thin
    /// pair, the point across from i on j's face.
    pub contacts: [P3; 2],
    i: usize,
    j: usize,
}

/// Where a finger closing from `a` meets the face of `b` (normal `nb`): `a`
/// moved along `nb` onto the plane of that face, if that point lies within
/// `tolerance` of `b` on it.
///
/// A voxel grid samples a wall's two faces at points that need not lie
/// straight across from each other; across a wall as thin as a voxel the
/// line between two such samples leans by up to tens of degrees, though a
/// parallel-jaw gripper closing on the two flat faces meets neither at an
/// angle. Judged at the contact across, the pair's quality is the angle
/// between the faces, as for a thick object, whose samples lean little.
fn across(a: &P3, b: &P3, nb: &Vector3<f32>, tolerance: f32) -> Option<P3> {
    let depth = (a - b).dot(nb);
    let onto = a - nb * depth;
    ((onto - b).norm() <= tolerance).then_some(onto)
}

/// Normals, contact checks and the antipodal pair search (docs/method.md
/// section 6): every pair within the gripper's width whose quality reaches
/// the threshold. A pair less than two voxels apart is judged at the
/// contact across from its first point ([`across`]), within half a voxel
/// of its second.
pub(crate) fn good_pairs<'a>(
    fused: &'a FusionOutput,
    config: &GraspConfig,
) -> Result<Pairs<'a>, GraspError> {
    let pts = &fused.object;
    if pts.len() < config.min_points {
        return Err(GraspError::TooFewPoints {
            points: pts.len(),
            needed: config.min_points,
        });
    }
    let index = Index::new(pts);
    let (normals, variation) =
        normals::estimate(pts, &index, config.normal_neighbours, &fused.object_normals);
    // Contact checks: enough material around, and flat enough for a pad.
    let contact_ok: Vec<bool> = (0..pts.len())
        .map(|i| {
            variation[i] < config.max_surface_variation
                && index.within(&pts[i], config.patch_radius_m).len() >= config.patch_min_points
        })
        .collect();
    // a_i + a_j is at least the angle between n_i and -n_j, so a pair can
    // only reach quality q if n_i . n_j <= -cos(180 - q). Pairs that can beat
    // neither the threshold nor the best quality so far are skipped before
    // the two arc cosines; the best quality is still exact (labelling uses it).
    let threshold = config.quality_threshold_deg;
    let mut best = 0.0f32;
    // The cloud's own voxel, not a setting of ours that could differ from it.
    let voxel = fused.voxel_size_m;
    let thin = 2.0 * voxel;
    let mut good: Vec<GoodPair> = Vec::new();
    for i in 0..pts.len() {
        if !contact_ok[i] {
            continue;
        }
        for j in index.within(&pts[i], config.max_gripper_width_m) {
            if j <= i || !contact_ok[j] {
                continue;
            }
            let w = (pts[j] - pts[i]).norm();
            if w < config.min_width_m || w > config.max_gripper_width_m {
                continue;
            }
            let needed = best.min(threshold);
            if normals[i].dot(&normals[j]) > -(180.0 - needed).to_radians().cos() {
                continue;
            }
            let (a, na, nb) = (pts[i], &normals[i], &normals[j]);
            let mut b = pts[j];
            if w < thin {
                match across(&a, &b, nb, voxel / 2.0) {
                    Some(onto) if (onto - a).norm() >= config.min_width_m => b = onto,
                    _ => continue,
                }
            }
            let q = quality::quality(&a, na, &b, nb);
            best = best.max(q);
            if q >= threshold {
                good.push(GoodPair {
                    quality: q,
                    contacts: [a, b],
                    i,
                    j,
                });
            }
        }
    }
    if good.is_empty() {
        return Err(GraspError::NoPairAboveThreshold {
            best_quality_deg: best,
            threshold_deg: threshold,
        });
    }
    good.sort_by(|a, b| {
        b.quality
            .total_cmp(&a.quality)
            .then(a.i.cmp(&b.i))
            .then(a.j.cmp(&b.j))
    });
    Ok(Pairs { fused, index, good })
}

/// The gripper pose of approach sample `k` of `approach_samples` around the
/// closing axis from `a` to `b`, or `None` for one from under the table.
pub(crate) fn approach_pose(
    a: &P3,
    b: &P3,
    k: usize,
    config: &GraspConfig,
    up: &Vector3<f32>,
) -> Option<Isometry3<f32>> {
    let x = (b - a).normalize();
    let mid = nalgebra::center(a, b);
    // Two unit vectors perpendicular to the closing axis.
    let helper = if x.z.abs() < 0.9 {
        Vector3::z()
    } else {
        Vector3::x()
    };
    let e1 = x.cross(&helper).normalize();
    let e2 = x.cross(&e1);
    let t = k as f32 / config.approach_samples as f32 * std::f32::consts::TAU;
    let z = e1 * t.cos() + e2 * t.sin();
    if z.dot(up) > 1e-3 {
        return None; // from under the table
    }
    let y = z.cross(&x);
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
        Matrix3::from_columns(&[x, y, z]),
    ));
    Some(Isometry3::from_parts(Translation3::from(mid.coords), rot))
}

impl Pairs<'_> {
    /// The clouds the gripper is checked against.
    pub(crate) fn with_obstacles<T>(&self, f: impl FnOnce(&Obstacles) -> T) -> T {
        let fused = self.fused;
        let table_index = Index::new(&fused.table);
        let unexplored_index = Index::new(&fused.unexplored);
        f(&Obstacles {
            object: &fused.object,
            object_index: &self.index,
            table: &fused.table,
            table_index: &table_index,
            unexplored: &fused.unexplored,
            unexplored_index: &unexplored_index,
            plane: &fused.plane,
        })
    }
}

/// Synthesises the best collision-free antipodal grasp on a fused cloud.
pub fn synthesize(fused: &FusionOutput, config: &GraspConfig) -> Result<Grasp, GraspError> {
    let pairs = good_pairs(fused, config)?;
    let pts = &fused.object;
    let up = fused.plane.n();
    let major = major_axis(pts);
    let good = &pairs.good;
    pairs.with_obstacles(|obstacles| {
        let mut checked = 0;
        for pair in good.iter().take(config.max_pairs_checked) {
            checked += 1;
            let (q, [a, b]) = (pair.quality, pair.contacts);
            let width = (b - a).norm();
            let mid = nalgebra::center(&a, &b);
            let nearby = config.gripper.nearby(&mid, width, obstacles);
            let mut choice: Option<(f32, f32, Isometry3<f32>)> = None;
            for k in 0..config.approach_samples {
                let Some(pose) = approach_pose(&a, &b, k, config, &up) else {
                    continue;
                };
                if config
                    .gripper
                    .check_nearby(&pose, width, &fused.plane, &nearby)
                    .is_ok()
                {
                    let z = pose.rotation * Vector3::z();
                    // Most perpendicular to the major axis; then the most from above.
                    let key = (z.dot(&major).abs(), z.dot(&up));
                    if choice.is_none_or(|(m, u, _)| {
                        key.0 < m - 1e-4 || ((key.0 - m).abs() <= 1e-4 && key.1 < u)
                    }) {
                        choice = Some((key.0, key.1, pose));
                    }
                }
            }
            if let Some((_, _, pose)) = choice {
                return Ok(Grasp {
                    quality_deg: q,
                    contacts: [a, b],
                    pose,
                    width_m: width,
                    candidates: good.len(),
                    checked,
                });
            }
        }
        Err(GraspError::AllCollided {
            candidates: good.len(),
            checked,
            best_quality_deg: good[0].quality,
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fusion::Plane;

    /// A 3 mm wall as fusion leaves it: its outer face (x = 3 mm, facing +x)
    /// and inner face (x = 0, facing -x) sampled on 7.5 mm grids offset from
    /// each other by `shift` along y and z.
    fn wall(shift: [f32; 2]) -> FusionOutput {
        let (mut object, mut object_normals) = (Vec::new(), Vec::new());
        for (x, facing, offset) in [(0.003, 1.0, [0.0; 2]), (0.0, -1.0, shift)] {
            for i in -4..=4 {
                for j in 0..9 {
                    let y = i as f32 * 0.0075 + offset[0];
                    let z = 0.02 + j as f32 * 0.0075 + offset[1];
                    object.push(P3::new(x, y, z));
                    object_normals.push(Vector3::new(facing, 0.0, 0.0));
                }
            }
        }
        FusionOutput {
            object,
            object_normals,
            table: vec![],
            plane: Plane {
                normal: [0.0, 0.0, 1.0],
                d: 0.0,
            },
            unexplored: vec![],
            first_centroid: P3::origin(),
            frames: 2,
            voxel_size_m: 0.0075,
        }
    }

    #[test]
    fn a_thin_wall_sampled_off_square_is_judged_at_the_contact_across() {
        // Samples 3 mm apart across the wall, 3 mm apart along it: the line
        // between them leans 45 degrees (quality about 90 at the points).
        let fused = wall([0.003, 0.0]);
        let pairs = good_pairs(&fused, &GraspConfig::default()).unwrap();
        let best = &pairs.good[0];
        assert!(best.quality > 179.0, "{}", best.quality);
        let [a, b] = best.contacts;
        // The second contact is the first's mirror across the wall.
        assert!((a - b).norm() < 0.0031 && ((a.y - b.y).abs() + (a.z - b.z).abs()) < 1e-5);
        // Every good pair is one across the wall: samples further apart than
        // half a voxel along it are not taken as one contact.
        assert!(pairs
            .good
            .iter()
            .all(|p| (p.contacts[0] - p.contacts[1]).norm() < 0.0031));
        // Half a voxel off along both (5.3 mm from every sample of the other
        // face, more than half a voxel): no pair at all.
        assert!(matches!(
            good_pairs(&wall([0.00375, 0.00375]), &GraspConfig::default()),
            Err(GraspError::NoPairAboveThreshold { .. })
        ));
    }
}
