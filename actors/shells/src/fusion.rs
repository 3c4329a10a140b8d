//! The fusion actor: fuses each depth image into the episode's object,
//! table and unexplored clouds, read in place from shared memory, and tells
//! the supervisor (a notice) about any frame it could not fuse.

use crate::config_params;
use crate::shell::{say, Actor, Ports, Rejected};
use crate::wire::from_pose;
use crate::{topics, ActorKind, ShellError};
use vantage_perception::fusion::DepthView;
use vantage_perception::{Fusion as Core, FusionConfig, FusionError, FusionOutput};
use vantage_runtime::descriptor::{ParamSpec, Params};
use vantage_runtime::port::{Publisher, SlicePublisher, SliceSubscriber};
use vantage_schemas::{Cloud, FrameHeader, FusedHeader, Notice, NoticeReason, Point, Stage, Tag};

/// The fusion actor.
pub struct Fusion {
    config: FusionConfig,
    fused: SlicePublisher<FusedHeader, Point>,
    notices: Publisher<Notice>,
    /// The episode being fused: (run, episode, attempt) and its state.
    core: Option<((u64, u32, u32), Core)>,
    /// The last frame fused and the answer sent for it (a repeat gets it again).
    last: Option<(Tag, FusionOutput)>,
}

impl Actor for Fusion {
    const KIND: ActorKind = ActorKind::Fusion;
    type Inbox = SliceSubscriber<FrameHeader, f32>;

    fn describe() -> (&'static str, Vec<ParamSpec>) {
        (
            "fuses each cloud into the episode's object, table and unexplored clouds",
            config_params::specs::<FusionConfig>("fusion (docs/method.md section 5)"),
        )
    }

    fn open(ports: &Ports<'_>, params: &Params) -> Result<(Self::Inbox, Self), ShellError> {
        let frames = ports.cloud_subscriber(topics::FRAME, topics::cloud_topic())?;
        let config: FusionConfig = config_params::config(params)?;
        config.validate()?;
        let fusion = Fusion {
            config,
            fused: ports.cloud_publisher(
                topics::FUSED,
                topics::FUSED_CAPACITY,
                topics::cloud_topic(),
            )?,
            notices: ports.publisher(topics::NOTICE, topics::small_topic())?,
            core: None,
            last: None,
        };
        Ok((frames, fusion))
    }

    fn handle(&mut self, frame: Cloud<'_, FrameHeader>) -> Result<(), ShellError> {
        let h = *frame.header();
        let out = match &self.last {
            // A repeat of the frame just fused: send the same answer.
            Some((t, out)) if t.same_cycle(&h.tag) => out.clone(),
            _ => match self.fuse(&frame)? {
                Ok(out) => out,
                Err(e) => {
                    say(format_args!("cloud {}/{}: {e}", h.tag.episode, h.tag.cycle));
                    // An invalid frame may come right next time; a valid
                    // frame without a table or object never will.
                    let reason = match e {
                        e if e.invalid_frame() => NoticeReason::CorruptCloud,
                        FusionError::NoObject => NoticeReason::NoObject,
                        _ => NoticeReason::NoTablePlane,
                    };
                    return self.notify(h.tag, reason);
                }
            },
        };
        if let Err(e) = self.publish(&h, &out) {
            // Too large for the topic: the supervisor's timeout recovers.
            say(format_args!("{e}"));
        }
        self.last = Some((h.tag, out));
        Ok(())
    }

    fn reject(&mut self, rejected: Rejected<FrameHeader>) -> Result<(), ShellError> {
        let t = rejected.raw.tag;
        say(format_args!(
            "rejected cloud {}/{} (attempt {}): {}",
            t.episode, t.cycle, t.attempt, rejected.error
        ));
        self.notify(t, NoticeReason::CorruptCloud)
    }
}

impl Fusion {
    /// Adds the frame to its episode's fusion (a first view starts one).
    fn fuse(
        &mut self,
        frame: &Cloud<'_, FrameHeader>,
    ) -> Result<Result<FusionOutput, FusionError>, ShellError> {
        let h = frame.header();
        let key = (h.tag.run, h.tag.episode, h.tag.attempt);
        // A fresh look (the object moved in a failed grasp) starts afresh too.
        if h.tag.cycle == 0 || h.camera.fresh == 1 {
            self.core = Some((key, Core::new(self.config)));
        }
        let core = match self.core.as_mut() {
            Some((k, core)) if *k == key => core,
            _ => return Err(ShellError::NotStarted),
        };
        // Read in place, from shared memory.
        let view = DepthView {
            width: h.width,
            height: h.height,
            fx: h.fx,
            fy: h.fy,
            cx: h.cx,
            cy: h.cy,
            depth: frame.depth_m(),
            camera_pose: from_pose(&h.camera.camera_pose),
            min_range_m: h.min_range_m,
            max_range_m: h.max_range_m,
        };
        Ok(core.add(&view))
    }

    fn notify(&self, tag: Tag, reason: NoticeReason) -> Result<(), ShellError> {
        let notice = Notice {
            tag,
            reason: reason as u32,
            _pad: 0,
        };
        Ok(self.notices.send(notice)?)
    }

    /// Sends the fused episode: object points, their normals, table,
    /// unexplored, in that order, written in place.
    fn publish(&self, h: &FrameHeader, out: &FusionOutput) -> Result<(), ShellError> {
        let mut tag = h.tag;
        tag.stamp(Stage::Fusion);
        let header = FusedHeader {
            tag,
            camera: h.camera,
            plane: [
                out.plane.normal[0],
                out.plane.normal[1],
                out.plane.normal[2],
                out.plane.d,
            ],
            first_centroid: out.first_centroid.coords.into(),
            frames: out.frames as u32,
            object: out.object.len() as u32,
            table: out.table.len() as u32,
            unexplored: out.unexplored.len() as u32,
            voxel_size_m: out.voxel_size_m,
        };
        let (o, t) = (out.object.len(), out.table.len());
        let total = 2 * o + t + out.unexplored.len();
        let at = |i: usize| {
            let p = if i < o {
                out.object[i]
            } else if i < 2 * o {
                nalgebra::Point3::from(out.object_normals[i - o])
            } else if i < 2 * o + t {
                out.table[i - 2 * o]
            } else {
                out.unexplored[i - 2 * o - t]
            };
            Point::new(p.x, p.y, p.z)
        };
        Ok(self.fused.send_from_fn(total, at, |hh| *hh = header)?)
    }
}
