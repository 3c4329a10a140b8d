//! The arm's design: a six-joint (yaw, pitch, pitch, roll, pitch, roll) arm
//! hanging from a gantry above the table, its wrist flange with the gripper
//! and the camera.
//!
//! Why overhead: the camera must reach a whole band of the viewsphere around
//! the object (every azimuth, polar angles 5 to 80 degrees) while looking at
//! its centre. An arm hanging above the object treats every azimuth alike; a
//! table-mounted arm beside the object cannot look back at it from the far
//! side at low polar angles without folding over it.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// Geometry and drive settings of the arm; lengths in metres, angles in radians.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ArmConfig {
    /// Where the first joint hangs, world frame.
    pub base_m: [f64; 3],
    /// Base to shoulder, metres (default 0.10).
    pub base_offset_m: f64,
    /// Shoulder to elbow, metres (default 0.48).
    pub upper_arm_m: f64,
    /// Elbow to wrist centre, metres (default 0.45).
    pub forearm_m: f64,
    /// Wrist centre to flange, metres (default 0.10).
    pub wrist_m: f64,
    /// Joint limits, per joint, [lower, upper].
    pub limits_rad: [[f64; 2]; 6],
    /// Position-motor stiffness of every joint in free-space moves, per
    /// second squared (default 20000: a stiff position servo that ends a
    /// move within a few per cent of its profile's time).
    pub stiffness: f64,
    /// Position-motor damping of every joint in free-space moves (default 400).
    pub damping: f64,
    /// Stiffness while the hand makes contact: the approach, the grip, the
    /// lift and the hold (default 4000: compliant, as an impedance-controlled
    /// arm grasps, so that a hand that meets the object is held off its path
    /// instead of shoving the object).
    pub contact_stiffness: f64,
    /// Damping while the hand makes contact (default 400).
    pub contact_damping: f64,
    /// Largest torque of every joint motor, N m (default 400).
    pub max_torque_nm: f64,
    /// Joint speed limits, rad/s, per joint (default: the Franka Emika
    /// Panda's datasheet limits of its joints 1, 2, 4, 5, 6 and 7, which
    /// move as ours do: 2.175, 2.175, 2.175, 2.61, 2.61, 2.61).
    pub max_speed_rad_s: [f64; 6],
    /// Joint acceleration limits, rad/s^2, per joint (default: the same
    /// Panda joints' 15, 7.5, 12.5, 15, 20, 20).
    pub max_accel_rad_s2: [f64; 6],
}

impl Default for ArmConfig {
    fn default() -> Self {
        let pi = std::f64::consts::PI;
        Self {
            base_m: [0.0, 0.0, 0.90],
            base_offset_m: 0.10,
            upper_arm_m: 0.48,
            forearm_m: 0.45,
            wrist_m: 0.10,
            // The yaw and the two rolls turn a full turn each way, as every
            // joint of a UR5e does: with half a turn each way, the camera
            // circling the object meets a seam where the yaw must swing
            // back a whole turn.
            limits_rad: [
                [-2.0 * pi, 2.0 * pi],
                [-2.2, 2.2],
                [-2.8, 2.8],
                [-2.0 * pi, 2.0 * pi],
                [-2.2, 2.2],
                [-2.0 * pi, 2.0 * pi],
            ],
            stiffness: 20000.0,
            damping: 400.0,
            contact_stiffness: 4000.0,
            contact_damping: 400.0,
            max_torque_nm: 400.0,
            max_speed_rad_s: [2.175, 2.175, 2.175, 2.61, 2.61, 2.61],
            max_accel_rad_s2: [15.0, 7.5, 12.5, 15.0, 20.0, 20.0],
        }
    }
}

/// Joint axes in the link frames (all aligned with the world at zero angles,
/// the arm hanging straight down).
pub const JOINT_AXES: [[f64; 3]; 6] = [
    [0.0, 0.0, 1.0],
    [0.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
];

/// The gripper and camera on the flange.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmDesign {
    /// The arm's geometry and drive settings.
    pub config: ArmConfig,
}

/// Palm 100 x 20 x 20 mm, fingers 20 wide, 40 deep, 10 thick (docs/method.md section 6).
pub const PALM_HALF_M: [f64; 3] = [0.05, 0.01, 0.01];
/// Half extents of each finger box, metres: thickness (along the closing axis), width,
/// and depth (along the fingers).
pub const FINGER_HALF_M: [f64; 3] = [0.005, 0.01, 0.02];
/// Radius of the arm links' capsules, which the route checks keep off the
/// table and the object (70 mm across).
pub const LINK_RADIUS_M: f64 = 0.035;
/// Largest finger travel from the centre line: a full opening of 80 mm.
pub const FINGER_TRAVEL_M: f64 = 0.04;

impl ArmDesign {
    /// The design of an arm with `config`.
    pub fn new(config: ArmConfig) -> Self {
        Self { config }
    }

    /// Joint positions at zero angles relative to the base, one per joint.
    pub fn joint_offsets(&self) -> [Vector3<f64>; 6] {
        let c = &self.config;
        [
            Vector3::new(0.0, 0.0, -c.base_offset_m),
            Vector3::zeros(),
            Vector3::new(0.0, 0.0, -c.upper_arm_m),
            Vector3::new(0.0, 0.0, -c.forearm_m),
            Vector3::zeros(),
            Vector3::new(0.0, 0.0, -c.wrist_m),
        ]
    }

    /// The frame of each joint's link at angles `q`, world frame: link `i`
    /// turns about joint `i`; the last is the flange.
    pub fn link_frames(&self, q: &[f64; 6]) -> [Isometry3<f64>; 6] {
        let [bx, by, bz] = self.config.base_m;
        let mut pose = Isometry3::translation(bx, by, bz);
        let offsets = self.joint_offsets();
        std::array::from_fn(|i| {
            let axis = nalgebra::Unit::new_normalize(Vector3::from(JOINT_AXES[i]));
            pose = pose
                * Translation3::from(offsets[i])
                * UnitQuaternion::from_axis_angle(&axis, q[i]);
            pose
        })
    }

    /// The flange frame at joint angles `q` (forward kinematics).
    pub fn flange_pose(&self, q: &[f64; 6]) -> Isometry3<f64> {
        self.link_frames(q)[5]
    }

    /// Camera frame (optical: x right, y down, z forward) in the flange frame:
    /// beside the palm, looking along the fingers (flange -z).
    pub fn camera_in_flange(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(0.0, 0.05, -0.02),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
        )
    }

    /// Gripper frame (origin between the finger pads, x closing axis, z the
    /// approach direction, along the fingers) in the flange frame.
    pub fn gripper_in_flange(&self) -> Isometry3<f64> {
        let depth = 2.0 * PALM_HALF_M[2] + FINGER_HALF_M[2];
        Isometry3::from_parts(
            Translation3::new(0.0, 0.0, -depth),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
        )
    }
}
