//! Planning a grasp for execution: among the pairs above the quality
//! threshold, the collision-free ones whose approach is clear too, ranked
//! by how likely the grip is to hold the object's weight.
//!
//! The planner does not know the object's mass or friction: it assumes a
//! density and a friction coefficient ([`HoldModel`]), estimates the mass
//! and the centre of mass from the fused cloud (every seen point's column
//! down to the table counted as solid), and compares the friction the
//! fingers can give with the weight and with the weight's torque about the
//! closing axis.

use super::{approach_pose, good_pairs, major_axis, Grasp, GraspConfig, GraspError};
use crate::fusion::FusionOutput;
use crate::P3;
use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// What the planner assumes about the grip and the object.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HoldModel {
    /// Force each finger presses with, newtons (default 40, as the motion
    /// actor's `grip_force_n`).
    pub grip_force_n: f32,
    /// Friction coefficient assumed between pad and object (default 0.5:
    /// below the 0.6 to 0.9 of rubber on wood, ceramic or glass, since the
    /// robot does not know the material).
    pub friction: f32,
    /// Density assumed for the volume under the seen surface, kg/m^3
    /// (default 500: between wood, about 600, and a hollow ceramic or glass
    /// object's mean over its hull).
    pub density_kg_m3: f32,
    /// Effective radius of a pad's contact for torsional friction, metres
    /// (default 5 mm: a quarter of the 20 mm pad).
    pub torsion_radius_m: f32,
    /// How far back along the approach the hand starts, metres (default 0.10,
    /// as the motion actor's `approach_offset_m`).
    pub approach_offset_m: f32,
    /// How much wider than the contacts the fingers open, per side, metres
    /// (default 15 mm, as the motion actor's `preshape_margin_m`).
    pub preshape_margin_m: f32,
    /// The fingers' stroke from the centre line, metres (default 40 mm).
    pub finger_travel_m: f32,
    /// Least gap between an open finger and the object's seen extent, metres
    /// (default 3 mm): below it, an error of the cloud or the arm puts the
    /// finger on the object instead of beside it.
    pub min_clearance_m: f32,
    /// Margin around the palm in the approach check, metres (default 4 mm,
    /// half of fusion's 7.5 mm voxel).
    pub palm_margin_m: f32,
    /// Candidates returned, best first (default 8).
    pub max_plans: usize,
    /// Good pairs planning checks, best quality first (default 2000).
    pub max_pairs_planned: usize,
    /// How far toward the finger tips a plan may hold its contacts, from
    /// the pads' centres, where no approach is free with them there,
    /// metres (default 12 mm: 8 mm from the tips of the 40 mm pads).
    pub deeper_m: f32,
}

impl Default for HoldModel {
    fn default() -> Self {
        Self {
            grip_force_n: 70.0,
            friction: 0.5,
            density_kg_m3: 500.0,
            torsion_radius_m: 0.005,
            approach_offset_m: 0.10,
            preshape_margin_m: 0.015,
            finger_travel_m: 0.04,
            min_clearance_m: 0.003,
            palm_margin_m: 0.004,
            max_plans: 8,
            max_pairs_planned: 2000,
            deeper_m: 0.012,
        }
    }
}

impl HoldModel {
    /// How far each finger opens from the centre line before the approach
    /// to contacts `width` apart: the pre-shape, within the stroke.
    pub fn open_half(&self, width: f32) -> f32 {
        (width / 2.0 + self.preshape_margin_m).min(self.finger_travel_m)
    }
}

/// The planner's estimate of the object, from the fused cloud.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassEstimate {
    /// Assumed mass: the estimated volume times the assumed density, kg.
    pub mass_kg: f32,
    /// Estimated centre of mass, world frame.
    pub centre: P3,
}

/// A grasp ready to execute, with what the planner expects of it.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedGrasp {
    /// The grasp (pose, contacts, width, quality).
    pub grasp: Grasp,
    /// The fingers' opening before the approach, from the centre line, metres.
    pub open_half_m: f32,
    /// Friction the grip can give over the weight it must carry (1 or more predicts a hold).
    pub lift_margin: f32,
    /// Torsional friction over the weight's torque about the closing axis.
    pub torque_margin: f32,
}

impl PlannedGrasp {
    /// The smaller margin: below 1 the planner expects the object to slip.
    pub fn margin(&self) -> f32 {
        self.lift_margin.min(self.torque_margin)
    }
}

/// What a grip must carry on a fused cloud: the estimated weight and centre
/// of mass, against the friction two pads can give.
#[derive(Debug, Clone, Copy)]
struct GripLoad {
    centre: P3,
    weight_n: f32,
    friction_n: f32,
    up: Vector3<f32>,
}

impl GripLoad {
    fn on(fused: &FusionOutput, config: &GraspConfig, model: &HoldModel) -> Self {
        let mass = estimate_mass(fused, config.voxel_size_m, model.density_kg_m3);
        Self {
            centre: mass.centre,
            weight_n: mass.mass_kg * 9.81,
            friction_n: 2.0 * model.friction * model.grip_force_n,
            up: fused.plane.n(),
        }
    }

    /// The grasp as a plan: its lift and torque margins.
    fn planned(&self, grasp: Grasp, open_half_m: f32, model: &HoldModel) -> PlannedGrasp {
        let x = grasp.pose.rotation * Vector3::x();
        let arm = self.centre - nalgebra::center(&grasp.contacts[0], &grasp.contacts[1]);
        let torque = (arm.cross(&(-self.up * self.weight_n))).dot(&x).abs();
        PlannedGrasp {
            grasp,
            open_half_m,
            lift_margin: self.friction_n / self.weight_n.max(1e-6),
            torque_margin: self.friction_n * model.torsion_radius_m / torque.max(1e-6),
        }
    }
}

/// The grasp a search found, as a plan whose approach was not checked (no
/// pair passed the check): its grip margins still say whether it should
/// hold, so that a light object is not explored on for a clear approach.
pub fn plan_unchecked(
    found: &Grasp,
    fused: &FusionOutput,
    config: &GraspConfig,
    model: &HoldModel,
) -> PlannedGrasp {
    let open_half = model.open_half(found.width_m);
    GripLoad::on(fused, config, model).planned(found.clone(), open_half, model)
}

/// Whether two grasps touch the object at the same places: each contact
/// within 1 cm of one of the other's (in either order). Planning keeps one
/// of such grasps, and re-planning skips those near a failed one.
pub fn same_contacts(p: &[P3; 2], q: &[P3; 2]) -> bool {
    let [a, b] = p;
    let [c, d] = q;
    ((a - c).norm() < 0.01 && (b - d).norm() < 0.01)
        || ((a - d).norm() < 0.01 && (b - c).norm() < 0.01)
}

/// Volume and centre of mass of the fused object, each seen point's column
/// down to the table plane counted as solid (the object rests on the table
/// and the camera sees it from above), on a grid of `cell_m`.
pub fn estimate_mass(fused: &FusionOutput, cell_m: f32, density_kg_m3: f32) -> MassEstimate {
    let up = fused.plane.n();
    // Ordered: the sums below must add in the same order in every process
    // (a HashMap's random order changed the margins in the last digits).
    let mut columns: BTreeMap<(i64, i64), (f32, P3)> = BTreeMap::new();
    for p in &fused.object {
        let key = ((p.x / cell_m).floor() as i64, (p.y / cell_m).floor() as i64);
        let h = fused.plane.height(p);
        let e = columns.entry(key).or_insert((h, *p));
        if h > e.0 {
            *e = (h, *p);
        }
    }
    let (mut volume, mut moment) = (0.0f32, Vector3::zeros());
    for (h, top) in columns.values() {
        let v = cell_m * cell_m * h.max(0.0);
        volume += v;
        moment += (top.coords - up * (h / 2.0)) * v;
    }
    let centre = if volume > 0.0 {
        Point3::from(moment / volume)
    } else {
        fused.object.first().copied().unwrap_or_else(Point3::origin)
    };
    MassEstimate {
        mass_kg: volume * density_kg_m3,
        centre,
    }
}

/// Centres the grasp between the object's extremes along the closing axis
/// within the pads' footprint (the antipodal pair may be a chord, or off
/// centre through noise) and widens it to that extent. `None` when the
/// fingers cannot open `min_clearance_m` beyond it on both sides, or when the
/// centred hand collides.
fn centre_on_extent(
    pose: &nalgebra::Isometry3<f32>,
    width: f32,
    fused: &FusionOutput,
    config: &GraspConfig,
    model: &HoldModel,
    obstacles: &super::Obstacles,
) -> Option<(nalgebra::Isometry3<f32>, f32, f32)> {
    let g = &config.gripper;
    let inv = pose.inverse();
    let centre = Point3::from(pose.translation.vector);
    let (mut lo, mut hi) = (-width / 2.0, width / 2.0);
    for i in obstacles
        .object_index
        .within(&centre, model.finger_travel_m + g.finger_depth_m)
    {
        let p = inv * fused.object[i];
        if p.y.abs() <= g.finger_width_m / 2.0
            && p.z.abs() <= g.finger_depth_m / 2.0
            && p.x.abs() <= model.finger_travel_m
        {
            lo = lo.min(p.x);
            hi = hi.max(p.x);
        }
    }
    let extent = hi - lo;
    let open_half = model.open_half(extent);
    if open_half - extent / 2.0 < model.min_clearance_m {
        return None;
    }
    let shifted = *pose * nalgebra::Translation3::new((lo + hi) / 2.0, 0.0, 0.0);
    let nearby = g.nearby(&Point3::from(shifted.translation.vector), extent, obstacles);
    let free = g
        .check_nearby(&shifted, extent, &fused.plane, &nearby)
        .is_ok()
        && g.check_sweep(
            &shifted,
            extent,
            open_half,
            model.approach_offset_m,
            model.palm_margin_m,
            obstacles,
        )
        .is_ok();
    free.then_some((shifted, extent, open_half))
}

/// The approaches of one pair of contacts that planning tries.
struct Approaches {
    contacts: [P3; 2],
    width: f32,
    open_half: f32,
    up: Vector3<f32>,
    major: Vector3<f32>,
    /// The obstacle points the hand can reach at either depth, gathered once.
    nearby: super::collision::Nearby,
}

impl Approaches {
    /// Of the free approaches with the contacts `depth` from the pads'
    /// centres toward the finger tips, the one most perpendicular to the
    /// object's major axis, then the most from above.
    fn best(
        &self,
        depth: f32,
        fused: &FusionOutput,
        config: &GraspConfig,
        model: &HoldModel,
        obstacles: &super::Obstacles,
    ) -> Option<nalgebra::Isometry3<f32>> {
        let [a, b] = self.contacts;
        let gripper = &config.gripper;
        let nearby = &self.nearby;
        let back = nalgebra::Translation3::new(0.0, 0.0, -depth);
        let mut best: Option<(f32, f32, nalgebra::Isometry3<f32>)> = None;
        for k in 0..config.approach_samples {
            let Some(pose) = approach_pose(&a, &b, k, config, &self.up) else {
                continue;
            };
            let pose = pose * back;
            let free = gripper
                .check_nearby(&pose, self.width, &fused.plane, nearby)
                .is_ok()
                && gripper
                    .check_sweep(
                        &pose,
                        self.width,
                        self.open_half,
                        model.approach_offset_m,
                        model.palm_margin_m,
                        obstacles,
                    )
                    .is_ok();
            if free {
                let z = pose.rotation * Vector3::z();
                let key = (z.dot(&self.major).abs(), z.dot(&self.up));
                if best.is_none_or(|(m, u, _)| {
                    key.0 < m - 1e-4 || ((key.0 - m).abs() <= 1e-4 && key.1 < u)
                }) {
                    best = Some((key.0, key.1, pose));
                }
            }
        }
        best.map(|(_, _, pose)| pose)
    }
}

/// The grasps worth executing on `fused`, most likely to hold first: pairs
/// above the threshold, collision-free at the grasp and along the approach
/// (see `GripperModel::check_sweep`), ranked by the smaller of their two
/// margins (capped at 3, where every grip is as good), then by quality.
/// Near-duplicates (contacts within 1 cm of a better plan's) are dropped.
pub fn plan(
    fused: &FusionOutput,
    config: &GraspConfig,
    model: &HoldModel,
) -> Result<Vec<PlannedGrasp>, GraspError> {
    let pairs = good_pairs(fused, config)?;
    let pts = &fused.object;
    let up = fused.plane.n();
    let major = major_axis(pts);
    let load = GripLoad::on(fused, config, model);
    let mut plans: Vec<PlannedGrasp> = Vec::new();
    let mut checked = 0;
    pairs.with_obstacles(|obstacles| {
        // Planning runs once an episode, not every view: it looks at more
        // pairs than synthesis, to find the ones near the centre of mass.
        for pair in pairs.good.iter().take(model.max_pairs_planned) {
            checked += 1;
            let (q, [a, b]) = (pair.quality, pair.contacts);
            let width = (b - a).norm();
            let open_half = model.open_half(width);
            if open_half < width / 2.0 + config.gripper.pad_clearance_m {
                continue; // the stroke is too short to open around it
            }
            let mid = nalgebra::center(&a, &b);
            let search = Approaches {
                contacts: [a, b],
                width,
                open_half,
                up,
                major,
                nearby: config
                    .gripper
                    .nearby_shifted(&mid, width, model.deeper_m, obstacles),
            };
            // Contacts at the pads' centres first; nearer the finger tips
            // only where no approach is free so (a palm that would meet
            // the top of a lying cylinder pinched at its axis).
            let Some(pose) = [0.0, model.deeper_m]
                .into_iter()
                .find_map(|depth| search.best(depth, fused, config, model, obstacles))
            else {
                continue;
            };
            let Some((pose, width, open_half)) =
                centre_on_extent(&pose, width, fused, config, model, obstacles)
            else {
                continue;
            };
            let grasp = Grasp {
                quality_deg: q,
                contacts: [a, b],
                pose,
                width_m: width,
                candidates: pairs.good.len(),
                checked,
            };
            plans.push(load.planned(grasp, open_half, model));
        }
    });
    if plans.is_empty() {
        return Err(GraspError::AllCollided {
            candidates: pairs.good.len(),
            checked,
            best_quality_deg: pairs.good[0].quality,
        });
    }
    plans.sort_by(|p, o| {
        o.margin()
            .min(3.0)
            .total_cmp(&p.margin().min(3.0))
            .then(o.grasp.quality_deg.total_cmp(&p.grasp.quality_deg))
    });
    let mut kept: Vec<PlannedGrasp> = Vec::new();
    for p in plans {
        let near = |k: &PlannedGrasp| same_contacts(&p.grasp.contacts, &k.grasp.contacts);
        if !kept.iter().any(near) {
            kept.push(p);
        }
        if kept.len() >= model.max_plans {
            break;
        }
    }
    Ok(kept)
}
