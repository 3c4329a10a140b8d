//! The gripper model (palm and two fingers) and its collision check against
//! the object, the table and the unexplored region.

use crate::fusion::Plane;
use crate::kdtree::Index;
use crate::P3;
use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};

/// Gripper geometry, metres (METHOD.md section 6 defaults).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GripperModel {
    pub finger_width_m: f32,
    pub finger_depth_m: f32,
    pub finger_thickness_m: f32,
    pub palm_m: [f32; 3],
    /// Gap between a contact and its finger pad.
    pub pad_clearance_m: f32,
    /// No part may come closer to the table plane than this.
    pub table_margin_m: f32,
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
    pub object: &'a [P3],
    pub object_index: &'a Index,
    pub table: &'a [P3],
    pub table_index: &'a Index,
    pub unexplored: &'a [P3],
    pub unexplored_index: &'a Index,
    pub plane: &'a Plane,
}

/// Why a pose collides (for diagnostics and tests).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Collision {
    Object,
    Table,
    Plane,
    Unexplored,
}

impl GripperModel {
    fn boxes(&self, width: f32) -> [GBox; 3] {
        let t = self.finger_thickness_m;
        let off = width / 2.0 + self.pad_clearance_m + t / 2.0;
        let finger_h = Vector3::new(t / 2.0, self.finger_width_m / 2.0, self.finger_depth_m / 2.0);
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

    /// Checks the gripper at `pose` (gripper frame into world; x closing,
    /// z approach, origin between the contacts) opened to `width`.
    pub fn check(&self, pose: &Isometry3<f32>, width: f32, obstacles: &Obstacles) -> Result<(), Collision> {
        let boxes = self.boxes(width);
        // Plane penetration first: cheapest and most common (approaches from below).
        for b in &boxes {
            if b.corners().any(|c| obstacles.plane.height(&(pose * c)) < self.table_margin_m) {
                return Err(Collision::Plane);
            }
        }
        let inv = pose.inverse();
        let centre = Point3::from(pose.translation.vector);
        let reach = self.reach(width);
        // Between the pads lies what is being grasped: not a collision.
        let closing = GBox {
            c: Vector3::zeros(),
            h: Vector3::new(width / 2.0 + self.pad_clearance_m, self.finger_width_m / 2.0, self.finger_depth_m / 2.0),
        };
        let hit = |cloud: &[P3], index: &Index, skip_closing: bool| {
            index.within(&centre, reach).into_iter().any(|i| {
                let p = inv * cloud[i];
                !(skip_closing && closing.contains(&p)) && boxes.iter().any(|b| b.contains(&p))
            })
        };
        if hit(obstacles.table, obstacles.table_index, false) {
            return Err(Collision::Table);
        }
        if hit(obstacles.object, obstacles.object_index, true) {
            return Err(Collision::Object);
        }
        if hit(obstacles.unexplored, obstacles.unexplored_index, false) {
            return Err(Collision::Unexplored);
        }
        Ok(())
    }
}
