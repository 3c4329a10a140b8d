//! The gripper model (palm and two fingers) and its collision check against
//! the object, the table and the unexplored region.

use crate::fusion::Plane;
use crate::kdtree::Index;
use crate::P3;
use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};

/// Gripper geometry, metres (docs/method.md section 6 defaults).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GripperModel {
    /// Finger width, across the closing axis, metres (default 20 mm).
    pub finger_width_m: f32,
    /// Finger length along the approach axis, metres (default 40 mm).
    pub finger_depth_m: f32,
    /// Finger thickness along the closing axis, metres (default 10 mm).
    pub finger_thickness_m: f32,
    /// Palm box along the closing, finger-width and approach axes, metres
    /// (default 100 x 20 x 20 mm).
    pub palm_m: [f32; 3],
    /// Gap between a contact and its finger pad.
    pub pad_clearance_m: f32,
    /// No part may come closer to the table plane than this.
    pub table_margin_m: f32,
    /// Radius of the arm's wrist, the capsule behind the flange (the palm's
    /// back) that the approach carries along, metres (default 35 mm, as
    /// physics' arm links).
    pub wrist_radius_m: f32,
    /// Length of that capsule back from the flange, metres (default 0.10,
    /// physics' flange to wrist centre).
    pub wrist_length_m: f32,
}

impl Default for GripperModel {
    fn default() -> Self {
        Self {
            finger_width_m: 0.020,
            finger_depth_m: 0.040,
            finger_thickness_m: 0.010,
            palm_m: [0.100, 0.020, 0.020],
            pad_clearance_m: 0.002,
            table_margin_m: 0.005,
            wrist_radius_m: 0.035,
            wrist_length_m: 0.10,
        }
    }
}

/// An oriented box in the gripper frame: centre and half extents.
#[derive(Debug, Clone, Copy)]
struct GBox {
    c: Vector3<f32>,
    h: Vector3<f32>,
}

impl GBox {
    fn contains(&self, p: &Point3<f32>) -> bool {
        let d = p.coords - self.c;
        d.x.abs() <= self.h.x && d.y.abs() <= self.h.y && d.z.abs() <= self.h.z
    }

    fn corners(&self) -> impl Iterator<Item = Point3<f32>> + '_ {
        (0..8).map(move |k| {
            let s = |b: usize| if k & b == 0 { -1.0 } else { 1.0 };
            Point3::from(self.c + Vector3::new(s(1) * self.h.x, s(2) * self.h.y, s(4) * self.h.z))
        })
    }
}

/// The clouds a pose is checked against, each with its index.
pub struct Obstacles<'a> {
    /// Object points, world frame.
    pub object: &'a [P3],
    /// kd-tree over `object`.
    pub object_index: &'a Index,
    /// Table points, world frame.
    pub table: &'a [P3],
    /// kd-tree over `table`.
    pub table_index: &'a Index,
    /// Unexplored points, world frame.
    pub unexplored: &'a [P3],
    /// kd-tree over `unexplored`.
    pub unexplored_index: &'a Index,
    /// The table plane.
    pub plane: &'a Plane,
}

/// Why a pose collides (for diagnostics and tests).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Collision {
    /// An object point outside the region between the pads lies in a box.
    Object,
    /// A table point lies in a box.
    Table,
    /// A box corner is closer to the table plane than `table_margin_m`, or below it.
    Plane,
    /// An unexplored point lies in a box.
    Unexplored,
}

impl GripperModel {
    fn boxes(&self, width: f32) -> [GBox; 3] {
        let t = self.finger_thickness_m;
        let off = width / 2.0 + self.pad_clearance_m + t / 2.0;
        let finger_h = Vector3::new(
            t / 2.0,
            self.finger_width_m / 2.0,
            self.finger_depth_m / 2.0,
        );
        let palm_h = Vector3::from(self.palm_m) / 2.0;
        [
            GBox {
                c: Vector3::new(off, 0.0, 0.0),
                h: finger_h,
            },
            GBox {
                c: Vector3::new(-off, 0.0, 0.0),
                h: finger_h,
            },
            GBox {
                c: Vector3::new(0.0, 0.0, -(self.finger_depth_m / 2.0 + palm_h.z)),
                h: palm_h,
            },
        ]
    }

    /// Radius around the gripper origin that holds every box.
    pub fn reach(&self, width: f32) -> f32 {
        self.boxes(width)
            .iter()
            .map(|b| (b.c.abs() + b.h).norm())
            .fold(0.0, f32::max)
    }

    /// The obstacle points within the gripper's reach of `centre`: gathered
    /// once per contact pair and shared by all its approach directions.
    pub fn nearby(&self, centre: &P3, width: f32, obstacles: &Obstacles) -> Nearby {
        self.nearby_shifted(centre, width, 0.0, obstacles)
    }

    /// [`GripperModel::nearby`] for every gripper origin within `shift` of
    /// `centre` (a grasp held nearer the finger tips).
    pub fn nearby_shifted(
        &self,
        centre: &P3,
        width: f32,
        shift: f32,
        obstacles: &Obstacles,
    ) -> Nearby {
        let reach = self.reach(width) + shift;
        let gather = |cloud: &[P3], index: &Index| {
            index
                .within(centre, reach)
                .into_iter()
                .map(|i| cloud[i])
                .collect()
        };
        Nearby {
            object: gather(obstacles.object, obstacles.object_index),
            table: gather(obstacles.table, obstacles.table_index),
            unexplored: gather(obstacles.unexplored, obstacles.unexplored_index),
        }
    }

    /// The volumes the open hand sweeps on its way in: the fingers opened to
    /// `open_half` from the centre line and the palm, from `offset` back
    /// along the approach to the grasp pose, in the gripper frame.
    fn swept_boxes(&self, open_half: f32, offset: f32, palm_margin: f32) -> [GBox; 3] {
        let t = self.finger_thickness_m;
        let depth = self.finger_depth_m;
        let palm_h = Vector3::from(self.palm_m) / 2.0;
        let finger = |side: f32| GBox {
            c: Vector3::new(side * (open_half + t / 2.0), 0.0, -offset / 2.0),
            h: Vector3::new(
                t / 2.0,
                self.finger_width_m / 2.0,
                depth / 2.0 + offset / 2.0,
            ),
        };
        [
            finger(1.0),
            finger(-1.0),
            GBox {
                c: Vector3::new(0.0, 0.0, -(depth / 2.0 + palm_h.z) - offset / 2.0),
                h: Vector3::new(palm_h.x, palm_h.y, palm_h.z + offset / 2.0)
                    .add_scalar(palm_margin),
            },
        ]
    }

    /// The axis of the wrist's capsule swept from `offset` back along the
    /// approach to the grasp, as its two ends on the gripper's z axis: the
    /// capsule's cap ends at the flange, behind the palm.
    fn swept_wrist(&self, offset: f32) -> [f32; 2] {
        // The gripper's origin is at the pads' centres, half a finger in
        // front of the palm.
        let flange = -(self.finger_depth_m / 2.0 + self.palm_m[2]);
        let front = flange - self.wrist_radius_m;
        // A wrist shorter than its radius (with a short approach) is a ball
        // behind the flange: the ends must not cross.
        [front, (flange - self.wrist_length_m - offset).min(front)]
    }

    /// Checks the approach to `pose`: the hand, fingers opened to
    /// `open_half` from the centre line, swept from `offset` back along the
    /// approach axis to the grasp, must meet no object, table or unexplored
    /// point and stay above the table; and the fingers' closing from
    /// `open_half` to the contacts `width` apart must meet no other object
    /// point first. The palm is grown by `palm_margin` on every side: the
    /// cloud's voxel centroids lie up to half a voxel inside a surface, and
    /// an edge (a rim) under the palm is where that error stops the hand.
    pub fn check_sweep(
        &self,
        pose: &Isometry3<f32>,
        width: f32,
        open_half: f32,
        offset: f32,
        palm_margin: f32,
        obstacles: &Obstacles,
    ) -> Result<(), Collision> {
        let boxes = self.swept_boxes(open_half, offset, palm_margin);
        let wrist = self.swept_wrist(offset);
        let r = self.wrist_radius_m;
        let height = |p: Point3<f32>| obstacles.plane.height(&(pose * p));
        let hand_low = boxes
            .iter()
            .flat_map(|b| b.corners())
            .any(|c| height(c) < self.table_margin_m);
        // A capsule's lowest point is its radius below the lower end of its axis.
        let wrist_low = wrist
            .iter()
            .any(|z| height(Point3::new(0.0, 0.0, *z)) - r < self.table_margin_m);
        if hand_low || wrist_low {
            return Err(Collision::Plane);
        }
        let centre = pose * Point3::new(0.0, 0.0, -offset / 2.0);
        let reach = boxes
            .iter()
            .map(|b| (b.c - Vector3::new(0.0, 0.0, -offset / 2.0)).abs() + b.h)
            .map(|v| v.norm())
            .chain(wrist.iter().map(|z| (z + offset / 2.0).abs() + r))
            .fold(0.0, f32::max);
        // In the wrist: within its radius of its axis between the two ends.
        let in_wrist = |p: &Point3<f32>| {
            let z = p.z.clamp(wrist[1], wrist[0]);
            p.x * p.x + p.y * p.y + (p.z - z) * (p.z - z) <= r * r
        };
        let inv = pose.inverse();
        let depth_h = self.finger_depth_m / 2.0;
        // Surface points within half a voxel (4 mm) beyond the contacts are the
        // contact patch seen through noise, not something met first.
        let inner = width / 2.0 + 0.004;
        // Where the pads travel as they close, outside the planned contacts.
        let closing_path = |p: &Point3<f32>| {
            p.x.abs() > inner
                && p.x.abs() <= open_half
                && p.y.abs() <= self.finger_width_m / 2.0
                && p.z.abs() <= depth_h
        };
        let hit = |cloud: &[P3], index: &Index, closing_too: bool| {
            index.within(&centre, reach).into_iter().any(|i| {
                let p = inv * cloud[i];
                boxes.iter().any(|b| b.contains(&p))
                    || in_wrist(&p)
                    || (closing_too && closing_path(&p))
            })
        };
        if hit(obstacles.object, obstacles.object_index, true) {
            return Err(Collision::Object);
        }
        if hit(obstacles.unexplored, obstacles.unexplored_index, false) {
            return Err(Collision::Unexplored);
        }
        if hit(obstacles.table, obstacles.table_index, false) {
            return Err(Collision::Table);
        }
        Ok(())
    }

    /// Checks the gripper at `pose` (gripper frame into world; x closing,
    /// z approach, origin between the contacts) opened to `width`.
    pub fn check(
        &self,
        pose: &Isometry3<f32>,
        width: f32,
        obstacles: &Obstacles,
    ) -> Result<(), Collision> {
        let centre = Point3::from(pose.translation.vector);
        let nearby = self.nearby(&centre, width, obstacles);
        self.check_nearby(pose, width, obstacles.plane, &nearby)
    }

    /// [`GripperModel::check`] against points already gathered by [`GripperModel::nearby`]
    /// around the same centre.
    pub fn check_nearby(
        &self,
        pose: &Isometry3<f32>,
        width: f32,
        plane: &Plane,
        nearby: &Nearby,
    ) -> Result<(), Collision> {
        let boxes = self.boxes(width);
        // Plane penetration first: cheapest and most common (approaches from below).
        for b in &boxes {
            if b.corners()
                .any(|c| plane.height(&(pose * c)) < self.table_margin_m)
            {
                return Err(Collision::Plane);
            }
        }
        let inv = pose.inverse();
        // Between the pads lies what is being grasped: not a collision.
        let closing = GBox {
            c: Vector3::zeros(),
            h: Vector3::new(
                width / 2.0 + self.pad_clearance_m,
                self.finger_width_m / 2.0,
                self.finger_depth_m / 2.0,
            ),
        };
        let hit = |cloud: &[P3], skip_closing: bool| {
            cloud.iter().any(|q| {
                let p = inv * q;
                !(skip_closing && closing.contains(&p)) && boxes.iter().any(|b| b.contains(&p))
            })
        };
        // Most poses that pass the plane test fail on the object itself, so
        // it goes first; table points mostly duplicate the plane test.
        if hit(&nearby.object, true) {
            return Err(Collision::Object);
        }
        if hit(&nearby.unexplored, false) {
            return Err(Collision::Unexplored);
        }
        if hit(&nearby.table, false) {
            return Err(Collision::Table);
        }
        Ok(())
    }
}

/// Obstacle points near one grasp centre.
pub struct Nearby {
    /// Object points within reach.
    pub object: Vec<P3>,
    /// Table points within reach.
    pub table: Vec<P3>,
    /// Unexplored points within reach.
    pub unexplored: Vec<P3>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    fn plane() -> Plane {
        Plane {
            normal: [0.0, 0.0, 1.0],
            d: 0.0,
        }
    }

    /// `f` on the obstacles of `object` and `unexplored` points over the
    /// plane z = 0, with no table points.
    fn among<R>(object: &[P3], unexplored: &[P3], f: impl FnOnce(&Obstacles) -> R) -> R {
        let (oi, ti, ui) = (Index::new(object), Index::new(&[]), Index::new(unexplored));
        let p = plane();
        f(&Obstacles {
            object,
            object_index: &oi,
            table: &[],
            table_index: &ti,
            unexplored,
            unexplored_index: &ui,
            plane: &p,
        })
    }

    fn check(
        pose: &Isometry3<f32>,
        width: f32,
        object: &[P3],
        unexplored: &[P3],
    ) -> Result<(), Collision> {
        among(object, unexplored, |o| {
            GripperModel::default().check(pose, width, o)
        })
    }

    /// Top-down gripper at height `z`: x closing, z approach pointing down.
    fn top_down(z: f32) -> Isometry3<f32> {
        Isometry3::from_parts(
            Translation3::new(0.0, 0.0, z),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f32::consts::PI),
        )
    }

    #[test]
    fn an_unexplored_point_where_a_finger_goes_invalidates_the_pose() {
        let pose = top_down(0.08);
        let contacts = [Point3::new(-0.02, 0.0, 0.08), Point3::new(0.02, 0.0, 0.08)];
        assert_eq!(check(&pose, 0.04, &contacts, &[]), Ok(()));
        // The +x finger's pad sits just outside x = 0.022, 10 mm thick.
        let in_finger = Point3::new(0.027, 0.0, 0.08);
        assert_eq!(
            check(&pose, 0.04, &contacts, &[in_finger]),
            Err(Collision::Unexplored)
        );
        // Between the pads is no box of the gripper: docs/method.md only forbids
        // unexplored points inside the palm and the fingers.
        assert_eq!(
            check(&pose, 0.04, &contacts, &[Point3::new(0.0, 0.0, 0.08)]),
            Ok(())
        );
        // Inside the palm, behind the fingers: blocked.
        assert_eq!(
            check(
                &pose,
                0.04,
                &contacts,
                &[Point3::new(0.0, 0.0, 0.08 + 0.03)]
            ),
            Err(Collision::Unexplored)
        );
        // An object point between the pads is what is grasped: no collision;
        // one inside a finger is.
        assert_eq!(
            check(&pose, 0.04, &[Point3::new(0.0, 0.0, 0.08)], &[]),
            Ok(())
        );
        assert_eq!(
            check(&pose, 0.04, &[in_finger], &[]),
            Err(Collision::Object)
        );
    }

    #[test]
    fn an_approach_that_crosses_the_object_is_rejected_though_the_grasp_pose_is_free() {
        // A 40 mm block pinched from above, and a shelf of the object 60 mm
        // over the grasp: at the grasp the hand touches neither, but on its
        // way down from 100 mm back the palm passes through the shelf.
        let pose = top_down(0.08);
        let contacts = [Point3::new(-0.02, 0.0, 0.08), Point3::new(0.02, 0.0, 0.08)];
        let shelf: Vec<P3> = (-4..=4)
            .map(|k| Point3::new(k as f32 * 0.01, 0.0, 0.14))
            .collect();
        let object: Vec<P3> = contacts.iter().chain(&shelf).copied().collect();
        let g = GripperModel::default();
        let hand_alone = GripperModel {
            wrist_radius_m: 0.0,
            ..g
        };
        let sweep = |g: &GripperModel, offset: f32, o: &Obstacles| {
            g.check_sweep(&pose, 0.04, 0.035, offset, 0.0, o)
        };
        among(&object, &[], |shelved| {
            assert_eq!(g.check(&pose, 0.04, shelved), Ok(()));
            assert_eq!(sweep(&g, 0.10, shelved), Err(Collision::Object));
            // A shorter approach that starts below the shelf clears it with
            // the hand, but the wrist behind the palm still meets it.
            assert_eq!(sweep(&hand_alone, 0.01, shelved), Ok(()));
            assert_eq!(sweep(&g, 0.01, shelved), Err(Collision::Object));
        });
        // Without the shelf the same approach is clear.
        among(&contacts, &[], |bare| {
            assert_eq!(sweep(&g, 0.10, bare), Ok(()))
        });
        // A point where the open finger passes on its way down, or where a
        // pad travels as it closes, blocks too.
        for extra in [Point3::new(0.04, 0.0, 0.12), Point3::new(0.03, 0.0, 0.08)] {
            let cloud: Vec<P3> = contacts.iter().copied().chain([extra]).collect();
            among(&cloud, &[], |with| {
                assert_eq!(sweep(&g, 0.10, with), Err(Collision::Object), "{extra:?}")
            });
        }
    }

    #[test]
    fn the_table_blocks_approaches_from_below_and_too_low() {
        // Approach from below: the palm is under the contacts, below the table.
        let from_below = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 0.02),
            UnitQuaternion::identity(),
        );
        assert_eq!(check(&from_below, 0.04, &[], &[]), Err(Collision::Plane));
        // From above but so low the finger tips reach into the 5 mm margin.
        assert_eq!(
            check(&top_down(0.022), 0.04, &[], &[]),
            Err(Collision::Plane)
        );
        assert_eq!(check(&top_down(0.03), 0.04, &[], &[]), Ok(()));
    }
    #[test]
    fn a_level_approach_too_low_for_the_wrist_is_blocked_by_the_table() {
        // Approaching along +x, level, closing along y: the hand alone
        // clears the table's 5 mm margin from 15 mm up, but the 35 mm wrist
        // behind the palm needs 40 mm.
        let level = |z: f32| {
            let basis = [Vector3::y(), Vector3::z(), Vector3::x()];
            let turn = nalgebra::Rotation3::from_basis_unchecked(&basis);
            Isometry3::from_parts(
                Translation3::new(0.0, 0.0, z),
                UnitQuaternion::from_rotation_matrix(&turn),
            )
        };
        let g = GripperModel::default();
        let no_wrist = GripperModel {
            wrist_radius_m: 0.0,
            ..g
        };
        let sweep = |z: f32, g: &GripperModel, o: &Obstacles| {
            g.check_sweep(&level(z), 0.04, 0.035, 0.10, 0.0, o)
        };
        among(&[], &[], |empty| {
            assert_eq!(sweep(0.025, &no_wrist, empty), Ok(()));
            assert_eq!(sweep(0.025, &g, empty), Err(Collision::Plane));
            assert_eq!(sweep(0.038, &g, empty), Err(Collision::Plane));
            assert_eq!(sweep(0.042, &g, empty), Ok(()));
        });
        // A wrist shorter than its radius, with no approach to sweep, is a
        // ball at the flange: checked, not a panic.
        let stub = GripperModel {
            wrist_radius_m: 0.2,
            wrist_length_m: 0.0,
            ..g
        };
        among(&[], &[], |empty| {
            let ball = stub.check_sweep(&level(0.30), 0.04, 0.035, 0.0, 0.0, empty);
            assert_eq!(ball, Ok(()));
            let low = stub.check_sweep(&level(0.10), 0.04, 0.035, 0.0, 0.0, empty);
            assert_eq!(low, Err(Collision::Plane));
        });
        // An object point behind the swept palm, on the wrist's axis, blocks too.
        among(&[Point3::new(-0.20, 0.0, 0.10)], &[], |behind| {
            assert_eq!(sweep(0.10, &g, behind), Err(Collision::Object));
            assert_eq!(sweep(0.10, &no_wrist, behind), Ok(()));
        });
    }
}
