//! The wire layout of every message: type name, size, alignment, and each
//! field's offset, size and meaning, read from the compiled types (so they
//! cannot drift from the code). Another language's mirror of a message
//! (ctypes, a C struct) must match this to the byte; docs/schemas.md and
//! python/vantage/messages.py are generated from it, and
//! `schemas/layout.lock` holds the layouts the type names stand for: a test
//! fails when a layout changes while its type name (and so its version)
//! stays the same.

use crate::*;
use iceoryx2::prelude::ZeroCopySend;
use std::mem::{align_of, offset_of, size_of};

/// One field of a message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldLayout {
    /// Its name in the Rust struct.
    pub name: &'static str,
    /// Its Rust type.
    pub ty: &'static str,
    /// Bytes from the start of the message.
    pub offset: usize,
    /// Its size in bytes.
    pub size: usize,
    /// Its alignment in bytes.
    pub align: usize,
    /// What it holds, with its unit.
    pub what: &'static str,
}

/// One message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MessageLayout {
    /// The cross-language type name, with its version (`vantage.Tag.v1`).
    pub type_name: &'static str,
    /// The Rust struct.
    pub rust: &'static str,
    /// Its size in bytes.
    pub size: usize,
    /// Its alignment in bytes.
    pub align: usize,
    /// Its fields, in order.
    pub fields: Vec<FieldLayout>,
}

macro_rules! layout {
    ($t:ident { $($f:ident : $ft:ty => $what:expr),* $(,)? }) => {{
        // The listed type must be the field's type (this does not compile otherwise).
        $(let _: fn(&$t) -> &$ft = |m| &m.$f;)*
        MessageLayout {
            // SAFETY: type_name only returns the static name given by #[type_name].
            type_name: unsafe { <$t as ZeroCopySend>::type_name() },
            rust: stringify!($t),
            size: size_of::<$t>(),
            align: align_of::<$t>(),
            fields: vec![$(FieldLayout {
                name: stringify!($f),
                ty: stringify!($ft),
                offset: offset_of!($t, $f),
                size: size_of::<$ft>(),
                align: align_of::<$ft>(),
                what: $what,
            }),*],
        }
    }};
}

/// Every message type, in the order docs/schemas.md lists them.
pub fn messages() -> Vec<MessageLayout> {
    vec![
        layout!(Tag {
            run: u64 => "The run's numeric id (FNV-1a of its name, `vantage_runtime::RunId::as_u64`)",
            episode: u32 => "Episode index within the run",
            cycle: u32 => "0 for the initial view, k after the k-th move",
            attempt: u32 => "Increases each time the supervisor re-issues a request (after a timeout or an actor's death); answers to older attempts are ignored",
            _pad: u32 => "Explicit padding before the 8-byte `seed`; senders write 0",
            seed: u64 => "The trial's seed: every random draw of the episode derives from it",
            stamps_ns: [u64; MAX_STAGES] => "CLOCK_MONOTONIC ns at which each `Stage` finished (0: not yet)",
        }),
        layout!(CycleRequest {
            tag: Tag => "The cycle asked for: run, episode, cycle (0 for Start), attempt and trial seed",
            kind: u32 => "`RequestKind` as its integer",
            object_id: u32 => "Built-in object index (`vantage objects`)",
            initial_theta_rad: f64 => "Azimuth theta of the initial view, radians (Start only)",
            initial_phi_rad: f64 => "Polar angle phi of the initial view, radians (Start only)",
            direction: u32 => "The direction to move in (Step), `Direction` index",
            driven: u32 => "Move the arm with its motors, paced by the wall clock (realtime), or place the camera kinematically (lockstep, and a replayed move)",
            centre_m: [f64; 3] => "The viewsphere's centre (Step): the first view's object centroid, m",
            execution: u32 => "The grasp execution this request belongs to, 1 for the first grasp tried (Execute, Look); 0 while exploring",
            resume: u32 => "1 when a driven step resumes a move a restarted motion lost: the arm is where `resume_q` says, and moves on from there",
            gripper_pose: Pose => "The grasp to execute (Execute): gripper frame into world, x the closing axis, z the approach; the identity otherwise",
            width_m: f64 => "Distance between the grasp's contacts, metres (Execute); 0 otherwise",
            resume_q: [f64; 6] => "The arm's last reported joint angles, radians (when `resume` is 1)",
        }),
        layout!(CameraState {
            tag: Tag => "The request's tag, with the Motion stamp added",
            object_id: u32 => "Built-in object index of the spawned object (`vantage objects`)",
            replaced: u32 => "1 when the asked direction was refused and replaced",
            object_pose: Pose => "Object frame into world, settled on the table",
            camera_pose: Pose => "Camera (optical) frame into world at capture",
            view_rad: [f64; 2] => "Viewsphere position (theta, phi) of this cycle's view, radians",
            start_rad: [f64; 2] => "Viewsphere position (theta, phi) of the episode's initial view, radians",
            asked: u32 => "The direction the request asked for (`Direction` index; 0 for the initial view)",
            made: u32 => "The direction made, 0 to 7: `asked`, or its random replacement when `replaced` is 1",
            move_s: f64 => "Seconds the move took (simulated time when driven, 0 when placed)",
            fresh: u32 => "1 for a look after a failed grasp: fusion starts afresh from this frame and the grasp actor plans on it whether or not it finds a good grasp; else 0",
            _pad: u32 => "Explicit padding to a multiple of 8 bytes; senders write 0",
        }),
        layout!(FrameHeader {
            tag: Tag => "The cycle's tag, with the Capture and SensorSend stamps added",
            camera: CameraState => "The camera state the frame was rendered for",
            width: u32 => "Image width in pixels",
            height: u32 => "Image height in pixels",
            pixel_count: u32 => "Depths in the payload (`width * height`), so a reader can check for truncation",
            _pad: u32 => "Explicit padding, so the layout has no hidden bytes; senders write 0",
            fx: f32 => "Horizontal focal length, pixels",
            fy: f32 => "Vertical focal length, pixels",
            cx: f32 => "Principal point column, pixels (pixel u's centre is at u + 0.5)",
            cy: f32 => "Principal point row, pixels (pixel v's centre is at v + 0.5)",
            min_range_m: f32 => "Nearest depth the camera returns, metres; nearer surfaces read as no return",
            max_range_m: f32 => "Farthest depth the camera returns, metres; farther surfaces read as no return",
        }),
        layout!(FusedHeader {
            tag: Tag => "The frame's tag, with the Fusion stamp added",
            camera: CameraState => "The camera state of the frame just fused",
            plane: [f32; 4] => "Table plane n ",
            first_centroid: [f32; 3] => "The first view's object centroid: the viewsphere's centre",
            frames: u32 => "Frames fused in this episode so far, this one included (1 after the initial view)",
            object: u32 => "Number of object points, which open the payload (and of their normals, which follow them)",
            table: u32 => "Number of table points (the plane's inliers), after the normals",
            unexplored: u32 => "Number of unexplored points, which close the payload",
            voxel_size_m: f32 => "Side of fusion's voxels, metres (grasp synthesis judges pairs thinner than two of them at the contact across)",
        }),
        layout!(GraspReport {
            tag: Tag => "The fused cloud's tag, with the Grasp stamp added",
            success: u32 => "1 when a good grasp was found (then `failure` is 0), else 0",
            failure: u32 => "`GraspFailure` code",
            quality_deg: f64 => "Grasp quality, degrees in [0, 180]; on failure the best pair seen (0 for too few points)",
            gripper_pose: Pose => "Gripper frame into world (x closing axis, z approach, origin between the contacts); the identity when there is no grasp",
            width_m: f64 => "Distance between the two contacts, metres; 0 without a grasp",
            object_points: u32 => "Object points in the fused cloud the planner worked on",
            made: u32 => "The direction made to reach this view (`CameraState::made`; 0 for the initial view)",
            first_centroid: [f64; 3] => "The first view's object centroid (the viewsphere's centre), world frame, metres",
            view_rad: [f64; 2] => "Viewsphere position (theta, phi) of this view, radians",
            plan_count: u32 => "Grasps planned for execution in `plans`, best first (0 to `MAX_PLANS`)",
            _pad: u32 => "Explicit padding before the plans; senders write 0",
            plans: [GraspPlan; MAX_PLANS] => "The first `plan_count` are the planned grasps",
        }),
        layout!(StateMsg {
            tag: Tag => "The fused cloud's tag, with the Encoder stamp added",
            len: u32 => "How many of `values` are the state: `STATE_LEN` (52), or `STATE_CAPACITY` (60) with the encoder's `gains` (validated)",
            _pad: u32 => "Explicit padding; senders write 0",
            values: [f32; STATE_CAPACITY] => "The HAF values (docs/method.md section 7), all finite: 25 object then 25 unexplored cell heights (5 x 5 grids, index row * 5 + column; along a row world x, or the camera's right with the encoder's `frame = camera`), then delta theta in (-pi, pi] and delta phi (the camera frame: phi), radians; with `gains`, then each direction's information gain, 0 to 1; 0 after `len`",
        }),
        layout!(DirectionReport {
            tag: Tag => "The state's tag, with the Policy stamp added",
            direction: u32 => "The chosen `Direction` index, 0 to 7 (validated)",
            _pad: u32 => "Explicit padding to a multiple of 8 bytes; senders write 0",
        }),
        layout!(Notice {
            tag: Tag => "The tag of the cycle that could not be served",
            reason: u32 => "`NoticeReason` as its integer",
            _pad: u32 => "Explicit padding to a multiple of 8 bytes; senders write 0",
        }),
        layout!(ArmState {
            tag: Tag => "The tag of the request being served",
            q: [f64; 6] => "Joint angles, radians",
        }),
        layout!(Probe {
            tag: Tag => "The run; zeros otherwise, and the answering actor adds its stage's stamp",
            stage: u32 => "The `Stage` whose actor is to answer (validated); the others ignore it",
            _pad: u32 => "Explicit padding to a multiple of 8 bytes; senders write 0",
        }),
        layout!(GraspPlan {
            gripper_pose: Pose => "Gripper frame into world (x closing axis, z approach)",
            contacts_m: [[f64; 3]; 2] => "The two contacts, world frame, metres",
            width_m: f64 => "Distance between the contacts, metres",
            margin: f64 => "The planner's grip margin, the smaller of lift and torque margins (1 or more: it expects a hold); 0 for an unchecked grasp",
            quality_deg: f64 => "The pair's quality, degrees",
            checked: u32 => "1 when the approach was checked; 0 for the found grasp offered because no grasp had a clear approach (tried only first)",
            _pad: u32 => "Explicit padding to a multiple of 8 bytes; senders write 0",
        }),
        layout!(Text {
            len: u32 => "Bytes of `bytes` in use",
            bytes: [u8; TEXT_BYTES] => "The text (UTF-8, cut at a character boundary), then zeros",
        }),
        layout!(ExecutionReport {
            tag: Tag => "The Execute request's tag, with the Motion stamp added",
            execution: u32 => "The request's execution number (1 for the first grasp tried)",
            held: u32 => "1 when the grasp held (then `failure` is 0)",
            failure: u32 => "`ExecutionFailure` code",
            moved: u32 => "1 when the failed attempt moved the object (more than 5 mm or 3 degrees): the cloud is stale and the view must be looked at again",
            stopped: u32 => "1 when no further attempt can be made (the view cannot be reached again, or the object did not come to rest): `stopped_why` says why",
            _pad: u32 => "Explicit padding before the 8-byte lift; senders write 0",
            lift_m: f64 => "How far the object's centre of mass rose, metres",
            reason: Text => "What happened to the grasp, in words",
            stopped_why: Text => "Why no further attempt can be made (when `stopped` is 1)",
        }),
        layout!(Point {
            x: f32 => "x coordinate, metres",
            y: f32 => "y coordinate, metres",
            z: f32 => "z coordinate, metres",
        }),
        layout!(Pose {
            position_m: [f64; 3] => "Origin of the child frame in the parent frame, metres",
            orientation_xyzw: [f64; 4] => "Rotation of the child frame into the parent: a unit quaternion, (x, y, z, w) order (validation rejects a norm off 1 by more than 1e-6)",
        }),
        layout!(CloudHeader {
            run: u64 => "Run identifier (also in every service name of the run)",
            episode: u32 => "Episode index within the run",
            cycle: u32 => "Exploration cycle within the episode: 0 is the initial view",
            sequence: u64 => "Per-publisher sequence number; a repeat of a request reuses it",
            capture_time_ns: u64 => "When the depth frame was captured, CLOCK_MONOTONIC ns",
            camera_pose: Pose => "Camera frame into world frame at capture time",
            width: u32 => "Organised image size in pixels; `width * height` may exceed the point count when pixels without a return are dropped (then `organized` is 0)",
            height: u32 => "Organised image height in pixels (see `width`)",
            point_count: u32 => "Number of points in the payload, so a reader can check for truncation",
            organized: u32 => "1 when point `v * width + u` belongs to pixel (u, v)",
        }),
        layout!(CloudReceipt {
            run: u64 => "The cloud header's `run`, echoed",
            sequence: u64 => "The cloud header's `sequence`, echoed, so the sender can pair receipt and cloud",
            points: u64 => "Points in the payload as received",
            checksum: u64 => "[`crate::checksum`] of the points as read in place by the receiver",
            latency_ns: u64 => "Header stamp (send time) to receipt, ns",
            read_ns: u64 => "Receipt to end of the checksum pass over every point, ns",
            receiver_pid: u32 => "Receiver's pid, so a test can tell a restarted receiver from the old one",
            valid: u32 => "1 when the cloud passed validation, 0 when it was rejected",
        }),
    ]
}

/// A layout as one line of `schemas/layout.lock`.
pub fn lock_line(m: &MessageLayout) -> String {
    let fields: Vec<String> = m
        .fields
        .iter()
        .map(|f| format!("{}@{}+{}:{}", f.name, f.offset, f.size, f.ty))
        .collect();
    format!(
        "{} size={} align={} {}",
        m.type_name,
        m.size,
        m.align,
        fields.join(" ")
    )
}

/// docs/schemas.md: every message, field by field.
pub fn markdown(messages: &[MessageLayout]) -> String {
    let mut text = String::from(
        "# Message layouts\n\n\
         Generated from the compiled types by `schemas/src/layout.rs` (run\n\
         `VANTAGE_BLESS=1 cargo test -p vantage-schemas layout` after a change);\n\
         a test fails when this file or `schemas/layout.lock` is out of date, and\n\
         when a layout changes while its type name keeps its version.\n\n\
         Every message is `#[repr(C)]` with fixed-size fields only and explicit\n\
         padding (`_pad`, written 0), little-endian (x86-64 and aarch64), and is\n\
         published on iceoryx2 services named `vantage/RUN/TOPIC` under its type\n\
         name. A cloud is a slice of `vantage.Point.v1` (12 bytes, align 4) with\n\
         a header as iceoryx2's user header: `CloudHeader` (the probe's clouds)\n\
         or `FusedHeader` (`fused`: object points, then one unit normal per\n\
         object point, then table, then unexplored points). The sensor's\n\
         `frame` is a depth image, a slice of `f32` with `FrameHeader`: element\n\
         `v * width + u` is pixel (u, v)'s depth in metres, 0 where there is no\n\
         return, and the header's intrinsics turn it into a point. Another language's mirror\n\
         of a message must match its type name, size, alignment and every\n\
         offset, or iceoryx2 refuses to open the service.\n",
    );
    for m in messages {
        text += &format!(
            "\n## {} (`{}`): {} bytes, align {}\n\n| field | type | offset | size | align | meaning |\n|---|---|---:|---:|---:|---|\n",
            m.type_name, m.rust, m.size, m.align
        );
        for f in &m.fields {
            text += &format!(
                "| `{}` | `{}` | {} | {} | {} | {} |\n",
                f.name, f.ty, f.offset, f.size, f.align, f.what
            );
        }
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn repo(path: &str) -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("..")
            .join(path)
    }

    #[test]
    fn every_byte_of_every_message_belongs_to_a_listed_field() {
        for m in messages() {
            let mut end = 0;
            for f in &m.fields {
                assert_eq!(
                    f.offset, end,
                    "{}: a gap or an unlisted field before `{}`",
                    m.type_name, f.name
                );
                end = f.offset + f.size;
            }
            assert_eq!(
                end, m.size,
                "{}: bytes after the last listed field",
                m.type_name
            );
        }
    }

    #[test]
    fn layouts_change_only_with_their_versions_and_the_documents_are_current() {
        let now = messages();
        let lock_path = repo("schemas/layout.lock");
        let locked = std::fs::read_to_string(&lock_path).unwrap_or_default();
        let recorded = |name: &str| {
            locked
                .lines()
                .find(|l| l.split(' ').next() == Some(name))
                .map(str::to_string)
        };
        for m in &now {
            if let Some(line) = recorded(m.type_name) {
                assert_eq!(
                    line,
                    lock_line(m),
                    "the layout of {} changed while its type name did not: give it a new version in its #[type_name]",
                    m.type_name
                );
            }
        }
        let lock: String = now.iter().map(|m| lock_line(m) + "\n").collect();
        let doc = markdown(&now);
        let doc_path = repo("docs/schemas.md");
        let mirror = crate::python_mirror::python_module(&now).unwrap();
        let mirror_path = repo("python/vantage/messages.py");
        if std::env::var_os("VANTAGE_BLESS").is_some() {
            std::fs::write(&lock_path, &lock).unwrap();
            std::fs::write(&doc_path, &doc).unwrap();
            std::fs::write(&mirror_path, &mirror).unwrap();
        }
        assert_eq!(locked, lock, "schemas/layout.lock is out of date: run VANTAGE_BLESS=1 cargo test -p vantage-schemas layout");
        let written = std::fs::read_to_string(&doc_path).unwrap_or_default();
        assert_eq!(written, doc, "docs/schemas.md is out of date: run VANTAGE_BLESS=1 cargo test -p vantage-schemas layout");
        let written = std::fs::read_to_string(&mirror_path).unwrap_or_default();
        assert_eq!(written, mirror, "python/vantage/messages.py is out of date: run VANTAGE_BLESS=1 cargo test -p vantage-schemas layout");
    }
}
