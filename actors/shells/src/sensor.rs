//! The sensor actor: renders the depth image of each camera pose and writes
//! it in place into a loaned shared-memory sample for fusion.

use crate::config_params::{self, param};
use crate::shell::{say, Actor, Ports};
use crate::wire::{from_pose, object_by_id};
use crate::{topics, ActorKind, ShellError};
use vantage_episode::{scene_at, Stream};
use vantage_runtime::descriptor::{ParamKind, ParamSpec, ParamValue, Params};
use vantage_runtime::port::{SlicePublisher, Subscriber};
use vantage_scene::camera::{CameraConfig, DepthFrame, Renderer, Scene};
use vantage_scene::rng::Rng;
use vantage_schemas::{CameraState, FrameHeader, Stage, Tag};

/// The sensor actor.
pub struct Sensor {
    frames: SlicePublisher<FrameHeader, f32>,
    camera: CameraConfig,
    renderer: Renderer,
    corrupt_rate: f64,
    /// The scene of the last object pose, by its exact bits.
    scene: Option<(SceneKey, Scene)>,
    /// Fault injection's draws; they differ per process on purpose.
    chaos: Rng,
}

type SceneKey = (u32, [u64; 7]);

/// How fault injection spoils one cloud.
#[derive(Clone, Copy)]
enum Spoil {
    None,
    Truncate,
    NanAt(usize),
}

impl Actor for Sensor {
    const KIND: ActorKind = ActorKind::Sensor;
    // Only the newest pose matters; older ones are superseded.
    const NEWEST_ONLY: bool = true;
    type Inbox = Subscriber<CameraState>;

    fn describe() -> (&'static str, Vec<ParamSpec>) {
        let mut params = config_params::specs::<CameraConfig>("depth camera");
        params.push(param(
            "corrupt_rate",
            ParamKind::Float,
            ParamValue::Float(0.0),
            Some((0.0, 1.0)),
            "fault injection: share of frames sent corrupt (a NaN depth, or truncated)",
        ));
        (
            "renders the depth image of each camera pose, zero-copy to fusion",
            params,
        )
    }

    fn open(ports: &Ports<'_>, params: &Params) -> Result<(Self::Inbox, Self), ShellError> {
        let camera: CameraConfig = config_params::config(params)?;
        let pixels = (camera.width * camera.height) as usize;
        let poses = ports.subscriber(topics::CAMERA, topics::small_topic())?;
        let sensor = Sensor {
            frames: ports.cloud_publisher(topics::FRAME, pixels, topics::cloud_topic())?,
            renderer: Renderer::new(camera)?,
            camera,
            corrupt_rate: params.float("corrupt_rate")?,
            scene: None,
            chaos: Rng::new(std::process::id() as u64 ^ vantage_schemas::monotonic_ns()),
        };
        Ok((poses, sensor))
    }

    fn handle(&mut self, cam: CameraState) -> Result<(), ShellError> {
        let scene = scene_for(&mut self.scene, &cam)?;
        let mut noise = Stream::Noise {
            frame: cam.tag.cycle as usize,
        }
        .rng(cam.tag.seed);
        let frame = self
            .renderer
            .render(scene, &from_pose(&cam.camera_pose), &mut noise)?;
        let mut tag = cam.tag;
        tag.stamp(Stage::Capture);
        let spoil = self.spoil(frame.depth_m.len());
        if !matches!(spoil, Spoil::None) {
            let how = match spoil {
                Spoil::Truncate => "truncated",
                _ => "with a NaN point",
            };
            say(format_args!(
                "chaos: sending cloud {}/{} {how}",
                tag.episode, tag.cycle
            ));
        }
        self.send(&frame, cam, tag, spoil)
    }
}

impl Sensor {
    fn spoil(&mut self, pixels: usize) -> Spoil {
        if !(self.corrupt_rate > 0.0 && self.chaos.uniform() < self.corrupt_rate) {
            return Spoil::None;
        }
        if self.chaos.uniform() < 0.5 {
            Spoil::Truncate
        } else {
            Spoil::NanAt(self.chaos.below(pixels))
        }
    }

    /// Writes the frame's depths in place into a loaned sample: no copy,
    /// no serialisation. A depth image rather than x, y, z points: fusion
    /// reads only the depths, and across hosts the frame is a third the bytes.
    fn send(
        &self,
        frame: &DepthFrame,
        cam: CameraState,
        mut tag: Tag,
        spoil: Spoil,
    ) -> Result<(), ShellError> {
        let intr = self.renderer.intrinsics();
        let depth = &frame.depth_m;
        let n = depth.len();
        let len = if matches!(spoil, Spoil::Truncate) {
            n / 2
        } else {
            n
        };
        let nan_at = match spoil {
            Spoil::NanAt(i) => i,
            _ => usize::MAX,
        };
        let (min_range_m, max_range_m) = (self.camera.min_range_m, self.camera.max_range_m);
        let depth_at = |i: usize| if i == nan_at { f32::NAN } else { depth[i] };
        let header = |h: &mut FrameHeader| {
            tag.stamp(Stage::SensorSend);
            *h = FrameHeader {
                tag,
                camera: cam,
                width: frame.width,
                height: frame.height,
                pixel_count: n as u32,
                _pad: 0,
                fx: intr.fx,
                fy: intr.fy,
                cx: intr.cx,
                cy: intr.cy,
                min_range_m,
                max_range_m,
            }
        };
        Ok(self.frames.send_from_fn(len, depth_at, header)?)
    }
}

/// The scene of the camera state's object pose, built once per pose.
fn scene_for<'s>(
    slot: &'s mut Option<(SceneKey, Scene)>,
    cam: &CameraState,
) -> Result<&'s mut Scene, ShellError> {
    let p = cam.object_pose;
    let mut bits = [0u64; 7];
    for (slot, v) in bits
        .iter_mut()
        .zip(p.position_m.iter().chain(&p.orientation_xyzw))
    {
        *slot = v.to_bits();
    }
    let key = (cam.object_id, bits);
    let scene = match slot.take() {
        Some((k, scene)) if k == key => scene,
        _ => scene_at(&object_by_id(cam.object_id)?, &from_pose(&p))?,
    };
    Ok(&mut slot.insert((key, scene)).1)
}
