//! Setting up a trial: the object's pose from the seed, settled by physics;
//! the renderer's scene; the initial viewsphere.

use crate::{EpisodeConfig, EpisodeError, Stream};
use nalgebra::{Isometry3, Point3};
use vantage_perception::fusion::DepthView;
use vantage_physics::World;
use vantage_scene::camera::{DepthFrame, Renderer, Scene, Table};
use vantage_scene::objects::ObjectModel;
use vantage_scene::viewsphere::Viewsphere;

/// A trial's physics world with the object at rest.
pub struct SettledTrial {
    /// The world, object settled on the table.
    pub world: World,
    /// The settled pose, object into world.
    pub pose: Isometry3<f64>,
    /// The name of the rest the pose was drawn from.
    pub rest: String,
}

/// The seed of trial `t` of object `o` in a run seeded `seed`: the same for
/// every method, so every method sees the same scenes.
pub fn trial_seed(seed: u64, o: usize, t: usize) -> u64 {
    seed.wrapping_mul(1_000_003)
        .wrapping_add(o as u64 * 100_000 + t as u64)
}

/// The physics world of the trial with `seed`: the object's pose drawn from
/// the seed's pose stream, dropped and settled. The motion actor and the
/// in-process loop both call this, so the object rests in the same place.
pub fn settle_trial(
    object: &ObjectModel,
    seed: u64,
    config: &EpisodeConfig,
) -> Result<SettledTrial, EpisodeError> {
    let name = || object.name.clone();
    let pose = config
        .sampler
        .sample(object, &mut Stream::Pose.rng(seed))
        .map_err(|source| EpisodeError::Pose {
            object: name(),
            source,
        })?;
    let physics = |source| EpisodeError::Physics {
        object: name(),
        source,
    };
    let mut world = World::new(config.motion, Table::default()).map_err(physics)?;
    let rest = world.spawn_object(object, &pose.iso).map_err(physics)?;
    Ok(SettledTrial {
        world,
        pose: rest,
        rest: pose.rest_name,
    })
}

/// The renderer's scene: the table and the object's mesh at `pose`.
pub fn scene_at(object: &ObjectModel, pose: &Isometry3<f64>) -> Result<Scene, EpisodeError> {
    Scene::new(
        Table::default(),
        object.mesh.transformed(&pose.cast::<f32>()),
    )
    .map_err(|source| EpisodeError::Scene {
        object: object.name.clone(),
        source,
    })
}

/// The sphere of the initial view, aimed at where objects are placed; it is
/// re-centred on the first view's object centroid once that view is fused
/// (perception never reads the simulator's ground truth).
pub fn initial_sphere(config: &EpisodeConfig) -> Viewsphere {
    Viewsphere::new(Point3::new(0.0, 0.0, 0.05), config.viewsphere)
}

/// A rendered frame as fusion reads it.
pub fn depth_view<'a>(frame: &'a DepthFrame, r: &Renderer) -> DepthView<'a> {
    let i = r.intrinsics();
    DepthView {
        width: frame.width,
        height: frame.height,
        fx: i.fx,
        fy: i.fy,
        cx: i.cx,
        cy: i.cy,
        depth: &frame.depth_m,
        camera_pose: frame.camera_pose,
        min_range_m: r.config.min_range_m,
        max_range_m: r.config.max_range_m,
    }
}
