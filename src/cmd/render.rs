//! `vantage render`: one depth view of a settled scene to a PLY or PCD file.

use crate::cmd::common::setup;
use std::path::PathBuf;
use vantage_scene::camera::{CameraConfig, Renderer};
use vantage_scene::export::{self, CloudFile};
use vantage_scene::rng::Rng;

/// The frame the points are written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Frame {
    /// The camera frame: PCD keeps the organised image (NaN where a pixel
    /// had no return); PLY holds the returns only.
    Camera,
    /// The world frame, returns only.
    World,
}

impl Frame {
    fn name(self) -> &'static str {
        match self {
            Frame::Camera => "camera",
            Frame::World => "world",
        }
    }
}

/// `vantage render`'s arguments.
#[derive(clap::Args)]
pub struct Args {
    /// A built-in object (see `vantage objects`) or a mesh: path.obj@scale.
    #[arg(long)]
    object: String,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output file, .ply or .pcd.
    #[arg(long)]
    out: PathBuf,
    /// The frame of the points.
    #[arg(long, value_enum, default_value = "camera")]
    frame: Frame,
    /// Add the Kinect-like depth noise.
    #[arg(long)]
    noise: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let (seed, out, frame) = (args.seed, &args.out, args.frame);
    let object = args.object.as_str();
    let noise = args.noise;
    let mut s = setup(object, seed)?;
    let mut rng = Rng::stream(seed, 2);
    let view = s.sphere.initial_view(&mut rng);
    let target = s.sphere.camera_pose(&view);
    // The camera goes where the arm can put it (inverse kinematics).
    s.world
        .move_camera(&target, true)
        .map_err(|e| anyhow::anyhow!("moving the camera: {e}"))?;
    let camera = s.world.camera_pose();
    let mut config = CameraConfig::default();
    config.noise.enabled = noise;
    let mut renderer = Renderer::new(config)?;
    let depth = renderer.render(&mut s.scene, &camera, &mut Rng::stream(seed, 3))?;
    let intr = renderer.intrinsics();
    let (points, viewpoint, width, height) = match frame {
        Frame::Camera => (depth.points(&intr), camera, depth.width, depth.height),
        Frame::World => {
            let pts: Vec<vantage_schemas::Point> = depth
                .world_points(&intr)
                .into_iter()
                .map(|p| vantage_schemas::Point::new(p.x, p.y, p.z))
                .collect();
            let n = pts.len() as u32;
            (pts, camera, n, 1)
        }
    };
    let written = export::write(
        out,
        &CloudFile {
            points: &points,
            width,
            height,
            viewpoint,
        },
    )?;
    eprintln!(
        "{} ({}, {}), view theta {:.1} deg phi {:.1} deg: {} of {} pixels returned; wrote {written} points ({} frame) to {}",
        s.object.name,
        s.rest,
        s.object.description,
        view.theta_rad.to_degrees(),
        view.phi_rad.to_degrees(),
        depth.valid_count(),
        depth.width * depth.height,
        frame.name(),
        out.display()
    );
    Ok(())
}
