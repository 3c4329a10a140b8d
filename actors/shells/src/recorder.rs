//! The recorder actor: subscribes to the loop's topics beside the actors
//! that use them and writes every checked message into an MCAP file
//! (`vantage_recording`). It publishes nothing, so the loop's path is the
//! same with or without it.

use crate::config_params::param;
use crate::shell::{check_cloud, say, Actor, Checked, Inbox, Label, Labelled, Ports, Rejected};
use crate::wire::to_pose;
use crate::{topics, ActorKind, ShellError};
use std::collections::BTreeMap;
use std::path::PathBuf;
use vantage_physics::arm::{ArmConfig, ArmDesign, FINGER_HALF_M, PALM_HALF_M};
use vantage_recording::{next_free, RecordOptions, Recorder as Writer};
use vantage_runtime::descriptor::{ParamKind, ParamSpec, ParamValue, Params};
use vantage_runtime::port::{SliceSubscriber, Subscriber, Wakeable};
use vantage_schemas::{
    ArmState, CameraState, Cloud, CycleRequest, DirectionReport, ExecutionReport, FrameHeader,
    FusedHeader, GraspReport, Point, Validate,
};

/// The recorder actor.
pub struct Recorder {
    writer: Option<Writer>,
}

/// A message the recorder heard, checked. (A grasp report, with its eight
/// plans, is much larger than the rest; each message lives only while it is
/// written, so it stays on the stack rather than boxed per message.)
#[allow(clippy::large_enum_variant)]
pub enum Heard<'m> {
    /// The supervisor's request.
    Request(CycleRequest),
    /// Motion's camera and object poses.
    Camera(CameraState),
    /// The arm's joints during a driven move.
    Arm(ArmState),
    /// The sensor's raw cloud.
    Frame(Cloud<'m, FrameHeader>),
    /// Fusion's fused episode.
    Fused(Cloud<'m, FusedHeader>),
    /// The grasp actor's answer.
    Grasp(GraspReport),
    /// The policy's direction.
    Direction(DirectionReport),
    /// Motion's report of an executed grasp.
    Executed(ExecutionReport),
}

/// A message the recorder heard, before its checks.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy)]
pub enum HeardRaw {
    /// See [`Heard::Request`].
    Request(CycleRequest),
    /// See [`Heard::Camera`].
    Camera(CameraState),
    /// See [`Heard::Arm`].
    Arm(ArmState),
    /// The header of a raw cloud.
    Frame(FrameHeader),
    /// The header of a fused cloud.
    Fused(FusedHeader),
    /// See [`Heard::Grasp`].
    Grasp(GraspReport),
    /// See [`Heard::Direction`].
    Direction(DirectionReport),
    /// See [`Heard::Executed`].
    Executed(ExecutionReport),
}

impl Labelled for HeardRaw {
    fn label(&self) -> Label {
        match self {
            HeardRaw::Request(m) => m.label(),
            HeardRaw::Camera(m) => m.label(),
            HeardRaw::Arm(m) => m.label(),
            HeardRaw::Frame(m) => m.label(),
            HeardRaw::Fused(m) => m.label(),
            HeardRaw::Grasp(m) => m.label(),
            HeardRaw::Direction(m) => m.label(),
            HeardRaw::Executed(m) => m.label(),
        }
    }
}

impl Labelled for Heard<'_> {
    fn label(&self) -> Label {
        match self {
            Heard::Request(m) => m.label(),
            Heard::Camera(m) => m.label(),
            Heard::Arm(m) => m.label(),
            Heard::Frame(m) => m.label(),
            Heard::Fused(m) => m.label(),
            Heard::Grasp(m) => m.label(),
            Heard::Direction(m) => m.label(),
            Heard::Executed(m) => m.label(),
        }
    }
}

/// The recorder's subscriptions (the raw clouds' only when they are recorded).
pub struct RecorderInbox {
    request: Subscriber<CycleRequest>,
    camera: Subscriber<CameraState>,
    arm: Subscriber<ArmState>,
    frame: Option<SliceSubscriber<FrameHeader, f32>>,
    fused: SliceSubscriber<FusedHeader, Point>,
    grasp: Subscriber<GraspReport>,
    direction: Subscriber<DirectionReport>,
    executed: Subscriber<ExecutionReport>,
}

/// Every waiting message of a fixed-size topic, checked, as `wrap` makes it.
fn drain_small<T, F>(
    sub: &Subscriber<T>,
    wrap: fn(T) -> Heard<'static>,
    raw: fn(T) -> HeardRaw,
    each: &mut F,
) -> Result<(), ShellError>
where
    T: Validate + std::fmt::Debug + vantage_schemas::ZeroCopySend + Copy + 'static,
    F: FnMut(Checked<'_, RecorderInbox>) -> Result<(), ShellError>,
{
    while let Some(m) = sub.receive()? {
        let checked = m.validate().map(|()| wrap(m)).map_err(|error| Rejected {
            raw: raw(m),
            received: 1,
            error,
        });
        each(checked)?;
    }
    Ok(())
}

impl Inbox for RecorderInbox {
    type Raw = HeardRaw;
    type Msg<'m> = Heard<'m>;

    fn wakeables(&self) -> Vec<&dyn Wakeable> {
        let mut w: Vec<&dyn Wakeable> = vec![&self.request, &self.camera, &self.arm];
        if let Some(f) = &self.frame {
            w.push(f);
        }
        w.extend([
            &self.fused as &dyn Wakeable,
            &self.grasp,
            &self.direction,
            &self.executed,
        ]);
        w
    }

    fn drain<F>(&self, _newest_only: bool, mut each: F) -> Result<(), ShellError>
    where
        F: FnMut(Checked<'_, Self>) -> Result<(), ShellError>,
    {
        // In the loop's order, so a cycle's clouds precede its verdict.
        drain_small(&self.request, Heard::Request, HeardRaw::Request, &mut each)?;
        drain_small(&self.camera, Heard::Camera, HeardRaw::Camera, &mut each)?;
        drain_small(&self.arm, Heard::Arm, HeardRaw::Arm, &mut each)?;
        if let Some(frames) = &self.frame {
            while let Some(sample) = frames.receive()? {
                let checked = check_cloud(&sample).map(Heard::Frame);
                each(checked.map_err(|r| reject(r, HeardRaw::Frame)))?;
            }
        }
        while let Some(sample) = self.fused.receive()? {
            let checked = check_cloud(&sample).map(Heard::Fused);
            each(checked.map_err(|r| reject(r, HeardRaw::Fused)))?;
        }
        drain_small(&self.grasp, Heard::Grasp, HeardRaw::Grasp, &mut each)?;
        drain_small(
            &self.direction,
            Heard::Direction,
            HeardRaw::Direction,
            &mut each,
        )?;
        drain_small(
            &self.executed,
            Heard::Executed,
            HeardRaw::Executed,
            &mut each,
        )
    }
}

/// The gripper frame in the camera frame, from the arm's design.
fn gripper_in_camera() -> vantage_schemas::Pose {
    let design = ArmDesign::new(ArmConfig::default());
    to_pose(&(design.camera_in_flange().inverse() * design.gripper_in_flange()))
}

/// The run's plan and the descriptor it names, as the recording's metadata
/// (none when no plan is given: a recorder outside `vantage run`).
fn plan_metadata(plan: &str) -> Result<BTreeMap<String, String>, ShellError> {
    let mut metadata = BTreeMap::new();
    if plan.is_empty() {
        return Ok(metadata);
    }
    let failed = |path: &str, reason: String| ShellError::PlanFile {
        path: PathBuf::from(path),
        reason,
    };
    let text = std::fs::read_to_string(plan).map_err(|e| failed(plan, e.to_string()))?;
    let doc: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| failed(plan, e.to_string()))?;
    let launch = doc["launch"].as_str().unwrap_or_default();
    let descriptor = match launch.strip_prefix("builtin:") {
        Some(name) => crate::builtin_descriptor(name)
            .map(str::to_string)
            .ok_or_else(|| failed(plan, format!("no built-in descriptor `{name}`")))?,
        None => std::fs::read_to_string(launch).map_err(|e| failed(launch, e.to_string()))?,
    };
    metadata.insert(vantage_recording::PLAN_KEY.to_string(), text);
    metadata.insert(vantage_recording::DESCRIPTOR_KEY.to_string(), descriptor);
    Ok(metadata)
}

fn reject<H>(r: Rejected<H>, raw: fn(H) -> HeardRaw) -> Rejected<HeardRaw> {
    Rejected {
        raw: raw(r.raw),
        received: r.received,
        error: r.error,
    }
}

impl Actor for Recorder {
    const KIND: ActorKind = ActorKind::Recorder;
    type Inbox = RecorderInbox;

    fn describe() -> (&'static str, Vec<ParamSpec>) {
        (
            "records the loop's messages into an MCAP file (Foxglove's schemas; docs/visualise.md)",
            vec![
                param(
                    "path",
                    ParamKind::Path,
                    ParamValue::Str(String::new()),
                    None,
                    "the MCAP file to write (`vantage run` sets it to the run folder's recording.mcap); a restarted recorder writes recording.1.mcap, ...",
                ),
                param(
                    "plan",
                    ParamKind::Path,
                    ParamValue::Str(String::new()),
                    None,
                    "the run's run.json (`vantage run` sets it): it and the descriptor it names go into the file's metadata, for `vantage replay`",
                ),
                param(
                    "raw_stride",
                    ParamKind::Int,
                    ParamValue::Int(0),
                    Some((0.0, 1_000_000.0)),
                    "record every n-th valid point of each raw depth cloud (0: no raw clouds, 1: all of them)",
                ),
                param(
                    "min_free_mb",
                    ParamKind::Int,
                    ParamValue::Int(64),
                    Some((0.0, 1_000_000.0)),
                    "stop recording (and finish the file) once less than this many MB are free on its disk, so the run's journal keeps room",
                ),
                param(
                    "threshold_deg",
                    ParamKind::Float,
                    ParamValue::Float(150.0),
                    Some((0.0, 180.0)),
                    "grasp quality drawn green (the planner's threshold); lower qualities run to red",
                ),
            ],
        )
    }

    fn open(ports: &Ports<'_>, params: &Params) -> Result<(Self::Inbox, Self), ShellError> {
        let path = PathBuf::from(params.string("path")?);
        if path.as_os_str().is_empty() {
            return Err(ShellError::NoRecordingPath);
        }
        let raw_stride = params.int("raw_stride")? as usize;
        let options = RecordOptions {
            raw_stride,
            threshold_deg: params.float("threshold_deg")?,
            gripper_in_camera: gripper_in_camera(),
            palm_half_m: PALM_HALF_M,
            finger_half_m: FINGER_HALF_M,
            min_free_bytes: (params.int("min_free_mb")? as u64) << 20,
        };
        let mut writer = Writer::create(&next_free(&path), options)?;
        let mut metadata = plan_metadata(&params.string("plan")?)?;
        metadata.insert("run".to_string(), ports.run().to_string());
        writer.metadata(metadata)?;
        say(format_args!("recording into {}", writer.path().display()));
        let (small, clouds) = (topics::small_topic(), topics::cloud_topic());
        let inbox = RecorderInbox {
            request: ports.subscriber(topics::REQUEST, small)?,
            camera: ports.subscriber(topics::CAMERA, small)?,
            arm: ports.subscriber(topics::ARM, small)?,
            frame: match raw_stride {
                0 => None,
                _ => Some(ports.cloud_subscriber(topics::FRAME, clouds)?),
            },
            fused: ports.cloud_subscriber(topics::FUSED, clouds)?,
            grasp: ports.subscriber(topics::GRASP, small)?,
            direction: ports.subscriber(topics::DIRECTION, small)?,
            executed: ports.subscriber(topics::EXECUTED, small)?,
        };
        Ok((
            inbox,
            Recorder {
                writer: Some(writer),
            },
        ))
    }

    fn handle(&mut self, msg: Heard<'_>) -> Result<(), ShellError> {
        let Some(w) = self.writer.as_mut() else {
            return Ok(());
        };
        let written = match msg {
            Heard::Request(m) => w.request(&m),
            Heard::Camera(m) => w.camera(&m),
            Heard::Arm(m) => w.arm(&m),
            Heard::Frame(c) => w.frame(&c),
            Heard::Fused(c) => w.fused(&c),
            Heard::Grasp(m) => w.grasp(&m),
            Heard::Direction(m) => w.direction(&m),
            Heard::Executed(m) => w.executed(&m),
        };
        // A file that cannot be written (a full disk, an I/O error) stops
        // the recording once, with what it holds finished where possible;
        // the loop goes on unrecorded.
        if let Err(e) = written {
            say(format_args!("{e}; the run goes on unrecorded"));
            if let Some(w) = self.writer.take() {
                if let Err(e) = w.finish() {
                    say(format_args!("finishing the recording: {e}"));
                }
            }
        }
        Ok(())
    }

    fn stop(&mut self) -> Result<(), ShellError> {
        if let Some(w) = self.writer.take() {
            let path = w.finish()?;
            say(format_args!("recording {} finished", path.display()));
        }
        Ok(())
    }
}
