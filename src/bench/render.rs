//! `vantage bench render`: depth frames of every test object, 640x480, one core.

use crate::cmd::common::setup;
use std::time::Instant;
use vantage_runtime::latency::LatencyRecorder;
use vantage_scene::camera::{CameraConfig, Renderer};
use vantage_scene::objects::{self, Split};
use vantage_scene::rng::Rng;

pub fn run(json: bool, views: usize) -> anyhow::Result<()> {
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
        let m = mine
            .summary("frame")
            .ok_or_else(|| anyhow::anyhow!("no frames"))?;
        let r = reference
            .summary("frame")
            .ok_or_else(|| anyhow::anyhow!("no frames"))?;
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
    let all = rec
        .summary("frame")
        .ok_or_else(|| anyhow::anyhow!("no frames"))?;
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
