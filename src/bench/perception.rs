//! `vantage bench fusion|grasp`: the perception cores on clouds from the simulated world.

use nalgebra::Point3;
use std::time::Instant;
use vantage_perception::{synthesize, Fusion, FusionConfig, GraspConfig};
use vantage_physics::{MotionConfig, World};
use vantage_runtime::latency::LatencyRecorder;
use vantage_scene::camera::{CameraConfig, Renderer, Scene, Table};
use vantage_scene::objects::{self, PoseSampler, Split};
use vantage_scene::rng::Rng;
use vantage_scene::viewsphere::{Viewsphere, ViewsphereConfig};
use vantage_schemas::Direction;

/// `vantage bench fusion`.
pub fn fusion(json: bool, episodes: usize) -> anyhow::Result<()> {
    bench(Core::Fusion, json, episodes)
}

/// `vantage bench grasp`.
pub fn grasp(json: bool, episodes: usize) -> anyhow::Result<()> {
    bench(Core::Grasp, json, episodes)
}

/// Which core's figures to report.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Core {
    Fusion,
    Grasp,
}

/// Episodes of an initial view and four random steps on every test object;
/// times every fusion of a frame and every grasp synthesis on the result.
fn bench(which: Core, json: bool, episodes: usize) -> anyhow::Result<()> {
    let mut fuse_rec = LatencyRecorder::new();
    let mut grasp_rec = LatencyRecorder::new();
    let mut renderer = Renderer::new(CameraConfig::default())?;
    let (mut object_pts, mut unexplored_pts, mut found, mut calls) =
        (0usize, 0usize, 0usize, 0usize);
    for object in objects::library()
        .into_iter()
        .filter(|o| o.split == Split::Test)
    {
        for e in 0..episodes {
            let seed = 1000 + e as u64;
            let mut rng = Rng::stream(seed, 1);
            let pose = PoseSampler::default().sample(&object, &mut rng)?;
            let mut world = World::new(MotionConfig::default(), Table::default())?;
            let rest = world.spawn_object(&object, &pose.iso)?;
            let mut scene = Scene::new(
                Table::default(),
                object.mesh.transformed(&rest.cast::<f32>()),
            )?;
            // The first view looks at where objects are placed; later ones at
            // the first view's centroid, as the supervisor does.
            let mut sphere =
                Viewsphere::new(Point3::new(0.0, 0.0, 0.05), ViewsphereConfig::default());
            let mut view = sphere.initial_view(&mut rng);
            let mut fusion = Fusion::new(FusionConfig::default());
            for step in 0..5 {
                let camera = sphere.camera_pose(&view);
                let frame = renderer.render(&mut scene, &camera, &mut rng)?;
                let dv = vantage_episode::depth_view(&frame, &renderer);
                let t = Instant::now();
                let fused = fusion.add(&dv)?;
                fuse_rec.record("fusion", t.elapsed().as_nanos() as u64);
                let t = Instant::now();
                let g = synthesize(&fused, &GraspConfig::default());
                grasp_rec.record("grasp", t.elapsed().as_nanos() as u64);
                calls += 1;
                found += g.is_ok() as usize;
                object_pts += fused.object.len();
                unexplored_pts += fused.unexplored.len();
                if step == 0 {
                    sphere = Viewsphere::new(
                        fused.first_centroid.cast::<f64>(),
                        ViewsphereConfig::default(),
                    );
                }
                let d = Direction::ALL[rng.below(8)];
                view = sphere
                    .move_or_replace(&view, d, &mut rng, |_| true)
                    .ok_or_else(|| anyhow::anyhow!("no valid move"))?
                    .view();
            }
        }
    }
    let (rec, name) = match which {
        Core::Fusion => (&fuse_rec, "fusion"),
        Core::Grasp => (&grasp_rec, "grasp"),
    };
    let s = rec
        .summary(name)
        .ok_or_else(|| anyhow::anyhow!("nothing measured"))?;
    let f = fuse_rec
        .summary("fusion")
        .ok_or_else(|| anyhow::anyhow!("nothing measured"))?;
    let g = grasp_rec
        .summary("grasp")
        .ok_or_else(|| anyhow::anyhow!("nothing measured"))?;
    eprintln!(
        "{calls} frames of 640x480 over 5 test objects x {episodes} episodes x 5 views, one core:\n  fusion of one frame: p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms\n  grasp synthesis:     p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms ({found} of {calls} found a good grasp)\n  mean fused object cloud {} points, unexplored {} points",
        f.p50,
        f.p99,
        f.max,
        g.p50,
        g.p99,
        g.max,
        object_pts / calls.max(1),
        unexplored_pts / calls.max(1)
    );
    if json {
        println!(
            "{}",
            serde_json::json!({
                "p50_ms": s.p50, "p99_ms": s.p99, "max_ms": s.max, "samples": s.count,
                "width": 640, "height": 480,
                "mean_object_points": object_pts / calls.max(1),
                "mean_unexplored_points": unexplored_pts / calls.max(1),
                "grasps_found": found,
            })
        );
    }
    Ok(())
}
