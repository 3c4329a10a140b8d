//! Every setting of an episode.

use vantage_perception::{FusionConfig, GraspConfig, HafConfig};
use vantage_physics::MotionConfig;
use vantage_scene::camera::CameraConfig;
use vantage_scene::objects::PoseSampler;
use vantage_scene::viewsphere::ViewsphereConfig;

/// Every setting of an episode; [`EpisodeConfig::new`] gives the method's
/// defaults (docs/method.md).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EpisodeConfig {
    /// Moves after the initial view before the episode counts as a failure.
    pub max_steps: usize,
    /// The depth camera.
    pub camera: CameraConfig,
    /// The viewsphere the camera moves on.
    pub viewsphere: ViewsphereConfig,
    /// Fusion of the views.
    pub fusion: FusionConfig,
    /// Grasp synthesis and its gripper model.
    pub grasp: GraspConfig,
    /// The HAF state encoder.
    pub haf: HafConfig,
    /// The physics world and the arm.
    pub motion: MotionConfig,
    /// How an object's pose on the table is drawn.
    pub sampler: PoseSampler,
    /// Check every move with the arm's inverse kinematics (a view the arm
    /// cannot reach is refused like one outside the workspace).
    pub check_reach: bool,
}

impl EpisodeConfig {
    /// The method's defaults: five moves, reach checked.
    pub fn new() -> Self {
        Self {
            max_steps: 5,
            check_reach: true,
            ..Default::default()
        }
    }
}
