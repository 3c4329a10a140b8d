//! `vantage objects`, `vantage render`, `vantage bench render|physics`.

use nalgebra::Point3;
use std::path::Path;
use std::time::Instant;
use vantage_physics::{MotionConfig, World};
use vantage_runtime::latency::LatencyRecorder;
use vantage_scene::camera::{CameraConfig, Renderer, Scene, Table};
use vantage_scene::export::{self, CloudFile};
use vantage_scene::objects::{self, ObjectModel, PoseSampler, Split};
use vantage_scene::rng::Rng;
use vantage_scene::viewsphere::{Viewsphere, ViewsphereConfig};

pub fn list_objects(json: bool) -> Result<(), String> {
    let lib = objects::library();
    if json {
        let rows: Vec<serde_json::Value> = lib
            .iter()
            .enumerate()
            .map(|(id, o)| {
                let e = o.mesh.extents();
                serde_json::json!({
                    "id": id,
                    "name": o.name,
                    "split": o.split,
                    "description": o.description,
                    "extents_mm": [e.x * 1e3, e.y * 1e3, e.z * 1e3],
                    "triangles": o.mesh.triangles.len(),
                    "mass_kg": o.mass_kg,
                    "rests": o.rests.iter().map(|r| r.name).collect::<Vec<_>>(),
                })
            })
            .collect();
        println!("{}", serde_json::Value::Array(rows));
        return Ok(());
    }
    println!(
        "{:<3} {:<18} {:<6} {:>22} {:>9} {:>7}  rests",
        "id", "name", "split", "extents (mm)", "triangles", "mass kg"
    );
    for (id, o) in lib.iter().enumerate() {
        let e = o.mesh.extents();
        let split = match o.split {
            Split::Train => "train",
            Split::Test => "test",
        };
        println!(
            "{id:<3} {:<18} {split:<6} {:>22} {:>9} {:>7.3}  {}",
            o.name,
            format!("{:.0} x {:.0} x {:.0}", e.x * 1e3, e.y * 1e3, e.z * 1e3),
            o.mesh.triangles.len(),
            o.mass_kg,
            o.rests
                .iter()
                .map(|r| r.name)
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    println!("\nAny OBJ or STL mesh works too, by path and scale: path/to/mug.obj@0.001 (millimetres to metres).");
    Ok(())
}

/// A settled scene and its viewsphere, from an object and a seed.
struct Setup {
    world: World,
    object: ObjectModel,
    sphere: Viewsphere,
    scene: Scene,
    rest: &'static str,
}

fn setup(object: &str, seed: u64) -> Result<Setup, String> {
    let object = objects::resolve(object)?;
    let table = Table::default();
    let mut world = World::new(MotionConfig::default(), table)?;
    let mut rng = Rng::stream(seed, 1);
    let pose = PoseSampler::default().sample(&object, &mut rng)?;
    let settled = world.spawn_object(&object, &pose.iso)?;
    let placed = object.mesh.transformed(&settled.cast::<f32>());
    let (lo, hi) = placed.aabb().ok_or("empty mesh")?;
    // The viewsphere's centre is the middle of the object (docs/method.md uses the
    // first view's segmented centroid; rendering alone has no segmentation).
    let centre = nalgebra::center(&lo, &hi).cast::<f64>();
    let sphere = Viewsphere::new(Point3::from(centre), ViewsphereConfig::default());
    let scene = Scene::new(table, placed)?;
    Ok(Setup {
        world,
        object,
        sphere,
        scene,
        rest: pose.rest_name,
    })
}

pub fn render(object: &str, seed: u64, out: &Path, frame: &str, noise: bool) -> Result<(), String> {
    let mut s = setup(object, seed)?;
    let mut rng = Rng::stream(seed, 2);
    let view = s.sphere.initial_view(&mut rng);
    let target = s.sphere.camera_pose(&view);
    // The camera goes where the arm can put it (inverse kinematics).
    s.world
        .move_camera(&target, true)
        .map_err(|e| format!("moving the camera: {e}"))?;
    let camera = s.world.camera_pose();
    let mut config = CameraConfig::default();
    config.noise.enabled = noise;
    let mut renderer = Renderer::new(config)?;
    let depth = renderer.render(&mut s.scene, &camera, &mut Rng::stream(seed, 3))?;
    let intr = renderer.intrinsics();
    let (points, viewpoint, width, height) = match frame {
        "camera" => (depth.points(&intr), camera, depth.width, depth.height),
        "world" => {
            let pts: Vec<vantage_schemas::Point> = depth
                .world_points(&intr)
                .into_iter()
                .map(|p| vantage_schemas::Point::new(p.x, p.y, p.z))
                .collect();
            let n = pts.len() as u32;
            (pts, camera, n, 1)
        }
        other => return Err(format!("--frame `{other}`: expected camera or world")),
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
        "{} ({}, {}), view theta {:.1} deg phi {:.1} deg: {} of {} pixels returned; wrote {written} points ({frame} frame) to {}",
        s.object.name,
        s.rest,
        s.object.description,
        view.theta_rad.to_degrees(),
        view.phi_rad.to_degrees(),
        depth.valid_count(),
        depth.width * depth.height,
        out.display()
    );
    Ok(())
}

pub fn bench_render(json: bool, views: usize) -> Result<(), String> {
    let mut rec = LatencyRecorder::new();
    let mut renderer = Renderer::new(CameraConfig::default())?;
    let mut per_object = Vec::new();
    for object in objects::library().iter().filter(|o| o.split == Split::Test) {
        let mut s = setup(&object.name, 11)?;
        let mut rng = Rng::stream(11, 2);
        let mut mine = LatencyRecorder::new();
        for k in 0..views {
            let view = s.sphere.initial_view(&mut rng);
            let camera = s.sphere.camera_pose(&view);
            let t = Instant::now();
            let frame = renderer.render(&mut s.scene, &camera, &mut rng)?;
            let ns = t.elapsed().as_nanos() as u64;
            std::hint::black_box(&frame);
            // The first frames warm caches and allocations.
            if k >= 3 {
                rec.record("frame", ns);
                mine.record("frame", ns);
            }
        }
        // The same views by parry's BVH ray cast, pixel by pixel, for comparison.
        let mut reference = LatencyRecorder::new();
        let mut rng = Rng::stream(11, 2);
        for _ in 0..5 {
            let camera = s.sphere.camera_pose(&s.sphere.initial_view(&mut rng));
            let t = Instant::now();
            std::hint::black_box(renderer.render_reference(&mut s.scene, &camera)?);
            reference.record("frame", t.elapsed().as_nanos() as u64);
        }
        let m = mine.summary("frame").ok_or("no frames")?;
        let r = reference.summary("frame").ok_or("no frames")?;
        per_object.push(serde_json::json!({
            "object": object.name,
            "triangles": object.mesh.triangles.len(),
            "p50_ms": m.p50,
            "p99_ms": m.p99,
            "parry_per_pixel_p50_ms": r.p50,
        }));
        eprintln!(
            "{:<18} {:>5} triangles: p50 {:.2} ms, p99 {:.2} ms (parry BVH ray per pixel: p50 {:.1} ms)",
            object.name,
            object.mesh.triangles.len(),
            m.p50,
            m.p99,
            r.p50
        );
    }
    let all = rec.summary("frame").ok_or("no frames")?;
    eprintln!("all test objects, 640x480, one core: p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms over {} frames", all.p50, all.p99, all.max, all.count);
    if json {
        println!(
            "{}",
            serde_json::json!({
                "p50_ms": all.p50, "p99_ms": all.p99, "max_ms": all.max, "samples": all.count,
                "width": 640, "height": 480, "objects": per_object,
            })
        );
    }
    Ok(())
}

pub fn bench_physics(json: bool, seconds: f64) -> Result<(), String> {
    // The full world: table, arm with gripper, a settled drill; the arm moves
    // the camera along viewsphere steps while physics steps.
    let mut s = setup("drill", 5)?;
    let mut rng = Rng::stream(5, 2);
    let mut view = s.sphere.initial_view(&mut rng);
    s.world
        .move_camera(&s.sphere.camera_pose(&view), true)
        .map_err(|e| e.to_string())?;
    let start_sim = s.world.time_s();
    let t = Instant::now();
    let mut moves = 0;
    while t.elapsed().as_secs_f64() < seconds {
        let d = vantage_schemas::Direction::ALL[rng.below(8)];
        let world = &s.world;
        let out = s
            .sphere
            .move_or_replace(&view, d, &mut rng, |v| {
                world.reachable(&s.sphere.camera_pose(v))
            })
            .ok_or("no valid move")?;
        view = out.view();
        s.world
            .move_camera(&s.sphere.camera_pose(&view), false)
            .map_err(|e| e.to_string())?;
        moves += 1;
    }
    let wall = t.elapsed().as_secs_f64();
    let sim = s.world.time_s() - start_sim;
    let steps = sim / s.world.config.dt_s;
    eprintln!(
        "full world (arm, gripper, table, drill), dt {:.2} ms: {moves} viewsphere moves, {sim:.1} s simulated in {wall:.2} s: {:.1}x real time, {:.0} steps/s (IK included)",
        s.world.config.dt_s * 1e3,
        sim / wall,
        steps / wall
    );
    if json {
        println!(
            "{}",
            serde_json::json!({"realtime_factor": sim / wall, "steps_per_s": steps / wall, "sim_s": sim, "wall_s": wall, "moves": moves, "dt_ms": s.world.config.dt_s * 1e3})
        );
    }
    Ok(())
}
