//! The grasp actor: antipodal grasp synthesis on each fused cloud; its
//! report goes to the supervisor.

use crate::config_params;
use crate::shell::{Actor, Ports};
use crate::wire::{fused_output, to_pose};
use crate::{topics, ActorKind, ShellError};
use vantage_perception::grasp::{plan, plan_unchecked};
use vantage_perception::{synthesize, FusionOutput, Grasp as Found, GraspConfig, GraspError};
use vantage_runtime::descriptor::{ParamSpec, Params};
use vantage_runtime::port::{Publisher, SliceSubscriber};
use vantage_schemas::{
    Cloud, FusedHeader, GraspFailure, GraspPlan, GraspReport, Point, Pose, Stage, MAX_PLANS,
};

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
        let found = synthesize(&fused, &self.config);
        if found.is_ok() || h.camera.fresh == 1 {
            // Planning for execution runs where a grasp may be executed:
            // at the view that ends the search, and at a look after a failed grasp.
            self.plan(&fused, found.as_ref().ok(), &mut report);
        }
        match found {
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

impl Grasp {
    /// Fills the report's plans: the grasps most likely to hold, best first;
    /// when none has a clear approach, the grasp found, unchecked.
    fn plan(&self, fused: &FusionOutput, found: Option<&Found>, report: &mut GraspReport) {
        let hold = &self.config.hold;
        let planned = plan(fused, &self.config, hold).unwrap_or_default();
        let plans: Vec<GraspPlan> = match (planned.is_empty(), found) {
            (false, _) => planned
                .iter()
                .map(|p| plan_msg(&p.grasp, p.margin(), true))
                .collect(),
            (true, Some(g)) => {
                let unchecked = plan_unchecked(g, fused, &self.config, hold);
                vec![plan_msg(g, unchecked.margin(), false)]
            }
            (true, None) => Vec::new(),
        };
        for (slot, p) in report.plans.iter_mut().zip(&plans) {
            *slot = *p;
        }
        report.plan_count = plans.len().min(MAX_PLANS) as u32;
    }
}

fn plan_msg(g: &Found, margin: f32, checked: bool) -> GraspPlan {
    let [a, b] = g.contacts.map(|c| c.cast::<f64>().coords.into());
    GraspPlan {
        gripper_pose: to_pose(&g.pose.cast::<f64>()),
        contacts_m: [a, b],
        width_m: g.width_m as f64,
        // A margin can be infinite (no torque about the closing axis).
        margin: (margin as f64).min(1e6),
        quality_deg: g.quality_deg as f64,
        checked: checked as u32,
        _pad: 0,
    }
}
