//! The grasp actor: antipodal grasp synthesis on each fused cloud; its
//! report goes to the supervisor.

use crate::config_params;
use crate::shell::{Actor, Ports};
use crate::wire::{fused_output, to_pose};
use crate::{topics, ActorKind, ShellError};
use vantage_perception::{synthesize, GraspConfig, GraspError};
use vantage_runtime::descriptor::{ParamSpec, Params};
use vantage_runtime::port::{Publisher, SliceSubscriber};
use vantage_schemas::{Cloud, FusedHeader, GraspFailure, GraspReport, Point, Pose, Stage};

/// The grasp actor.
pub struct Grasp {
    config: GraspConfig,
    reports: Publisher<GraspReport>,
}

impl Actor for Grasp {
    const KIND: ActorKind = ActorKind::Grasp;
    type Inbox = SliceSubscriber<FusedHeader, Point>;

    fn describe() -> (&'static str, Vec<ParamSpec>) {
        (
            "antipodal grasp synthesis on the fused cloud",
            config_params::specs::<GraspConfig>("grasp synthesis (docs/method.md section 6)"),
        )
    }

    fn open(ports: &Ports<'_>, params: &Params) -> Result<(Self::Inbox, Self), ShellError> {
        let config: GraspConfig = config_params::config(params)?;
        config.validate()?;
        let fused = ports.cloud_subscriber(topics::FUSED, topics::cloud_topic())?;
        let grasp = Grasp {
            config,
            reports: ports.publisher(topics::GRASP, topics::small_topic())?,
        };
        Ok((fused, grasp))
    }

    fn handle(&mut self, cloud: Cloud<'_, FusedHeader>) -> Result<(), ShellError> {
        let h = cloud.header();
        let fused = fused_output(&cloud);
        let mut tag = h.tag;
        tag.stamp(Stage::Grasp);
        let mut report = GraspReport {
            tag,
            object_points: fused.object.len() as u32,
            made: h.camera.made,
            first_centroid: fused.first_centroid.cast::<f64>().coords.into(),
            view_rad: h.camera.view_rad,
            gripper_pose: Pose::IDENTITY,
            ..Default::default()
        };
        match synthesize(&fused, &self.config) {
            Ok(g) => {
                report.success = 1;
                report.quality_deg = g.quality_deg as f64;
                report.gripper_pose = to_pose(&g.pose.cast::<f64>());
                report.width_m = g.width_m as f64;
            }
            Err(e) => {
                report.quality_deg = e.best_quality() as f64;
                report.failure = match e {
                    GraspError::TooFewPoints { .. } => GraspFailure::TooFewPoints,
                    GraspError::NoPairAboveThreshold { .. } => GraspFailure::NoPairAboveThreshold,
                    GraspError::AllCollided { .. } => GraspFailure::AllCollided,
                } as u32;
            }
        }
        Ok(self.reports.send(report)?)
    }
}
