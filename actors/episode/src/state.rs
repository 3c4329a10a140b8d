//! What the encoder needs of the viewsphere and the camera: the views one
//! move away, for the state's information gains (docs/method.md section 7).

use crate::EpisodeConfig;
use nalgebra::Point3;
use vantage_perception::{GainCamera, NextViews};
use vantage_scene::camera::CameraConfig;
use vantage_scene::viewsphere::{View, Viewsphere};
use vantage_schemas::Direction;

/// The counting image's size: the information-gain baseline's 80 x 60
/// (a coarse image is enough to count, and keeps eight counts cheap).
pub const GAIN_IMAGE: (usize, usize) = (80, 60);

/// As [`next_views`] on the sphere of `config` around `centre` (the first
/// view's object centroid, as the motion actor's), for a view given as
/// (theta, phi), radians: what a fused cloud or a dataset sample records.
pub fn next_views_around(centre: Point3<f32>, view: [f64; 2], config: &EpisodeConfig) -> NextViews {
    let sphere = Viewsphere::new(centre.cast::<f64>(), config.viewsphere);
    let view = View {
        theta_rad: view[0],
        phi_rad: view[1],
    };
    next_views(&sphere, &view, &config.camera)
}

/// The camera one move away from `view` in each direction, None where the
/// move leaves the workspace (reach is not checked: the state is computed
/// before the arm is asked).
pub fn next_views(sphere: &Viewsphere, view: &View, camera: &CameraConfig) -> NextViews {
    let world_to_camera = Direction::ALL.map(|d| {
        let to = sphere.step(view, d);
        sphere
            .in_workspace(&to)
            .then(|| sphere.camera_pose(&to).cast::<f32>().inverse())
    });
    NextViews {
        world_to_camera,
        camera: GainCamera {
            width: GAIN_IMAGE.0,
            height: GAIN_IMAGE.1,
            hfov_deg: camera.hfov_deg,
            vfov_deg: camera.vfov_deg,
            min_range_m: camera.min_range_m,
            max_range_m: camera.max_range_m,
        },
    }
}
