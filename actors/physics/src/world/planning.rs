//! Planning the camera's moves as a real arm's are planned: the camera
//! follows the viewsphere's arc, looking at its centre, on one inverse
//! kinematics branch; where the arc leaves the workspace or crosses a
//! singularity (the joint path would jump), a straight joint path to the
//! goal's nearest solution is taken instead. Either must keep the arm and
//! the hand off the table and the object.

use super::{MoveError, MoveReport, World, HOME};
use crate::ik::joint_time_s;
use nalgebra::Isometry3;
use rapier3d::parry::query::intersection_test;
use rapier3d::prelude::{ColliderHandle, RigidBodyHandle};
use serde::Serialize;
use vantage_scene::convert::{pose_from_glam, pose_to_glam};

/// Largest joint step between two arc waypoints (2 degrees apart), in
/// seconds of the slowest joint at its speed limit: a continuous solution
/// moves a few hundredths; a branch change or a singularity jumps.
const MAX_ARC_STEP_S: f64 = 0.08;

/// Spacing of the collision checks along a joint path, seconds of the
/// slowest joint at full speed (about 2 cm of the hand).
const CHECK_STEP_S: f64 = 0.01;

/// How a camera move was made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Route {
    /// Placed at once (the kinematic mode).
    Placed,
    /// Along the viewsphere arc.
    Arc,
    /// A straight joint path (the arc jumped or was out of reach).
    Joint,
    /// Folded up as at HOME, turned there, unfolded (the straight joint
    /// path would hit something).
    Folded,
    /// A straight line of the flange (the grasp's moves).
    Line,
}

/// A camera move ready to drive.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedMove {
    /// Joint waypoints, the last the goal.
    pub path: Vec<[f64; 6]>,
    /// Which route it takes.
    pub route: Route,
}

impl World {
    /// Plans a move of the camera through `waypoints` (camera poses, the
    /// last the goal; for the viewsphere, `Viewsphere::arc`).
    pub fn plan_camera_move(&self, waypoints: &[Isometry3<f64>]) -> Result<PlannedMove, MoveError> {
        let goal = waypoints.last().ok_or(MoveError::Unreachable {
            reason: "a move without waypoints".into(),
        })?;
        let q = self.solve_ik(&self.flange_for_camera(goal))?;
        let direct = vec![q];
        let arc = self.arc_joints(waypoints);
        if let Ok(path) = &arc {
            // Passing near the base axis the arc swings the yaw half a turn;
            // then the joint path, on the branch that crosses the axis, is
            // the move a real planner makes.
            let (arc_s, direct_s) = (self.path_time_s(path), self.path_time_s(&direct));
            let detour = arc_s > 2.0 * direct_s + 0.1;
            if !(detour && self.path_clear(&direct).is_ok()) && self.path_clear(path).is_ok() {
                return Ok(PlannedMove {
                    path: path.clone(),
                    route: Route::Arc,
                });
            }
        }
        let why = match self.path_clear(&direct) {
            Ok(()) => {
                return Ok(PlannedMove {
                    path: direct,
                    route: Route::Joint,
                })
            }
            Err(why) => why,
        };
        // Folded up (as at HOME) the arm is clear of everything: fold,
        // turn there, unfold.
        let tuck = |q: &[f64; 6]| [q[0], HOME[1], HOME[2], q[3], HOME[4], q[5]];
        let via = vec![tuck(&self.joints()), tuck(&q), q];
        if self.path_clear(&via).is_ok() {
            return Ok(PlannedMove {
                path: via,
                route: Route::Folded,
            });
        }
        Err(MoveError::Collides {
            reason: match arc {
                Err(arc_why) => format!("{arc_why}; a joint path instead {why}"),
                Ok(_) => format!("the arc {why}"),
            },
        })
    }

    /// Drives the camera through `waypoints` along the planned move.
    pub fn move_camera_along(
        &mut self,
        waypoints: &[Isometry3<f64>],
    ) -> Result<MoveReport, MoveError> {
        let planned = self.plan_camera_move(waypoints)?;
        let goal = waypoints
            .last()
            .copied()
            .unwrap_or_else(|| self.camera_pose());
        self.drive_camera_move(&planned, &goal)
    }

    /// Drives a move `plan_camera_move` planned from here; `goal` is its
    /// last camera pose, which the camera must reach within the tolerances.
    pub fn drive_camera_move(
        &mut self,
        planned: &PlannedMove,
        goal: &Isometry3<f64>,
    ) -> Result<MoveReport, MoveError> {
        let report = self.drive_path(&planned.path, self.config.move_timeout_s)?;
        self.check_reached(
            goal,
            MoveReport {
                route: planned.route,
                ..report
            },
        )
    }

    /// Joint waypoints along the camera poses, each solved nearest the one
    /// before; why not, where a pose is unreachable or the path jumps. A
    /// step that moves the joints fast (the camera's roll turns quickly
    /// near the sphere's pole) is subdivided until it is small, or shown to
    /// be a jump (a branch change, a singularity).
    fn arc_joints(&self, waypoints: &[Isometry3<f64>]) -> Result<Vec<[f64; 6]>, String> {
        let mut q = self.joints();
        let mut camera = self.camera_pose();
        let mut path = Vec::with_capacity(waypoints.len());
        for (k, next) in waypoints.iter().enumerate() {
            self.arc_step(&camera, next, &mut q, &mut path, 0)
                .map_err(|e| format!("{e} at waypoint {k}"))?;
            camera = *next;
        }
        Ok(path)
    }

    /// Solves the step from `from` (where the joints `q` put the camera) to
    /// `to`, pushing its waypoints; halves it while it jumps.
    fn arc_step(
        &self,
        from: &Isometry3<f64>,
        to: &Isometry3<f64>,
        q: &mut [f64; 6],
        path: &mut Vec<[f64; 6]>,
        depth: u32,
    ) -> Result<(), String> {
        let next = self
            .solve_ik_from(&self.flange_for_camera(to), q)
            .map_err(|e| format!("the arc leaves the workspace: {e}"))?;
        let step = joint_time_s(&self.design, q, &next);
        if step <= MAX_ARC_STEP_S {
            path.push(next);
            *q = next;
            return Ok(());
        }
        // Six halvings: 2 degrees become 0.03; a step that still jumps is
        // no longer the camera turning fast.
        if depth >= 6 {
            return Err(format!(
                "the arc's joint path jumps {:.0} ms of joint time",
                step * 1e3
            ));
        }
        let mid = from.lerp_slerp(to, 0.5);
        self.arc_step(from, &mid, q, path, depth + 1)?;
        self.arc_step(&mid, to, q, path, depth + 1)
    }

    /// Seconds of joint time (the slowest joint at full speed) of the path
    /// from here through `path`.
    fn path_time_s(&self, path: &[[f64; 6]]) -> f64 {
        let mut from = self.joints();
        let mut total = 0.0;
        for q in path {
            total += joint_time_s(&self.design, &from, q);
            from = *q;
        }
        total
    }

    /// Whether the arm and the hand stay off the table and the object along
    /// the joint path from here through `path`; why not, where they do not.
    pub fn path_clear(&self, path: &[[f64; 6]]) -> Result<(), String> {
        self.clear_along(path, self.moving_colliders())
    }

    fn clear_along(
        &self,
        path: &[[f64; 6]],
        moving: Vec<(&'static str, usize, Isometry3<f64>, ColliderHandle)>,
    ) -> Result<(), String> {
        let obstacles = self.obstacles();
        let mut from = self.joints();
        let mut done = 0.0;
        let total = self.path_time_s(path);
        for to in path {
            let span = joint_time_s(&self.design, &from, to);
            let n = (span / CHECK_STEP_S).ceil().max(1.0) as usize;
            for k in 1..=n {
                let f = k as f64 / n as f64;
                let q: [f64; 6] = std::array::from_fn(|i| from[i] + (to[i] - from[i]) * f);
                if let Some((what, hit)) = self.first_contact(&q, &moving, &obstacles) {
                    let at = (done + span * f) / total.max(1e-12);
                    return Err(format!(
                        "would bring the {what} into the {hit} {:.0}% of the way",
                        at * 100.0
                    ));
                }
            }
            done += span;
            from = *to;
        }
        Ok(())
    }

    /// Every collider the arm carries, with the link frame it rides on and
    /// its pose in that frame.
    fn moving_colliders(&self) -> Vec<(&'static str, usize, Isometry3<f64>, ColliderHandle)> {
        let frames = self.design.link_frames(&self.joints());
        let mut out = Vec::new();
        let mut add = |what: &'static str, frame: usize, body: RigidBodyHandle| {
            for (c, pose) in self.collider_poses(body) {
                out.push((what, frame, frames[frame].inverse() * pose, c));
            }
        };
        for (i, link) in self.h.links.iter().enumerate() {
            add(if i == 5 { "hand" } else { "arm" }, i, *link);
        }
        for finger in self.h.fingers {
            add("fingers", 5, finger);
        }
        // The flange link's capsule only carries the wrist's mass, and it
        // reaches forward through the palm past the fingertips: the palm and
        // fingers are the hand's shape.
        let flange_mass = self.physics.bodies[self.h.links[5]]
            .colliders()
            .first()
            .copied();
        out.retain(|(.., c)| Some(*c) != flange_mass);
        out
    }

    /// A body's colliders and their world poses, from the body's pose (a
    /// collider's own pose follows its body only at the next step, so it is
    /// stale after the arm was placed).
    fn collider_poses(&self, body: RigidBodyHandle) -> Vec<(ColliderHandle, Isometry3<f64>)> {
        let body = &self.physics.bodies[body];
        let at = pose_from_glam(body.position());
        body.colliders()
            .iter()
            .map(|c| {
                let local = self.physics.colliders[*c].position_wrt_parent();
                (
                    *c,
                    at * local
                        .map(pose_from_glam)
                        .unwrap_or_else(Isometry3::identity),
                )
            })
            .collect()
    }

    /// The table's and the object's colliders, with their world poses.
    fn obstacles(&self) -> Vec<(&'static str, ColliderHandle, rapier3d::math::Pose)> {
        let mut out = Vec::new();
        let bodies = [("table", Some(self.h.table)), ("object", self.h.object)];
        for (what, body) in bodies {
            for (c, pose) in body.map(|b| self.collider_poses(b)).unwrap_or_default() {
                out.push((what, c, pose_to_glam(&pose)));
            }
        }
        out
    }

    fn first_contact(
        &self,
        q: &[f64; 6],
        moving: &[(&'static str, usize, Isometry3<f64>, ColliderHandle)],
        obstacles: &[(&'static str, ColliderHandle, rapier3d::math::Pose)],
    ) -> Option<(&'static str, &'static str)> {
        let frames = self.design.link_frames(q);
        for (what, frame, offset, c) in moving {
            let pose = pose_to_glam(&(frames[*frame] * offset));
            let shape = self.physics.colliders[*c].shape();
            for (hit, o, at) in obstacles {
                let other = self.physics.colliders[*o].shape();
                let touching =
                    intersection_test(&pose, shape, at, other).is_ok_and(|i| i.intersecting);
                if touching {
                    return Some((what, hit));
                }
            }
        }
        None
    }
}
