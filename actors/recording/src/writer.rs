//! Writes the loop's messages into an MCAP file as they arrive.
//!
//! Each cycle's messages end with the grasp actor's report; the writer
//! closes its chunk there and flushes it to the file, so a recorder killed
//! mid-run leaves every finished cycle readable.

use crate::channels::*;
use crate::convert::{self, cube, entity, quality_color, WORLD};
use crate::error::RecordError;
use crate::records::{CameraRecord, ExecuteRecord, ExecutionRecord};
use foxglove::messages::{
    ArrowPrimitive, FrameTransforms, JointState, JointStates, Log, SceneUpdate, TextPrimitive,
};
use foxglove::Encode;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use serde_json::json;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use vantage_schemas::{
    monotonic_ns, ArmState, CameraState, Cloud, CycleRequest, DirectionReport, ExecutionReport,
    FrameHeader, FusedHeader, GraspReport, Pose, RequestKind, Stage, Tag,
};

/// What a recording holds beyond the default, and how the gripper is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordOptions {
    /// Record the raw depth clouds too, every `raw_stride`th valid point
    /// (0: not at all; they are 3.7 MB a frame at 640 x 480).
    pub raw_stride: usize,
    /// The grasp quality drawn green, degrees (the planner's threshold).
    pub threshold_deg: f64,
    /// Half extents of the palm box, metres (x along the closing axis).
    pub palm_half_m: [f64; 3],
    /// Half extents of a finger box, metres (thickness, width, depth).
    pub finger_half_m: [f64; 3],
    /// The gripper frame in the camera frame (fixed by the arm's design:
    /// the camera sits beside the palm).
    pub gripper_in_camera: Pose,
    /// Recording stops once less than this is free on its disk, bytes (the
    /// journal and the run's other files must still fit).
    pub min_free_bytes: u64,
}

/// An MCAP recording being written.
pub struct Recorder {
    path: PathBuf,
    mcap: mcap::Writer<BufWriter<File>>,
    channels: BTreeMap<&'static str, u16>,
    sequence: u32,
    options: RecordOptions,
    /// Unix time minus CLOCK_MONOTONIC, nanoseconds: the loop stamps the
    /// latter, viewers show the former.
    epoch_offset_ns: i128,
    /// The last camera position of each (episode, attempt): a move's start.
    last_camera: Option<(Tag, [f64; 3])>,
}

impl Recorder {
    /// Creates `path` (an existing file is refused: a restarted recorder
    /// writes the next free name, see [`next_free`]).
    pub fn create(path: &Path, options: RecordOptions) -> Result<Self, RecordError> {
        let file = File::options()
            .write(true)
            .create_new(true)
            .open(path)
            .map_err(|source| RecordError::Create {
                path: path.to_path_buf(),
                source,
            })?;
        let mcap = mcap::WriteOptions::new()
            .compression(None)
            .profile("")
            .library(concat!("vantage ", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .map_err(RecordError::write(path))?;
        let unix = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as i128);
        Ok(Self {
            path: path.to_path_buf(),
            mcap,
            channels: BTreeMap::new(),
            sequence: 0,
            options,
            epoch_offset_ns: unix - monotonic_ns() as i128,
            last_camera: None,
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes the run's identity as the file's metadata record.
    pub fn metadata(&mut self, entries: BTreeMap<String, String>) -> Result<(), RecordError> {
        let m = mcap::records::Metadata {
            name: "vantage".into(),
            metadata: entries,
        };
        self.mcap
            .write_metadata(&m)
            .map_err(RecordError::write(&self.path))
    }

    /// A CLOCK_MONOTONIC stamp (0: not stamped, taken as now) as Unix time.
    fn unix_ns(&self, monotonic: u64) -> u64 {
        let m = if monotonic == 0 {
            monotonic_ns()
        } else {
            monotonic
        };
        (m as i128 + self.epoch_offset_ns).max(0) as u64
    }

    fn channel<M: Encode>(&mut self, topic: &'static str) -> Result<u16, RecordError> {
        if let Some(id) = self.channels.get(topic) {
            return Ok(*id);
        }
        let schema = M::get_schema().ok_or(RecordError::NoSchema { topic })?;
        let schema_id = self
            .mcap
            .add_schema(&schema.name, &schema.encoding, &schema.data)
            .map_err(RecordError::write(&self.path))?;
        let id = self
            .mcap
            .add_channel(
                schema_id,
                topic,
                &M::get_message_encoding(),
                &BTreeMap::new(),
            )
            .map_err(RecordError::write(&self.path))?;
        self.channels.insert(topic, id);
        Ok(id)
    }

    fn write_bytes(
        &mut self,
        channel_id: u16,
        unix_ns: u64,
        data: &[u8],
    ) -> Result<(), RecordError> {
        self.sequence = self.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time: unix_ns,
            publish_time: unix_ns,
        };
        self.mcap
            .write_to_known_channel(&header, data)
            .map_err(RecordError::write(&self.path))
    }

    /// Writes one Foxglove message on `topic`.
    fn write<M: Encode>(
        &mut self,
        topic: &'static str,
        unix_ns: u64,
        msg: &M,
    ) -> Result<(), RecordError> {
        let id = self.channel::<M>(topic)?;
        let mut buf = Vec::with_capacity(msg.encoded_len().unwrap_or(256));
        msg.encode(&mut buf).map_err(|e| RecordError::Encode {
            topic,
            reason: e.to_string(),
        })?;
        self.write_bytes(id, unix_ns, &buf)
    }

    /// Writes one JSON record on `topic` (schema `name`, see [`crate::channels`]).
    fn write_json(
        &mut self,
        topic: &'static str,
        unix_ns: u64,
        value: &serde_json::Value,
    ) -> Result<(), RecordError> {
        let id = match self.channels.get(topic) {
            Some(id) => *id,
            None => {
                let (name, schema) = json_schema(topic);
                let schema_id = self
                    .mcap
                    .add_schema(name, "jsonschema", schema.as_bytes())
                    .map_err(RecordError::write(&self.path))?;
                let id = self
                    .mcap
                    .add_channel(schema_id, topic, "json", &BTreeMap::new())
                    .map_err(RecordError::write(&self.path))?;
                self.channels.insert(topic, id);
                id
            }
        };
        let data = serde_json::to_vec(value).map_err(|e| RecordError::Encode {
            topic,
            reason: e.to_string(),
        })?;
        self.write_bytes(id, unix_ns, &data)
    }

    /// Where camera and object are, and the move that brought the camera.
    pub fn camera(&mut self, c: &CameraState) -> Result<(), RecordError> {
        let t = self.unix_ns(c.tag.stamps_ns[Stage::Motion as usize]);
        let gripper = pose_of(&(iso(&c.camera_pose) * iso(&self.options.gripper_in_camera)));
        let tf = FrameTransforms {
            transforms: vec![
                convert::transform(CAMERA_FRAME, &c.camera_pose, t),
                convert::transform(GRIPPER_FRAME, &gripper, t),
                convert::transform(OBJECT_FRAME, &c.object_pose, t),
            ],
        };
        self.write(TF, t, &tf)?;
        self.write_json(CAMERAS, t, &json!(CameraRecord::of(c)))?;
        let here = c.camera_pose.position_m;
        let same_episode = |tag: &Tag| tag.episode == c.tag.episode && tag.attempt == c.tag.attempt;
        if let Some((tag, from)) = self.last_camera.filter(|(tag, _)| same_episode(tag)) {
            if c.tag.cycle > tag.cycle {
                let mv = move_entity(c, from, here, t);
                self.write(
                    MOVES,
                    t,
                    &SceneUpdate {
                        entities: vec![mv],
                        ..Default::default()
                    },
                )?;
            }
        }
        self.last_camera = Some((c.tag, here));
        Ok(())
    }

    /// The arm's joint angles during a driven move.
    pub fn arm(&mut self, a: &ArmState) -> Result<(), RecordError> {
        let t = self.unix_ns(0);
        let joints = JointStates {
            timestamp: Some(convert::timestamp(t)),
            joints: a
                .q
                .iter()
                .enumerate()
                .map(|(i, q)| JointState {
                    name: format!("joint{}", i + 1),
                    position: Some(*q),
                    ..Default::default()
                })
                .collect(),
        };
        self.write(JOINTS, t, &joints)
    }

    /// The raw depth cloud, when the options record it.
    pub fn frame(&mut self, f: &Cloud<'_, FrameHeader>) -> Result<(), RecordError> {
        let stride = self.options.raw_stride;
        if stride == 0 {
            return Ok(());
        }
        let h = f.header();
        let t = self.unix_ns(h.tag.stamps_ns[Stage::Capture as usize]);
        let (lo, hi) = (h.min_range_m, h.max_range_m);
        let valid = f.camera_points().filter(|p| p.z >= lo && p.z <= hi);
        let cloud = convert::cloud(CAMERA_FRAME, t, valid.step_by(stride));
        self.write(RAW_CLOUD, t, &cloud)
    }

    /// The fused episode: object, table and unexplored points, the plane.
    pub fn fused(&mut self, f: &Cloud<'_, FusedHeader>) -> Result<(), RecordError> {
        let h = *f.header();
        let t = self.unix_ns(h.tag.stamps_ns[Stage::Fusion as usize]);
        self.write(
            OBJECT_CLOUD,
            t,
            &convert::cloud(WORLD, t, f.object().iter().copied()),
        )?;
        self.write(
            TABLE_CLOUD,
            t,
            &convert::cloud(WORLD, t, f.table().iter().copied()),
        )?;
        self.write(
            UNEXPLORED_CLOUD,
            t,
            &convert::cloud(WORLD, t, f.unexplored().iter().copied()),
        )?;
        let plane = plane_entity(&h, t);
        self.write(
            PLANE,
            t,
            &SceneUpdate {
                entities: vec![plane],
                ..Default::default()
            },
        )
    }

    /// The planner's answer: the best grasp and the plans for execution,
    /// coloured by quality; then the cycle's record with its latencies.
    pub fn grasp(&mut self, g: &GraspReport) -> Result<(), RecordError> {
        let t = self.unix_ns(g.tag.stamps_ns[Stage::Grasp as usize]);
        let o = self.options;
        let mut found = entity("found".into(), t);
        if g.quality_deg > 0.0 {
            let c = quality_color(g.quality_deg, o.threshold_deg);
            found.cubes = gripper_cubes(&g.gripper_pose, g.width_m, c, &o);
            found
                .texts
                .push(label(&g.gripper_pose, format!("{:.0} deg", g.quality_deg)));
        }
        let mut entities = vec![found];
        for (i, p) in g.plans().iter().enumerate() {
            let mut e = entity(format!("plan {i}"), t);
            let c = quality_color(p.quality_deg, o.threshold_deg);
            e.cubes = gripper_cubes(&p.gripper_pose, p.width_m, c, &o);
            e.texts.push(label(
                &p.gripper_pose,
                format!("plan {i}: margin {:.1}", p.margin),
            ));
            entities.push(e);
        }
        // Plans of an earlier cycle do not linger.
        let deletions = vec![foxglove::messages::SceneEntityDeletion {
            timestamp: Some(convert::timestamp(t)),
            r#type: 1,
            id: String::new(),
        }];
        self.write(
            CANDIDATES,
            t,
            &SceneUpdate {
                deletions,
                entities,
            },
        )?;
        let record = cycle_record(g);
        self.write_json(CYCLES, t, &record)?;
        self.end_of_cycle()
    }

    /// A cycle (or a grasp) is complete: close its chunk so a kill cannot
    /// lose it, and stop before the disk fills.
    fn end_of_cycle(&mut self) -> Result<(), RecordError> {
        self.mcap.flush().map_err(RecordError::write(&self.path))?;
        let folder = self.path.parent().unwrap_or(Path::new("."));
        match free_bytes(folder) {
            Some(free) if free < self.options.min_free_bytes => Err(RecordError::DiskFull {
                path: self.path.clone(),
                free_mb: free >> 20,
                min_mb: self.options.min_free_bytes >> 20,
            }),
            _ => Ok(()),
        }
    }

    /// The policy's choice and its stages' latencies.
    pub fn direction(&mut self, d: &DirectionReport) -> Result<(), RecordError> {
        let s = |st: Stage| d.tag.stamps_ns[st as usize];
        let t = self.unix_ns(s(Stage::Policy));
        let ms = |a: Stage, b: Stage| span_ms(s(a), s(b));
        let record = json!({
            "episode": d.tag.episode, "cycle": d.tag.cycle, "attempt": d.tag.attempt,
            "direction": d.direction,
            "encoder_ms": ms(Stage::Fusion, Stage::Encoder),
            "policy_ms": ms(Stage::Encoder, Stage::Policy),
        });
        self.write_json(DIRECTIONS, t, &without_nulls(record))
    }

    /// A request to execute a grasp: the grasp chosen, drawn apart.
    pub fn request(&mut self, r: &CycleRequest) -> Result<(), RecordError> {
        if !matches!(r.kind(), Ok(RequestKind::Execute)) {
            return Ok(());
        }
        let t = self.unix_ns(r.tag.stamps_ns[Stage::Request as usize]);
        let mut e = entity("chosen".into(), t);
        let c = convert::color(0.2, 0.5, 1.0, 0.9);
        e.cubes = gripper_cubes(&r.gripper_pose, r.width_m, c, &self.options);
        e.texts.push(label(
            &r.gripper_pose,
            format!("executing grasp {}", r.execution),
        ));
        self.write(
            CHOSEN,
            t,
            &SceneUpdate {
                entities: vec![e],
                ..Default::default()
            },
        )?;
        let tf = FrameTransforms {
            transforms: vec![convert::transform(GRASP_FRAME, &r.gripper_pose, t)],
        };
        self.write(TF, t, &tf)?;
        self.write_json(EXECUTES, t, &json!(ExecuteRecord::of(r)))
    }

    /// What an executed grasp did, as a record and a log line.
    pub fn executed(&mut self, e: &ExecutionReport) -> Result<(), RecordError> {
        let t = self.unix_ns(e.tag.stamps_ns[Stage::Motion as usize]);
        let reason = e.reason.as_str().to_string();
        self.write_json(EXECUTIONS, t, &json!(ExecutionRecord::of(e)))?;
        let log = Log {
            timestamp: Some(convert::timestamp(t)),
            level: if e.held == 1 { 2 } else { 3 },
            message: format!(
                "episode {} grasp {}: {}",
                e.tag.episode,
                e.execution,
                if e.held == 1 {
                    "held".to_string()
                } else {
                    reason
                }
            ),
            name: "motion".into(),
            ..Default::default()
        };
        self.write(LOG, t, &log)?;
        self.end_of_cycle()
    }

    /// Writes the summary and closes the file.
    pub fn finish(mut self) -> Result<PathBuf, RecordError> {
        self.mcap.finish().map_err(RecordError::write(&self.path))?;
        Ok(self.path)
    }
}

/// Bytes free to an unprivileged writer on the file system of `dir`.
fn free_bytes(dir: &Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(dir.as_os_str().as_bytes()).ok()?;
    // SAFETY: statvfs writes only into the struct we pass; the path is a
    // NUL-terminated string that outlives the call.
    let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
    let rc = unsafe { libc::statvfs(c.as_ptr(), &mut st) };
    (rc == 0).then(|| st.f_bavail as u64 * st.f_frsize as u64)
}

/// The record without its null fields: a latency not measured is left out
/// (its schema says "number", which a viewer checks).
fn without_nulls(mut record: serde_json::Value) -> serde_json::Value {
    if let Some(fields) = record.as_object_mut() {
        fields.retain(|_, v| !v.is_null());
    }
    record
}

/// Milliseconds from stamp `a` to stamp `b`, when both are set in order.
fn span_ms(a: u64, b: u64) -> Option<f64> {
    (a > 0 && b >= a).then(|| (b - a) as f64 / 1e6)
}

/// The cycle's record: its tag, the planner's verdict and the stages'
/// latencies as `vantage run` counts them.
fn cycle_record(g: &GraspReport) -> serde_json::Value {
    let s = |st: Stage| g.tag.stamps_ns[st as usize];
    let ms = |a: Stage, b: Stage| span_ms(s(a), s(b));
    let moved = if g.tag.cycle == 0 {
        "start_ms"
    } else {
        "motion_ms"
    };
    without_nulls(json!({
        "episode": g.tag.episode, "cycle": g.tag.cycle, "attempt": g.tag.attempt,
        "seed": g.tag.seed,
        "success": g.success == 1, "quality_deg": g.quality_deg,
        "object_points": g.object_points, "plans": g.plan_count,
        moved: ms(Stage::Request, Stage::Motion),
        "render_ms": ms(Stage::Motion, Stage::Capture),
        "sensor_send_ms": ms(Stage::Capture, Stage::SensorSend),
        "fusion_ms": ms(Stage::SensorSend, Stage::Fusion),
        "grasp_ms": ms(Stage::Fusion, Stage::Grasp),
        "capture_to_grasp_ms": ms(Stage::Capture, Stage::Grasp),
        "stamps_ns": g.tag.stamps_ns,
    }))
}

fn iso(p: &Pose) -> Isometry3<f64> {
    let [x, y, z, w] = p.orientation_xyzw;
    Isometry3::from_parts(
        Translation3::from(p.position_m),
        UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
    )
}

fn pose_of(i: &Isometry3<f64>) -> Pose {
    let q = i.rotation.quaternion();
    Pose {
        position_m: i.translation.vector.into(),
        orientation_xyzw: [q.i, q.j, q.k, q.w],
    }
}

/// Palm and fingers of a gripper at `pose` opened to `width_m`, in the world.
fn gripper_cubes(
    pose: &Pose,
    width_m: f64,
    c: foxglove::messages::Color,
    o: &RecordOptions,
) -> Vec<foxglove::messages::CubePrimitive> {
    let g = iso(pose);
    let [ft, fw, fd] = o.finger_half_m;
    let [px, py, pz] = o.palm_half_m;
    let at = |x: f64, z: f64| convert::pose(&pose_of(&(g * Translation3::new(x, 0.0, z))));
    let side = width_m / 2.0 + ft;
    vec![
        cube(at(-side, 0.0), [2.0 * ft, 2.0 * fw, 2.0 * fd], c),
        cube(at(side, 0.0), [2.0 * ft, 2.0 * fw, 2.0 * fd], c),
        cube(at(0.0, -(fd + pz)), [2.0 * px, 2.0 * py, 2.0 * pz], c),
    ]
}

/// A text label beside a grasp.
fn label(pose: &Pose, text: String) -> TextPrimitive {
    let mut p = *pose;
    p.position_m[2] += 0.06;
    TextPrimitive {
        pose: Some(convert::pose(&p)),
        billboard: true,
        font_size: 12.0,
        scale_invariant: true,
        color: Some(convert::color(1.0, 1.0, 1.0, 1.0)),
        text,
    }
}

/// The move that brought the camera from `from`: an arrow, named by the
/// direction asked and the one made.
fn move_entity(
    c: &CameraState,
    from: [f64; 3],
    to: [f64; 3],
    t: u64,
) -> foxglove::messages::SceneEntity {
    let d = Vector3::from(to) - Vector3::from(from);
    let len = d.norm();
    let rot = UnitQuaternion::rotation_between(&Vector3::x(), &d).unwrap_or_else(|| {
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
    });
    let start = Pose {
        position_m: from,
        orientation_xyzw: {
            let q = rot.quaternion();
            [q.i, q.j, q.k, q.w]
        },
    };
    let mut e = entity(format!("move {}/{}", c.tag.episode, c.tag.cycle), t);
    e.arrows.push(ArrowPrimitive {
        pose: Some(convert::pose(&start)),
        shaft_length: (len - 0.02).max(0.0),
        shaft_diameter: 0.005,
        head_length: 0.02_f64.min(len),
        head_diameter: 0.012,
        color: Some(convert::color(1.0, 0.6, 0.0, 1.0)),
    });
    let names = ["N", "NE", "E", "SE", "S", "SW", "W", "NW"];
    let name = |i: u32| names.get(i as usize).copied().unwrap_or("?");
    let mut mid = Pose::IDENTITY;
    mid.position_m = ((Vector3::from(from) + Vector3::from(to)) / 2.0).into();
    e.texts.push(TextPrimitive {
        pose: Some(convert::pose(&mid)),
        billboard: true,
        font_size: 12.0,
        scale_invariant: true,
        color: Some(convert::color(1.0, 0.6, 0.0, 1.0)),
        text: format!("asked {}, made {}", name(c.asked), name(c.made)),
    });
    e
}

/// The table plane as a thin square around where its normal meets the
/// first view's centroid.
fn plane_entity(h: &FusedHeader, t: u64) -> foxglove::messages::SceneEntity {
    let n = Vector3::new(h.plane[0] as f64, h.plane[1] as f64, h.plane[2] as f64);
    let mut e = entity("table plane".into(), t);
    let Some(n) = nalgebra::Unit::try_new(n, 1e-9) else {
        return e;
    };
    let c = Vector3::from(h.first_centroid.map(|v| v as f64));
    // The point of the plane n.x + d = 0 nearest the centroid.
    let on = c - n.into_inner() * (n.dot(&c) + h.plane[3] as f64);
    let rot = UnitQuaternion::rotation_between(&Vector3::z(), &n).unwrap_or_default();
    let p = pose_of(&Isometry3::from_parts(Translation3::from(on), rot));
    e.cubes.push(cube(
        convert::pose(&p),
        [0.5, 0.5, 0.001],
        convert::color(0.5, 0.5, 0.6, 0.3),
    ));
    e
}

/// The next file name free beside `path`: `path` itself, else `stem.1.mcap`,
/// `stem.2.mcap`, ... (a restarted recorder does not overwrite the file its
/// predecessor was cut off in).
pub fn next_free(path: &Path) -> PathBuf {
    if !path.exists() {
        return path.to_path_buf();
    }
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("recording");
    let ext = path.extension().and_then(|s| s.to_str()).unwrap_or("mcap");
    (1..)
        .map(|i| path.with_file_name(format!("{stem}.{i}.{ext}")))
        .find(|p| !p.exists())
        .unwrap_or_else(|| path.to_path_buf())
}
