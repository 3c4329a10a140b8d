//! The physics world: table, object, arm, gripper; moves, grasps, snapshots.

use crate::arm::{
    ArmConfig, ArmDesign, FINGER_HALF_M, FINGER_TRAVEL_M, JOINT_AXES, LINK_RADIUS_M, PALM_HALF_M,
};
use crate::profile::TimedPath;

mod planning;
use crate::error::PhysicsError;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
pub use planning::{PlannedMove, Route};
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};
use vantage_scene::camera::Table;
use vantage_scene::convert::{pose_from_glam, pose_to_glam};
use vantage_scene::objects::{ObjectModel, Part};

/// How physics time relates to the wall clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Clock {
    /// One physics step per `dt` of wall time (soft real time).
    Realtime,
    /// As fast as the machine steps, deterministic.
    Lockstep,
}

/// Motion settings; lengths in metres, times in seconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MotionConfig {
    /// Physics time step, seconds, in (0, 0.05] (default 1/240).
    pub dt_s: f64,
    /// Whether steps are paced by the wall clock (default lockstep).
    pub clock: Clock,
    /// The arm's geometry and drive settings.
    pub arm: ArmConfig,
    /// Linear-speed threshold of settling, m/s (default 2 mm/s): the object has
    /// settled once both its speeds stay below their thresholds for `settle_steps`.
    pub settle_linear_m_s: f64,
    /// Angular-speed threshold of settling, rad/s (default 0.02).
    pub settle_angular_rad_s: f64,
    /// Consecutive steps below both thresholds that count as settled (default 30).
    pub settle_steps: u32,
    /// Simulated time settling may take before it fails, seconds (default 5).
    pub settle_max_s: f64,
    /// Largest distance of a reached camera pose from its target, metres (default
    /// 5 mm); an inverse-kinematics solution must be within a fifth of it.
    pub pose_tolerance_m: f64,
    /// Largest angle of a reached camera pose from its target, degrees (default 2;
    /// a fifth of it for an inverse-kinematics solution).
    pub pose_tolerance_deg: f64,
    /// Longest a move may take before it is reported as failed.
    pub move_timeout_s: f64,
    /// Force each finger presses with once closed on the object, newtons
    /// (default 70: a Franka Hand grasps with up to 70 N continuous, a
    /// Robotiq 2F-85 with 20 to 235 N).
    pub grip_force_n: f64,
    /// Speed at which each finger closes until they stall on the object, m/s
    /// (default 0.075: a Robotiq 2F-85's fastest, 150 mm/s of opening; a
    /// Franka Hand's fingers move at 0.05 m/s each).
    pub close_speed_m_s: f64,
    /// An approach that ends farther than this from the grasp pose, metres
    /// (default 10 mm), or turned more than `blocked_deg` (default 10), was
    /// blocked by a collision.
    pub blocked_m: f64,
    /// See `blocked_m`, degrees.
    pub blocked_deg: f64,
    /// Speed of the lift, m/s (default 0.4): a lift of a few hundredths of a
    /// second would shake loose what a real lift holds (0.3 and 0.2 held no
    /// more).
    pub lift_speed_m_s: f64,
    /// Height above the table the hand crosses over the object at on its
    /// way to the pre-grasp pose, metres (default 0.35: above any object
    /// the 80 mm gripper can take).
    pub transit_height_m: f64,
    /// Speed of the hand along the approach from the pre-grasp pose, m/s
    /// (default 0.3; 0.2 and 0.1 held no more, 0.4 held the glass less).
    pub approach_speed_m_s: f64,
    /// Scale of the joints' acceleration limits for the approach and the
    /// lift, in (0, 1], as MoveIt's acceleration scaling (default 1: the
    /// datasheet's limits; 0.5 and 0.2 held no more, the approach and the
    /// lift being slow already by their speeds).
    pub grasp_accel_scale: f64,
    /// How much wider than the planned grasp the fingers open before the
    /// approach, per side, metres (default 15 mm; capped by the 80 mm stroke).
    pub preshape_margin_m: f64,
    /// How far an executed grasp lifts the object, metres (default 0.10).
    pub lift_m: f64,
    /// How long the lifted object is held before the grasp is judged, seconds (default 1).
    pub hold_s: f64,
    /// Distance of the pre-grasp pose back along the approach axis, metres (default 0.10).
    pub approach_offset_m: f64,
    /// Friction coefficient of the object (default 0.8: rubber on wood,
    /// glazed ceramic or glass, dry, is 0.6 to 0.9 in engineering tables).
    pub object_friction: f64,
    /// Friction coefficient of the finger pads and palm (default 1.0, the
    /// value VGN and GIGA simulate their grippers with). A contact between
    /// pad and object takes the smaller of the two.
    pub finger_friction: f64,
}

impl Default for MotionConfig {
    fn default() -> Self {
        Self {
            dt_s: 1.0 / 240.0,
            clock: Clock::Lockstep,
            arm: ArmConfig::default(),
            settle_linear_m_s: 2e-3,
            settle_angular_rad_s: 2e-2,
            settle_steps: 30,
            settle_max_s: 5.0,
            pose_tolerance_m: 0.005,
            pose_tolerance_deg: 2.0,
            move_timeout_s: 6.0,
            grip_force_n: 70.0,
            close_speed_m_s: 0.075,
            approach_speed_m_s: 0.3,
            grasp_accel_scale: 1.0,
            transit_height_m: 0.35,
            lift_speed_m_s: 0.4,
            blocked_m: 0.010,
            blocked_deg: 10.0,
            preshape_margin_m: 0.015,
            lift_m: 0.10,
            hold_s: 1.0,
            approach_offset_m: 0.10,
            object_friction: 0.8,
            finger_friction: 1.0,
        }
    }
}

/// Why a move did not happen.
#[derive(Debug, Clone, PartialEq)]
pub enum MoveError {
    /// No joint configuration within the limits reaches the pose.
    Unreachable {
        /// Why no solution was found.
        reason: String,
    },
    /// The motors did not bring the arm there in time.
    NotReached {
        /// Remaining distance from the target, metres.
        error_m: f64,
        /// Remaining angle from the target, degrees.
        error_deg: f64,
    },
    /// Every route there would bring the arm into the table or the object.
    Collides {
        /// Which part would hit what, and where.
        reason: String,
    },
    /// The observer stopped the move (its request was superseded).
    Halted {
        /// Simulated seconds the move ran.
        after_s: f64,
    },
}

impl std::fmt::Display for MoveError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MoveError::Unreachable { reason } => write!(f, "unreachable: {reason}"),
            MoveError::NotReached { error_m, error_deg } => write!(
                f,
                "not reached in time: {:.1} mm and {:.2} degrees off",
                error_m * 1e3,
                error_deg
            ),
            MoveError::Collides { reason } => write!(f, "no clear route: {reason}"),
            MoveError::Halted { after_s } => {
                write!(
                    f,
                    "stopped after {after_s:.2} s by its observer (superseded)"
                )
            }
        }
    }
}

impl std::error::Error for MoveError {}

/// What a move did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MoveReport {
    /// Physics steps taken (0 when placed kinematically).
    pub steps: u64,
    /// Simulated time the move took, seconds (0 when placed kinematically).
    pub sim_s: f64,
    /// Final distance of the moved frame from its target, metres.
    pub error_m: f64,
    /// Final angle of the moved frame from its target, degrees.
    pub error_deg: f64,
    /// Seconds the move's speed profile takes (the motors then settle on
    /// the goal; `sim_s` includes that).
    pub planned_s: f64,
    /// How the move was made.
    pub route: Route,
}

/// The named legs of a grasp's way in to its pre-grasp pose.
type Legs = Vec<(&'static str, Leg)>;

/// One move of a grasp's way in.
#[derive(Debug, Clone)]
enum Leg {
    /// To these joint angles, on a straight joint path.
    Joints([f64; 6]),
    /// The flange to this pose on a straight line.
    Line(Isometry3<f64>),
    /// Along these joint waypoints (a straight line solved in advance).
    Path(Vec<[f64; 6]>),
}

/// Why an executed grasp did not hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Failure {
    /// The arm has no joint solution for the pre-grasp, grasp or lift pose.
    Unreachable,
    /// The hand was stopped short of the grasp (by the object or the table).
    Blocked,
    /// The fingers closed without meeting the object.
    Missed,
    /// The object left the fingers during the lift or the hold.
    Slipped,
    /// The object stayed between the fingers but did not rise with them.
    Dropped,
}

impl Failure {
    /// The failure's name in reports.
    pub fn name(self) -> &'static str {
        match self {
            Failure::Unreachable => "unreachable",
            Failure::Blocked => "blocked",
            Failure::Missed => "missed",
            Failure::Slipped => "slipped",
            Failure::Dropped => "dropped",
        }
    }
}

/// The result of executing a grasp in physics.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspOutcome {
    /// Whether the grasp held: at the end of the hold both fingers touch the
    /// object, the gripper is not fully closed and the object rose at least
    /// 80% of `lift_m`.
    pub held: bool,
    /// Why it did not hold; `None` when it held.
    pub failure: Option<Failure>,
    /// How far the object rose, metres.
    pub lift_m: f64,
    /// What happened, in words (`lifted and held`, or why not).
    pub reason: String,
    /// Simulated seconds from the call to the judgement (a realtime clock
    /// paces the same steps): where a grasp's time goes is tuned on it.
    pub duration_s: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct Handles {
    table: RigidBodyHandle,
    base: RigidBodyHandle,
    links: [RigidBodyHandle; 6],
    joints: [MultibodyJointHandle; 6],
    fingers: [RigidBodyHandle; 2],
    finger_joints: [MultibodyJointHandle; 2],
    object: Option<RigidBodyHandle>,
}

#[derive(Serialize, Deserialize)]
struct Snapshot {
    physics: PhysicsWorld,
    handles: Handles,
    time_s: f64,
}

/// The start posture: folded up, the flange 0.36 m above the table pointing
/// down, well clear of the table and the object.
pub const HOME: [f64; 6] = [0.0, 1.2, -2.4, 0.0, 1.2, 0.0];

/// What a world tells the arm's joint angles to (see [`World::set_observer`]);
/// it answers whether the move under way may go on.
pub type JointObserver = Box<dyn FnMut(&[f64; 6]) -> bool>;

/// Physics steps between two reports of the joint angles: 20 ms at 240 Hz.
pub const OBSERVE_STEPS: u64 = 5;

/// The object's (linear, angular) damping: air and rolling resistance.
const OBJECT_DAMPING: (f32, f32) = (0.05, 0.3);

/// The simulated world.
pub struct World {
    /// The rapier world: bodies, colliders, joints.
    pub physics: PhysicsWorld,
    /// The motion settings (`clock` may be switched between moves).
    pub config: MotionConfig,
    /// The arm's design: geometry, gripper and camera mounts.
    pub design: ArmDesign,
    /// The joint motors use the contact gains (the hand is making contact).
    compliant: bool,
    /// Told the arm's joint angles every `OBSERVE_STEPS` steps (as a real
    /// arm's driver publishes its joint states).
    observer: Option<JointObserver>,
    /// The observer asked the move under way to stop.
    halted: bool,
    steps: u64,
    /// The fixed table.
    pub table: Table,
    h: Handles,
    time_s: f64,
}

/// A move has ended once its profile has and every joint is within this of
/// the goal, radians (0.11 degrees a joint: the base's alone moves the hand
/// 1.5 mm, all together a few at worst; a camera move must still end
/// within its 5 mm pose tolerance, `check_reached`). At 1 mrad the joint
/// motors' last settling took 22 ms a move, 0.5 s of the README's run.
const SETTLED_RAD: f64 = 2e-3;

/// A closing that changed the opening by less than this, metres, over the
/// last `STALL_S` has stalled on the object.
const STALL_M: f64 = 1e-4;
/// See `STALL_M`, seconds.
const STALL_S: f64 = 0.05;

fn v(x: f64, y: f64, z: f64) -> Vector {
    Vector::new(x as f32, y as f32, z as f32)
}

fn angle_deg(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    a.angle_to(b).to_degrees()
}

impl World {
    /// A world with the table and the arm at [`HOME`], fingers open, no object; a `dt_s`
    /// outside (0, 0.05] is refused.
    pub fn new(config: MotionConfig, table: Table) -> Result<Self, PhysicsError> {
        if !(config.dt_s > 0.0 && config.dt_s <= 0.05) {
            return Err(PhysicsError::Config {
                field: "dt_s",
                value: config.dt_s,
                range: "(0, 0.05]",
            });
        }
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::new(0.0, 0.0, -9.81);
        physics.integration_parameters.dt = config.dt_s as f32;
        // Stiffer contacts than rapier's 30 Hz default: at 30 Hz the 50 g
        // finger pads sank 3.5 mm into the object under a 40 N grip.
        physics
            .integration_parameters
            .contact_softness
            .natural_frequency = 120.0;
        // rapier recycles a contact pair's points (skips its narrow phase)
        // while the pair drifts less than a distance tuned for bodies a
        // metre across: 5 cm. Our pads and objects are centimetres, so a
        // pad closing or sliding 15 mm over a face kept the contact points
        // of its first touch (phantom blocks and slips) and round bases
        // rocked for ever; at 1 cm a 32-sided cylinder still did.
        // (Scaling all of rapier's tolerances instead, with a length unit
        // of 0.1, let a 300 mm bar fall through the table and thin lying
        // prisms rock.)
        physics
            .integration_parameters
            .normalized_contact_recycle_distance = 0.001;
        // Clustering merges a compound's manifolds that share a normal into
        // at most 4 points; a lying drill (a box and two cylinders on the
        // table) then rocked between its parts' contacts without settling.
        physics.integration_parameters.contact_clustering = false;
        // The top of the table is z = table.top_z_m.
        let thickness = 0.04;
        let table_body = physics.insert_body(RigidBodyBuilder::fixed().translation(v(
            0.0,
            0.0,
            table.top_z_m as f64 - thickness / 2.0,
        )));
        physics.insert_collider(
            ColliderBuilder::cuboid(table.half_x_m, table.half_y_m, thickness as f32 / 2.0)
                .friction(0.6)
                .collision_groups(InteractionGroups::new(
                    Group::GROUP_1,
                    Group::ALL,
                    InteractionTestMode::And,
                ))
                .build(),
            Some(table_body),
        );
        let design = ArmDesign::new(config.arm);
        let [bx, by, bz] = config.arm.base_m;
        let base = physics.insert_body(RigidBodyBuilder::fixed().translation(v(bx, by, bz)));
        // Arm links touch nothing: they only carry mass for the dynamics.
        // Gravity is compensated (scale 0), as a real arm controller does.
        let no_contact = InteractionGroups::none();
        // Palm and fingers touch the world (table, object) but not each other.
        let gripper_groups =
            InteractionGroups::new(Group::GROUP_2, Group::GROUP_1, InteractionTestMode::And);
        let mut parent = base;
        let mut at = Vector3::new(bx, by, bz);
        let offsets = design.joint_offsets();
        let mut links = Vec::new();
        let mut joints = Vec::new();
        for i in 0..6 {
            at += offsets[i];
            let link_len = if i + 1 < 6 {
                offsets[i + 1].norm().max(0.05)
            } else {
                0.05
            };
            let body = physics.insert_body(
                RigidBodyBuilder::dynamic()
                    .translation(v(at.x, at.y, at.z))
                    .gravity_scale(0.0)
                    .can_sleep(false),
            );

            // The forearm roll's link is a ball at the wrist centre, as a
            // wrist's housing is (a stub along the forearm reached 85 mm
            // past it, into the table under a level approach); the wrist
            // link's capsule ends at the flange (with its cap past it, it
            // reached through the palm to the finger roots, where a
            // grasped object sits).
            let seg = match i {
                3 => 0.0,
                4 => link_len - LINK_RADIUS_M,
                _ => link_len,
            };
            physics.insert_collider(
                ColliderBuilder::capsule_z(seg as f32 / 2.0, LINK_RADIUS_M as f32)
                    .translation(v(0.0, 0.0, -seg / 2.0))
                    .mass(4.0 - 0.5 * i as f32)
                    .collision_groups(no_contact)
                    .build(),
                Some(body),
            );
            let [lo, hi] = config.arm.limits_rad[i];
            let axis = JOINT_AXES[i];
            let joint = RevoluteJointBuilder::new(v(axis[0], axis[1], axis[2]))
                .local_anchor1(v(offsets[i].x, offsets[i].y, offsets[i].z))
                .local_anchor2(Vector::ZERO)
                .limits([lo as f32, hi as f32])
                .motor_position(0.0, config.arm.stiffness as f32, config.arm.damping as f32)
                .motor_max_force(config.arm.max_torque_nm as f32);
            let handle = physics
                .insert_multibody_joint(parent, body, joint)
                .ok_or(PhysicsError::Arm("rapier refused an arm joint"))?;
            links.push(body);
            joints.push(handle);
            parent = body;
        }
        let flange = parent;
        // Palm on the flange; two fingers on prismatic joints along the closing axis.
        physics.insert_collider(
            ColliderBuilder::cuboid(
                PALM_HALF_M[0] as f32,
                PALM_HALF_M[1] as f32,
                PALM_HALF_M[2] as f32,
            )
            .translation(v(0.0, 0.0, -PALM_HALF_M[2]))
            .friction(config.finger_friction as f32)
            .friction_combine_rule(CoefficientCombineRule::Min)
            .mass(0.4)
            .collision_groups(gripper_groups)
            .build(),
            Some(flange),
        );
        let mut fingers = Vec::new();
        let mut finger_joints = Vec::new();
        for side in [1.0f64, -1.0] {
            let body = physics.insert_body(
                RigidBodyBuilder::dynamic()
                    .translation(v(
                        at.x + side * (FINGER_TRAVEL_M + FINGER_HALF_M[0]),
                        at.y,
                        at.z - 2.0 * PALM_HALF_M[2] - FINGER_HALF_M[2],
                    ))
                    .gravity_scale(0.0)
                    .can_sleep(false)
                    .ccd_enabled(true),
            );
            physics.insert_collider(
                ColliderBuilder::cuboid(
                    FINGER_HALF_M[0] as f32,
                    FINGER_HALF_M[1] as f32,
                    FINGER_HALF_M[2] as f32,
                )
                .friction(config.finger_friction as f32)
                .friction_combine_rule(CoefficientCombineRule::Min)
                .mass(0.05)
                .collision_groups(gripper_groups)
                .build(),
                Some(body),
            );
            // Coordinate = distance of the finger's pad from the centre line.
            let joint = PrismaticJointBuilder::new(v(side, 0.0, 0.0))
                .local_anchor1(v(
                    side * FINGER_HALF_M[0],
                    0.0,
                    -2.0 * PALM_HALF_M[2] - FINGER_HALF_M[2],
                ))
                .local_anchor2(Vector::ZERO)
                .limits([0.0, FINGER_TRAVEL_M as f32])
                .motor_position(FINGER_TRAVEL_M as f32, 2000.0, 100.0)
                .motor_max_force(config.grip_force_n as f32);
            let handle = physics
                .insert_multibody_joint(flange, body, joint)
                .ok_or(PhysicsError::Arm("rapier refused a finger joint"))?;
            fingers.push(body);
            finger_joints.push(handle);
        }
        let mut world = World {
            physics,
            config,
            design,
            compliant: false,
            observer: None,
            halted: false,
            steps: 0,
            table,
            h: Handles {
                table: table_body,
                base,
                links: links
                    .try_into()
                    .map_err(|_| PhysicsError::Arm("six links"))?,
                joints: joints
                    .try_into()
                    .map_err(|_| PhysicsError::Arm("six joints"))?,
                fingers: fingers
                    .try_into()
                    .map_err(|_| PhysicsError::Arm("two fingers"))?,
                finger_joints: finger_joints
                    .try_into()
                    .map_err(|_| PhysicsError::Arm("two finger joints"))?,
                object: None,
            },
            time_s: 0.0,
        };
        // Start folded up and out of the camera's way, fingers open.
        world.set_joints_kinematic(&HOME);
        world.set_finger_opening(FINGER_TRAVEL_M);
        Ok(world)
    }

    /// Simulated time since the world was built, seconds.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    fn link_ids(&self) -> [usize; 6] {
        let mut ids = [0; 6];
        for (i, j) in self.h.joints.iter().enumerate() {
            ids[i] = self
                .physics
                .multibody_joints
                .get(*j)
                .map(|(_, id)| id)
                .unwrap_or(0);
        }
        ids
    }

    /// Arm joint angles, radians.
    pub fn joints(&self) -> [f64; 6] {
        let mut q = [0.0; 6];
        if let Some((mb, _)) = self.physics.multibody_joints.get(self.h.joints[0]) {
            for (i, id) in self.link_ids().iter().enumerate() {
                if let Some(link) = mb.link(*id) {
                    q[i] = link.joint.coords()[3] as f64;
                }
            }
        }
        q
    }

    /// Finger pad distances from the centre line, metres.
    pub fn fingers(&self) -> [f64; 2] {
        let mut f = [0.0; 2];
        for (k, j) in self.h.finger_joints.iter().enumerate() {
            if let Some((mb, id)) = self.physics.multibody_joints.get(*j) {
                if let Some(link) = mb.link(id) {
                    f[k] = link.joint.coords()[0] as f64;
                }
            }
        }
        f
    }

    /// Forward kinematics of the flange for joint angles `q` (world frame).
    pub fn flange_fk(&self, q: &[f64; 6]) -> Isometry3<f64> {
        self.design.flange_pose(q)
    }

    /// The flange pose as rapier has it now.
    pub fn flange_pose(&self) -> Isometry3<f64> {
        pose_from_glam(self.physics.bodies[self.h.links[5]].position())
    }

    /// The camera (optical) frame in the world, from the flange's pose in rapier now.
    pub fn camera_pose(&self) -> Isometry3<f64> {
        self.flange_pose() * self.design.camera_in_flange()
    }

    /// Where the flange must be for the camera to be at `camera`.
    pub fn flange_for_camera(&self, camera: &Isometry3<f64>) -> Isometry3<f64> {
        camera * self.design.camera_in_flange().inverse()
    }

    /// Inverse kinematics of the flange (closed form, `ik`): the solution
    /// within the joint limits nearest the current configuration.
    pub fn solve_ik(&self, target: &Isometry3<f64>) -> Result<[f64; 6], MoveError> {
        self.solve_ik_from(target, &self.joints())
    }

    /// The joint solution for `target` within the limits nearest `seed`:
    /// seeding with the previous waypoint's solution keeps a path on one branch.
    pub fn solve_ik_from(
        &self,
        target: &Isometry3<f64>,
        seed: &[f64; 6],
    ) -> Result<[f64; 6], MoveError> {
        crate::ik::nearest(&self.design, target, seed).map_err(|e| MoveError::Unreachable {
            reason: format!("no joint solution: {e}"),
        })
    }

    /// Puts the arm at `q` at once, without dynamics (the kinematic mode).
    pub fn set_joints_kinematic(&mut self, q: &[f64; 6]) {
        let (k, d) = self.gains();
        let (k, d) = (k as f32, d as f32);
        let current = self.joints();
        let ids = self.link_ids();
        if let Some((mb, _)) = self.physics.multibody_joints.get_mut(self.h.joints[0]) {
            let mut disp = vec![0.0f32; mb.ndofs()];
            for i in 0..6 {
                if let Some(link) = mb.link(ids[i]) {
                    disp[link.assembly_id()] = (q[i] - current[i]) as f32;
                }
            }
            mb.apply_displacements(&disp);
            for x in mb.generalized_velocity_mut().iter_mut() {
                *x = 0.0;
            }
            for i in 0..6 {
                if let Some(link) = mb.link_mut(ids[i]) {
                    link.joint
                        .data
                        .set_motor_position(JointAxis::AngX, q[i] as f32, k, d);
                }
            }
            mb.forward_kinematics(&self.physics.bodies, true);
            mb.update_rigid_bodies(&mut self.physics.bodies, false);
        }
    }

    fn set_finger_opening(&mut self, pad_m: f64) {
        let target = pad_m.clamp(0.0, FINGER_TRAVEL_M) as f32;
        for j in self.h.finger_joints {
            if let Some((mb, id)) = self.physics.multibody_joints.get_mut(j) {
                if let Some(link) = mb.link_mut(id) {
                    link.joint
                        .data
                        .set_motor_model(JointAxis::LinX, MotorModel::AccelerationBased)
                        .set_motor_position(JointAxis::LinX, target, 2000.0, 100.0);
                    link.joint
                        .data
                        .set_motor_max_force(JointAxis::LinX, self.config.grip_force_n as f32);
                }
            }
        }
    }

    /// The joint motors' stiffness and damping: compliant while the hand
    /// makes contact, stiff otherwise.
    fn gains(&self) -> (f64, f64) {
        let arm = &self.config.arm;
        match self.compliant {
            true => (arm.contact_stiffness, arm.contact_damping),
            false => (arm.stiffness, arm.damping),
        }
    }

    fn set_arm_targets(&mut self, q: &[f64; 6], velocity: &[f64; 6]) {
        let ids = self.link_ids();
        let (k, d) = self.gains();
        let (k, d) = (k as f32, d as f32);
        if let Some((mb, _)) = self.physics.multibody_joints.get_mut(self.h.joints[0]) {
            for i in 0..6 {
                if let Some(link) = mb.link_mut(ids[i]) {
                    link.joint.data.set_motor(
                        JointAxis::AngX,
                        q[i] as f32,
                        velocity[i] as f32,
                        k,
                        d,
                    );
                }
            }
        }
    }

    /// One physics step; in realtime mode it first waits for its wall-clock
    /// slot. Once the observer has halted the world, none: what is under way
    /// runs out at once, its result to be dropped.
    pub fn step(&mut self, pace: &mut Pacer) {
        if self.halted {
            return;
        }
        pace.wait(self.config.clock, self.config.dt_s);
        self.physics.step();
        self.time_s += self.config.dt_s;
        self.steps += 1;
        if self.steps.is_multiple_of(OBSERVE_STEPS) {
            self.observe();
        }
    }

    /// Tells the observer the joint angles now.
    pub fn observe(&mut self) {
        if let Some(mut tell) = self.observer.take() {
            self.halted |= !tell(&self.joints());
            self.observer = Some(tell);
        }
    }

    /// Whether the observer has halted the world (see [`World::step`]).
    pub fn halted(&self) -> bool {
        self.halted
    }

    /// Steps again after a halt: the observer's next request begins.
    pub fn clear_halt(&mut self) {
        self.halted = false;
    }

    /// Sets (or with None removes) the observer of the arm's joint angles,
    /// told every `OBSERVE_STEPS` physics steps; once it answers false, the
    /// world is halted until [`World::clear_halt`].
    pub fn set_observer(&mut self, observer: Option<JointObserver>) {
        self.observer = observer;
    }

    /// Steps `n` times.
    pub fn run(&mut self, n: u64) {
        let mut pace = Pacer::new();
        for _ in 0..n {
            self.step(&mut pace);
        }
    }

    /// Drives the arm to joint angles `q` with the joint motors (see [`World::drive_path`]).
    pub fn drive_joints(&mut self, q: &[f64; 6], timeout_s: f64) -> Result<MoveReport, MoveError> {
        self.drive_path(&[*q], timeout_s)
    }

    /// Drives the arm through the joint-space waypoints `path` with the joint
    /// motors: a piecewise-linear path timed by the joint speed limit, eased
    /// at both ends, then waits until the arm is at the last waypoint, has
    /// stopped short of it (held by a contact), or `timeout_s` has passed;
    /// the report's error says how far from the goal it ended. Physics
    /// steps the whole time (the object can be pushed, grasped).
    pub fn drive_path(
        &mut self,
        path: &[[f64; 6]],
        timeout_s: f64,
    ) -> Result<MoveReport, MoveError> {
        self.drive_path_within(path, timeout_s, 0.0, 1.0)
    }

    /// [`World::drive_path`] taking at least `min_duration_s` (a slow
    /// approach), with the acceleration limits scaled by `accel_scale`.
    fn drive_path_within(
        &mut self,
        path: &[[f64; 6]],
        timeout_s: f64,
        min_duration_s: f64,
        accel_scale: f64,
    ) -> Result<MoveReport, MoveError> {
        let goal = *path.last().ok_or(MoveError::Unreachable {
            reason: "empty path".into(),
        })?;
        let mut points = vec![self.joints()];
        points.extend_from_slice(path);
        let span = |a: &[f64; 6], b: &[f64; 6]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max)
        };
        let timed = TimedPath::new(&self.design, points, min_duration_s, accel_scale);
        let duration = timed.duration();
        let mut pace = Pacer::new();
        let t0 = self.time_s;
        let mut steps = 0u64;
        let mut previous = self.joints();
        let mut still = 0;
        let dt = self.config.dt_s;
        loop {
            // Aim at where the profile is at the end of this step, with its
            // velocity as the motors' velocity target: without that
            // feed-forward the damping makes the hand lag centimetres behind.
            let s = self.time_s - t0 + dt;
            let (target, velocity, accel) = timed.at(s);
            // The motors are acceleration-based PD loops: leading the target
            // by accel / stiffness feeds the profile's acceleration forward,
            // so the arm does not trail it and arrives with it.
            let k = self.gains().0;
            let lead: [f64; 6] = std::array::from_fn(|i| target[i] + accel[i] / k);
            self.set_arm_targets(&lead, &velocity);
            self.step(&mut pace);
            steps += 1;
            if self.halted {
                // The arm keeps its momentum into the next request, which
                // places it (a replay) or resumes from its reported state.
                let after_s = self.time_s - t0;
                return Err(MoveError::Halted { after_s });
            }
            let now = self.joints();
            let done = s >= duration;
            if done && span(&now, &goal) < SETTLED_RAD {
                break;
            }
            // Held off the goal by a contact (a finger on the object, the
            // object pushed against the table): once the arm has stopped,
            // waiting longer changes nothing; the caller judges the error.
            still = if span(&now, &previous) < 1e-4 {
                still + 1
            } else {
                0
            };
            previous = now;
            if done && still >= 20 {
                break;
            }
            // Out of time: the report's error says how far off it stayed.
            if self.time_s - t0 > duration + timeout_s {
                break;
            }
        }
        let reached = self.flange_pose();
        let want = self.flange_fk(&goal);
        Ok(MoveReport {
            steps,
            planned_s: duration,
            route: Route::Joint,
            sim_s: self.time_s - t0,
            error_m: (reached.translation.vector - want.translation.vector).norm(),
            error_deg: angle_deg(&reached.rotation, &want.rotation),
        })
    }

    /// Joint waypoints that carry the flange from its current pose to `target`
    /// along a straight line (orientation by slerp), at most 2 cm and 5 degrees
    /// apart, each solved from the one before.
    pub fn cartesian_path(&self, target: &Isometry3<f64>) -> Result<Vec<[f64; 6]>, MoveError> {
        self.cartesian_path_from(&self.joints(), target)
    }

    /// [`World::cartesian_path`] from the joint angles `start`.
    fn cartesian_path_from(
        &self,
        start: &[f64; 6],
        target: &Isometry3<f64>,
    ) -> Result<Vec<[f64; 6]>, MoveError> {
        let from = self.flange_fk(start);
        let dist = (target.translation.vector - from.translation.vector).norm();
        let ang = angle_deg(&from.rotation, &target.rotation);
        let n = ((dist / 0.02).max(ang / 5.0).ceil() as usize).max(1);
        let mut seed = *start;
        let mut path = Vec::with_capacity(n);
        for k in 1..=n {
            let s = k as f64 / n as f64;
            let pose = Isometry3::from_parts(
                Translation3::from(from.translation.vector.lerp(&target.translation.vector, s)),
                from.rotation.slerp(&target.rotation, s),
            );
            seed = self.solve_ik_from(&pose, &seed)?;
            path.push(seed);
        }
        Ok(path)
    }

    /// Moves the camera to `camera` (camera frame into world): inverse
    /// kinematics, then the motors drive the arm there while physics steps.
    /// With `kinematic`, the arm is placed at the solution at once.
    pub fn move_camera(
        &mut self,
        camera: &Isometry3<f64>,
        kinematic: bool,
    ) -> Result<MoveReport, MoveError> {
        let flange = self.flange_for_camera(camera);
        let report = if kinematic {
            let q = self.solve_ik(&flange)?;
            self.set_joints_kinematic(&q);
            MoveReport {
                steps: 0,
                sim_s: 0.0,
                error_m: 0.0,
                error_deg: 0.0,
                planned_s: 0.0,
                route: Route::Placed,
            }
        } else {
            // A straight camera path keeps the hand away from the table, which a
            // straight joint-space path does not.
            let path = self.cartesian_path(&flange)?;
            MoveReport {
                route: Route::Line,
                ..self.drive_path(&path, self.config.move_timeout_s)?
            }
        };
        self.check_reached(camera, report)
    }

    /// `report` with the camera's final error from `camera`; an error when
    /// it stayed outside the pose tolerances.
    fn check_reached(
        &self,
        camera: &Isometry3<f64>,
        report: MoveReport,
    ) -> Result<MoveReport, MoveError> {
        let reached = self.camera_pose();
        let error_m = (reached.translation.vector - camera.translation.vector).norm();
        let error_deg = angle_deg(&reached.rotation, &camera.rotation);
        if error_m > self.config.pose_tolerance_m || error_deg > self.config.pose_tolerance_deg {
            return Err(MoveError::NotReached { error_m, error_deg });
        }
        Ok(MoveReport {
            error_m,
            error_deg,
            ..report
        })
    }

    /// A move's outcome as text (for reports and tests).
    pub fn move_camera_report(&mut self, camera: &Isometry3<f64>) -> String {
        match self.move_camera(camera, false) {
            Ok(r) => format!(
                "moved: {:.2} mm, {:.3} degrees off",
                r.error_m * 1e3,
                r.error_deg
            ),
            Err(e) => e.to_string(),
        }
    }

    /// Whether the camera can be placed at `camera` (inverse kinematics only).
    pub fn reachable(&self, camera: &Isometry3<f64>) -> bool {
        self.solve_ik(&self.flange_for_camera(camera)).is_ok()
    }

    /// Puts `object` into the world at `pose` (object frame into world),
    /// replacing any earlier object, and steps until it rests on the table.
    /// Returns the settled pose.
    pub fn spawn_object(
        &mut self,
        object: &ObjectModel,
        pose: &Isometry3<f32>,
    ) -> Result<Isometry3<f64>, PhysicsError> {
        if let Some(old) = self.h.object.take() {
            self.physics.remove_body_with_colliders(old, true);
        }
        let shape = object_shape(object)?;
        let body = self.physics.insert_body(
            RigidBodyBuilder::dynamic()
                .pose(pose_to_glam(&pose.cast::<f64>()))
                .angular_damping(OBJECT_DAMPING.1)
                .linear_damping(OBJECT_DAMPING.0)
                .ccd_enabled(true),
        );
        self.physics.insert_collider(
            ColliderBuilder::new(shape)
                .mass(object.mass_kg)
                .friction(self.config.object_friction as f32)
                .collision_groups(InteractionGroups::new(
                    Group::GROUP_1,
                    Group::ALL,
                    InteractionTestMode::And,
                ))
                .build(),
            Some(body),
        );
        self.h.object = Some(body);
        self.settle()
    }

    /// Steps until the object's speeds stay below the settle thresholds.
    pub fn settle(&mut self) -> Result<Isometry3<f64>, PhysicsError> {
        let body = self.h.object.ok_or(PhysicsError::NoObject)?;
        self.settle_body(body)
    }

    fn settle_body(&mut self, body: RigidBodyHandle) -> Result<Isometry3<f64>, PhysicsError> {
        let max_steps = (self.config.settle_max_s / self.config.dt_s).ceil() as u64;
        let mut calm = 0;
        let mut pace = Pacer::new();
        for _ in 0..max_steps {
            self.step(&mut pace);
            let rb = &self.physics.bodies[body];
            let lin = rb.linvel().length() as f64;
            let ang = rb.angvel().length() as f64;
            let pose = pose_from_glam(rb.position());
            // Off the table or through it: no need to wait for it to stop.
            if pose.translation.z < self.table.top_z_m as f64 - 0.05 {
                return Err(PhysicsError::FellOff);
            }
            if lin < self.config.settle_linear_m_s && ang < self.config.settle_angular_rad_s {
                calm += 1;
                if calm >= self.config.settle_steps {
                    return Ok(pose);
                }
            } else {
                calm = 0;
            }
        }
        let rb = &self.physics.bodies[body];
        Err(PhysicsError::Unsettled {
            max_s: self.config.settle_max_s,
            linear_m_s: rb.linvel().length() as f64,
            angular_rad_s: rb.angvel().length() as f64,
        })
    }

    /// The object frame in the world now; `None` before an object is spawned.
    pub fn object_pose(&self) -> Option<Isometry3<f64>> {
        self.h
            .object
            .map(|b| pose_from_glam(self.physics.bodies[b].position()))
    }

    /// Object speeds (m/s, rad/s).
    pub fn object_speed(&self) -> Option<(f64, f64)> {
        self.h.object.map(|b| {
            let rb = &self.physics.bodies[b];
            (rb.linvel().length() as f64, rb.angvel().length() as f64)
        })
    }

    /// Serialises the whole physics state.
    pub fn snapshot(&self) -> Result<Vec<u8>, PhysicsError> {
        // PhysicsWorld skips its pipelines (caches only) when serialised.
        #[derive(Serialize)]
        struct SnapshotRef<'a> {
            physics: &'a PhysicsWorld,
            handles: &'a Handles,
            time_s: f64,
        }
        serde_json::to_vec(&SnapshotRef {
            physics: &self.physics,
            handles: &self.h,
            time_s: self.time_s,
        })
        .map_err(|source| PhysicsError::Snapshot {
            what: "taking",
            source,
        })
    }

    /// Restores a snapshot taken by [`World::snapshot`] of a world with the same configuration.
    pub fn restore(&mut self, bytes: &[u8]) -> Result<(), PhysicsError> {
        let s: Snapshot =
            serde_json::from_slice(bytes).map_err(|source| PhysicsError::Snapshot {
                what: "restoring",
                source,
            })?;
        self.physics = s.physics;
        self.h = s.handles;
        self.time_s = s.time_s;
        Ok(())
    }

    /// Executes a grasp: `gripper` is the gripper frame (x closing axis, z
    /// approach, origin between the pads) in the world and `width_m` the
    /// planned distance between the contacts. Opens to the width plus
    /// `preshape_margin_m` a side, moves to the pre-grasp pose
    /// `approach_offset_m` back along the approach, approaches, closes at
    /// `close_speed_m_s` until the fingers stall and then presses with
    /// `grip_force_n`, lifts by `lift_m` and holds for `hold_s`. See
    /// [`GraspOutcome`] for when the grasp held.
    pub fn execute_grasp(
        &mut self,
        gripper: &Isometry3<f64>,
        width_m: f64,
    ) -> Result<GraspOutcome, PhysicsError> {
        let t0 = self.time_s;
        let outcome = self.grasp_and_lift(gripper, width_m).map(|o| GraspOutcome {
            duration_s: self.time_s - t0,
            ..o
        });
        // Free-space moves again (a compliant arm lags its path by centimetres).
        self.compliant = false;
        if self.halted {
            return Err(PhysicsError::Halted);
        }
        outcome
    }

    fn grasp_and_lift(
        &mut self,
        gripper: &Isometry3<f64>,
        width_m: f64,
    ) -> Result<GraspOutcome, PhysicsError> {
        let body = self.h.object.ok_or(PhysicsError::NoObject)?;
        // The rise is the centre of mass's: an object that swings about the
        // grasp as it is lifted has not risen with the gripper.
        let start_z = self.physics.bodies[body].center_of_mass().z as f64;
        let outcome = |failure: Option<Failure>, lift_m: f64, reason: String| GraspOutcome {
            held: failure.is_none(),
            failure,
            lift_m,
            reason,
            duration_s: 0.0, // set by the caller
        };
        let (gripper, legs) = match self.quicker_way_in(gripper) {
            Ok(way) => way,
            Err((failure, reason)) => return Ok(outcome(Some(failure), 0.0, reason)),
        };
        let gripper = &gripper;
        if let Err((failure, reason)) = self.reach_grasp(gripper, legs, width_m) {
            return Ok(outcome(Some(failure), 0.0, reason));
        }
        let closed = self.close_fingers();
        if closed < 0.002 {
            let reason = "the fingers closed on nothing".to_string();
            return Ok(outcome(Some(Failure::Missed), 0.0, reason));
        }
        // Lift straight up in the world; under load the lift may end short
        // of its target, and the judgement below says so.
        let to_flange = self.design.gripper_in_flange().inverse();
        match self.cartesian_path(&(self.lifted(gripper) * to_flange)) {
            Ok(path) => {
                let min_s = self.config.lift_m / self.config.lift_speed_m_s;
                let scale = self.config.grasp_accel_scale;
                // A load the compliant joints sag under keeps them creeping
                // toward the target; the hold that follows keeps the same
                // target, so the lift ends with its profile and the hold
                // starts there: the hold's judgement says how high it got.
                let _ = self.drive_path_within(&path, 0.0, min_s, scale);
            }
            Err(e) => {
                return Ok(outcome(
                    Some(Failure::Unreachable),
                    0.0,
                    format!("lift pose {e}"),
                ))
            }
        }
        let mut pace = Pacer::new();
        for _ in 0..(self.config.hold_s / self.config.dt_s).round() as u64 {
            self.step(&mut pace);
        }
        let rise = self.physics.bodies[body].center_of_mass().z as f64 - start_z;
        let (failure, reason) = self.judge_hold(rise);
        Ok(outcome(failure, rise, reason))
    }

    /// Lets go after a grasp: the fingers open fully (at most half a second).
    /// What they held falls back to the table while the arm moves on; the
    /// caller's settle waits for it to rest.
    pub fn release(&mut self) {
        self.set_finger_opening(FINGER_TRAVEL_M);
        self.wait_fingers(FINGER_TRAVEL_M, 0.5);
    }

    /// A parallel-jaw grasp turned half a turn about its approach is the
    /// same grasp (the hand is symmetric): of the two, the one the arm
    /// drives in, approaches and lifts sooner, with its way in. (Near a
    /// wrist singularity one of them can lift on a joint path many times
    /// longer than the other's.)
    fn quicker_way_in(
        &self,
        gripper: &Isometry3<f64>,
    ) -> Result<(Isometry3<f64>, Legs), (Failure, String)> {
        let half_turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI);
        let turned = gripper * half_turn;
        match (self.way_in(gripper), self.way_in(&turned)) {
            (Ok((a, a_s)), Ok((b, b_s))) => Ok(if b_s < a_s {
                (turned, b)
            } else {
                (*gripper, a)
            }),
            (Ok((a, _)), _) => Ok((*gripper, a)),
            (Err(_), Ok((b, _))) => Ok((turned, b)),
            (Err(why), Err(_)) => Err(why),
        }
    }

    /// The legs to `gripper`'s pre-grasp pose, once the approach and the
    /// lift from there are known to be solvable, and the seconds the legs,
    /// the approach and the lift take by their profiles.
    fn way_in(&self, gripper: &Isometry3<f64>) -> Result<(Legs, f64), (Failure, String)> {
        let to_flange = self.design.gripper_in_flange().inverse();
        let approach_dir = gripper.rotation * Vector3::z();
        let pre = Isometry3::from_parts(
            Translation3::from(
                gripper.translation.vector - approach_dir * self.config.approach_offset_m,
            ),
            gripper.rotation,
        );
        let legs = self.transit_legs(&(pre * to_flange))?;
        let grasp_s = self.approach_and_lift_s(&legs, &(*gripper * to_flange))?;
        let transit_s = self.legs_duration_s(&legs);
        Ok((legs, transit_s + grasp_s))
    }

    /// Seconds the profiles of `legs` take, driven from here.
    fn legs_duration_s(&self, legs: &[(&'static str, Leg)]) -> f64 {
        let mut at = self.joints();
        let mut total = 0.0;
        for (_, leg) in legs {
            let points = match leg {
                Leg::Joints(q) => vec![at, *q],
                Leg::Path(path) => std::iter::once(at).chain(path.iter().copied()).collect(),
                Leg::Line(_) => continue, // not a transit leg
            };
            at = *points.last().unwrap_or(&at);
            total += TimedPath::new(&self.design, points, 0.0, 1.0).duration();
        }
        total
    }

    /// Opens the fingers to the pre-shape, then drives `legs` to the
    /// pre-grasp pose and the approach to `gripper`; an approach that
    /// something stops short is the grasp's failure.
    fn reach_grasp(
        &mut self,
        gripper: &Isometry3<f64>,
        mut legs: Legs,
        width_m: f64,
    ) -> Result<(), (Failure, String)> {
        let to_flange = self.design.gripper_in_flange().inverse();
        // The fingers pre-shape while the arm moves to the pre-grasp pose.
        let preshape = width_m / 2.0 + self.config.preshape_margin_m;
        self.set_finger_opening(preshape);
        legs.push(("approach", Leg::Line(*gripper * to_flange)));
        for (what, leg) in legs {
            if what == "approach" {
                self.wait_fingers(preshape, 0.5);
            }
            let path = match leg {
                Leg::Joints(q) => Ok(vec![q]),
                Leg::Line(flange) => self.cartesian_path(&flange),
                Leg::Path(path) => Ok(path),
            }
            .map_err(|e| (Failure::Unreachable, format!("{what} pose {e}")))?;
            // The approach is slow, as a real grasp's last centimetres are:
            // at speed the joints lag and the pads swing into the object.
            let (min_s, scale) = if what == "approach" {
                // From here on the hand makes contact: compliant joints.
                self.compliant = true;
                (
                    self.config.approach_offset_m / self.config.approach_speed_m_s,
                    self.config.grasp_accel_scale,
                )
            } else {
                (0.0, 1.0)
            };
            let before = self.object_pose();
            // A hand held off its path by a contact has stopped within a second.
            let report = self
                .drive_path_within(&path, 1.0, min_s, scale)
                .map_err(|e| (Failure::Blocked, format!("{what} move {e}")))?;
            // On the way to the pre-grasp pose nothing may touch the object.
            if what == "pre-grasp" {
                if let (Some(a), Some(b)) = (before, self.object_pose()) {
                    let shift = (a.translation.vector - b.translation.vector).norm();
                    if shift > 0.01 || a.rotation.angle_to(&b.rotation).to_degrees() > 5.0 {
                        return Err((
                            Failure::Blocked,
                            format!("the hand pushed the object {:.0} mm on its way to the pre-grasp pose", shift * 1e3),
                        ));
                    }
                }
            }
            // A hand brushed a few millimetres off its path still closes
            // where it is, as a compliant arm does; one stopped short is blocked.
            if report.error_m > self.config.blocked_m || report.error_deg > self.config.blocked_deg
            {
                let [palm, a, b] = self.hand_contacts();
                let hit = match (palm, a || b) {
                    (true, true) => "the palm and a finger hit the object",
                    (true, false) => "the palm hit the object",
                    (false, true) => "a finger hit the object",
                    (false, false) => "the hand hit the table or the object moved away",
                };
                return Err((
                    Failure::Blocked,
                    format!(
                        "{what} stopped {:.1} mm and {:.1} degrees short: {hit}",
                        report.error_m * 1e3,
                        report.error_deg
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The moves to the pre-grasp pose: the first clear of table and object
    /// of one joint move, one through the point above the pre-grasp pose at
    /// the transit height (the hand comes down onto it), and one up to that
    /// height, across and down; else the same three as straight lines, since
    /// a straight line from the camera's view can pass through the object.
    /// The arm stops at a route's corners: a path timed through a sharp
    /// corner would ask the joints for more than their acceleration limits.
    fn transit_legs(
        &self,
        pre_flange: &Isometry3<f64>,
    ) -> Result<Vec<(&'static str, Leg)>, (Failure, String)> {
        let transit = self.table.top_z_m as f64 + self.config.transit_height_m;
        let high = |p: &Isometry3<f64>| {
            let mut p = *p;
            p.translation.z = p.translation.z.max(transit);
            p
        };
        if let Ok(pre) = self.solve_ik(pre_flange) {
            let above = self.solve_ik_from(&high(pre_flange), &pre).ok();
            let up = self.solve_ik(&high(&self.flange_pose())).ok();
            let routes = [
                Some(vec![pre]),
                above.map(|a| vec![a, pre]),
                above.zip(up).map(|(a, u)| vec![u, a, pre]),
            ];
            for route in routes.into_iter().flatten() {
                if self.path_clear(&route).is_ok() {
                    return Ok(route
                        .into_iter()
                        .map(|q| ("pre-grasp", Leg::Joints(q)))
                        .collect());
                }
            }
        }
        self.straight_legs(&[high(&self.flange_pose()), high(pre_flange), *pre_flange])
    }

    /// Whether the approach from where `legs` end and the lift after it can
    /// be solved, so that the arm's planner refuses a grasp it cannot
    /// finish before the arm moves: every `Unreachable` failure is then a
    /// refusal that touched nothing. (Both are solved again from the arm's
    /// real state when driven; they fail there only if the compliant arm
    /// ended far from its plan.) If so, the seconds their profiles take.
    fn approach_and_lift_s(
        &self,
        legs: &[(&'static str, Leg)],
        grasp_flange: &Isometry3<f64>,
    ) -> Result<f64, (Failure, String)> {
        let mut at = self.joints();
        for (_, leg) in legs {
            match leg {
                Leg::Joints(q) => at = *q,
                Leg::Path(path) => at = *path.last().unwrap_or(&at),
                Leg::Line(flange) => {
                    at = *self
                        .cartesian_path_from(&at, flange)
                        .map_err(|e| (Failure::Unreachable, format!("pre-grasp pose {e}")))?
                        .last()
                        .unwrap_or(&at)
                }
            }
        }
        let approach = self
            .cartesian_path_from(&at, grasp_flange)
            .map_err(|e| (Failure::Unreachable, format!("approach pose {e}")))?;
        let grasped = *approach.last().unwrap_or(&at);
        let lift = self
            .cartesian_path_from(&grasped, &self.lifted(grasp_flange))
            .map_err(|e| (Failure::Unreachable, format!("lift pose {e}")))?;
        let c = &self.config;
        let timed = |from: [f64; 6], path: Vec<[f64; 6]>, min_s: f64| {
            let points = std::iter::once(from).chain(path).collect();
            TimedPath::new(&self.design, points, min_s, c.grasp_accel_scale).duration()
        };
        Ok(
            timed(at, approach, c.approach_offset_m / c.approach_speed_m_s)
                + timed(grasped, lift, c.lift_m / c.lift_speed_m_s),
        )
    }

    /// `pose` raised by the lift, straight up in the world (the gripper's
    /// frame or the flange's: both rise alike).
    fn lifted(&self, pose: &Isometry3<f64>) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::from(pose.translation.vector + Vector3::z() * self.config.lift_m),
            pose.rotation,
        )
    }

    /// The last resort: straight lines through `corners`, solved before the
    /// arm moves. A route that would push the object with the hand is not
    /// taken: the arm's planner refuses the grasp and the next is tried.
    fn straight_legs(
        &self,
        corners: &[Isometry3<f64>],
    ) -> Result<Vec<(&'static str, Leg)>, (Failure, String)> {
        let unreachable = |why: String| (Failure::Unreachable, why);
        let mut at = self.joints();
        let mut legs = Vec::new();
        let mut whole = Vec::new();
        for corner in corners {
            let path = self
                .cartesian_path_from(&at, corner)
                .map_err(|e| unreachable(format!("pre-grasp pose {e}")))?;
            at = *path.last().unwrap_or(&at);
            whole.extend_from_slice(&path);
            legs.push(("pre-grasp", Leg::Path(path)));
        }
        // The arm's links as well as the hand: they touch nothing in
        // physics, so a route through the table would otherwise be taken.
        // The fingers are checked as they are now: fully open (they start
        // so and a failed grasp's release opens them), not yet closed to
        // the pre-shape they reach on the way: wider, so as strict or more.
        self.path_clear(&whole).map_err(|e| {
            unreachable(format!(
                "no route to the pre-grasp pose: the straight one {e}"
            ))
        })?;
        Ok(legs)
    }

    /// Steps until both fingers are within 1 mm of `pad_m` or `max_s` passed.
    fn wait_fingers(&mut self, pad_m: f64, max_s: f64) {
        let mut pace = Pacer::new();
        let target = pad_m.clamp(0.0, FINGER_TRAVEL_M);
        for _ in 0..(max_s / self.config.dt_s).round() as u64 {
            if self.fingers().iter().all(|f| (f - target).abs() < 1e-3) {
                return;
            }
            self.step(&mut pace);
        }
    }

    /// Closes the fingers at `close_speed_m_s` with at most `grip_force_n`
    /// each: a velocity motor that stalls on the object then presses with
    /// its force bound, as a force-controlled gripper does. Returns the
    /// opening between the pads once they stop, metres.
    fn close_fingers(&mut self) -> f64 {
        let (speed, force) = (
            self.config.close_speed_m_s as f32,
            self.config.grip_force_n as f32,
        );
        for j in self.h.finger_joints {
            if let Some((mb, id)) = self.physics.multibody_joints.get_mut(j) {
                if let Some(link) = mb.link_mut(id) {
                    // A stiff velocity loop: the force bound, not the gain, sets the grip.
                    link.joint
                        .data
                        .set_motor_model(JointAxis::LinX, MotorModel::ForceBased)
                        .set_motor_velocity(JointAxis::LinX, -speed, 1.0e4)
                        .set_motor_max_force(JointAxis::LinX, force);
                }
            }
        }
        // Stalled once the opening has changed less than STALL_M over the
        // last STALL_S: the pads then press with the force bound. The
        // fingers' positions alone keep creeping as the compliant arm lets
        // the squeezed object centre itself between them, which changes
        // nothing about the grip.
        let window = (STALL_S / self.config.dt_s).round().max(1.0) as usize;
        let mut openings = std::collections::VecDeque::with_capacity(window + 1);
        let mut pace = Pacer::new();
        let opening = |f: [f64; 2]| f[0] + f[1];
        openings.push_back(opening(self.fingers()));
        let longest = FINGER_TRAVEL_M / self.config.close_speed_m_s + 0.5;
        for _ in 0..(longest / self.config.dt_s) as u64 {
            self.step(&mut pace);
            openings.push_back(opening(self.fingers()));
            if openings.len() > window {
                let oldest = openings.pop_front().unwrap_or_default();
                let newest = *openings.back().unwrap_or(&oldest);
                if (oldest - newest).abs() < STALL_M {
                    break;
                }
            }
        }
        opening(self.fingers())
    }

    /// The contact pair of the object with `collider`, if they are near.
    fn with_object(&self, collider: Option<ColliderHandle>) -> Option<&ContactPair> {
        let object = self.physics.bodies[self.h.object?].colliders().first()?;
        self.physics.contact_pair(collider?, *object)
    }

    /// The colliders of the palm and the two fingers.
    fn hand_colliders(&self) -> [Option<ColliderHandle>; 3] {
        // The flange carries its link's capsule (touching nothing) and the palm.
        let palm = self.physics.bodies[self.h.links[5]]
            .colliders()
            .iter()
            .copied()
            .find(|c| self.physics.colliders[*c].collision_groups().memberships == Group::GROUP_2);
        let finger = |k: usize| {
            self.physics.bodies[self.h.fingers[k]]
                .colliders()
                .first()
                .copied()
        };
        [palm, finger(0), finger(1)]
    }

    /// The normal force each finger presses on the object with in the last step, newtons.
    pub fn finger_forces(&self) -> [f64; 2] {
        let [_, a, b] = self.hand_colliders();
        let dt = self.config.dt_s;
        [a, b].map(|f| {
            self.with_object(f)
                .map_or(0.0, |pair| pair.total_impulse_magnitude() as f64 / dt)
        })
    }

    /// What of the hand touches the object now: the palm, the first finger, the second.
    pub fn hand_contacts(&self) -> [bool; 3] {
        self.hand_colliders().map(|c| {
            self.with_object(c)
                .is_some_and(|pair| pair.has_any_active_contact())
        })
    }

    /// The judgement at the end of the hold (the VGN / active_grasp protocol,
    /// made stricter): both fingers touch the object, the gripper is not
    /// fully closed, and the object rose at least 80% of the lift.
    fn judge_hold(&self, rise: f64) -> (Option<Failure>, String) {
        let [_, a, b] = self.hand_contacts();
        let touching = [a, b];
        let fingers = self.fingers();
        let opening = fingers[0] + fingers[1];
        let want = self.config.lift_m * 1e3;
        if opening < 0.002 {
            (
                Some(Failure::Slipped),
                "the fingers closed: the object slipped out".to_string(),
            )
        } else if !(touching[0] && touching[1]) {
            let n = touching.iter().filter(|&&t| t).count();
            (
                Some(Failure::Slipped),
                format!("{n} of 2 fingers touch the object at the end of the hold"),
            )
        } else if rise < 0.8 * self.config.lift_m {
            (
                Some(Failure::Dropped),
                format!("the object rose {:.0} mm of {want:.0}", rise * 1e3),
            )
        } else {
            (None, "lifted and held".to_string())
        }
    }
}

/// Paces steps to the wall clock in realtime mode; a no-op in lockstep.
pub struct Pacer {
    start: Instant,
    steps: u64,
    /// Steps that began later than their slot (realtime overruns).
    pub overruns: u64,
}

impl Default for Pacer {
    fn default() -> Self {
        Self::new()
    }
}

impl Pacer {
    /// A pacer whose first slot starts now.
    pub fn new() -> Self {
        Self {
            start: Instant::now(),
            steps: 0,
            overruns: 0,
        }
    }

    fn wait(&mut self, clock: Clock, dt: f64) {
        if clock == Clock::Realtime {
            let slot = self.start + Duration::from_secs_f64(dt * self.steps as f64);
            let now = Instant::now();
            if slot > now {
                std::thread::sleep(slot - now);
            } else if now - slot > Duration::from_secs_f64(dt) {
                self.overruns += 1;
            }
        }
        self.steps += 1;
    }
}

/// The object's rapier shape: a compound of its convex parts.
fn object_shape(object: &ObjectModel) -> Result<SharedShape, PhysicsError> {
    let mut shapes = Vec::new();
    let y_to_z = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
    for part in &object.parts {
        match part {
            Part::Cuboid { half, pose } => {
                shapes.push((
                    pose_to_glam(&pose.cast()),
                    SharedShape::cuboid(half.x, half.y, half.z),
                ));
            }
            Part::Cylinder {
                radius,
                half_height,
                pose,
            } => {
                // parry's cylinders run along y; ours along z.
                let p = pose.cast::<f64>() * y_to_z;
                shapes.push((
                    pose_to_glam(&p),
                    SharedShape::cylinder(*half_height, *radius),
                ));
            }
            Part::Hull { points } => {
                let pts: Vec<Vector> = points
                    .iter()
                    .map(vantage_scene::convert::point_to_glam)
                    .collect();
                let hull = SharedShape::convex_hull(&pts).ok_or_else(|| PhysicsError::Shape {
                    object: object.name.clone(),
                    reason: "its mesh has no convex hull",
                })?;
                // parry can merge a dense round hull (a 100k-triangle sphere)
                // down to no faces at all, which panics in the first step.
                if hull
                    .as_convex_polyhedron()
                    .is_some_and(|c| c.faces().len() < 4)
                {
                    return Err(PhysicsError::Shape {
                        object: object.name.clone(),
                        reason: "parry could not build its convex hull (too dense and round: simplify the mesh)",
                    });
                }
                shapes.push((Pose::IDENTITY, hull));
            }
        }
    }
    if shapes.is_empty() {
        return Err(PhysicsError::Shape {
            object: object.name.clone(),
            reason: "it has no collision parts",
        });
    }
    Ok(SharedShape::compound(shapes))
}
