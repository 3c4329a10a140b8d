//! `vantage bench motion`: viewsphere moves of the arm under physics, as
//! `vantage run` drives them: along the sphere's arc (or a joint path where
//! the arc jumps), time-parameterised within the joints' limits. Each move
//! is also made the old way, the camera on a straight chord, from the same
//! state, for comparison.

use crate::cmd::common::setup;
use vantage_physics::Route;
use vantage_runtime::latency::LatencyRecorder;
use vantage_scene::objects::{self, Split};
use vantage_scene::rng::Rng;
use vantage_schemas::Direction;
use vantage_shells::motion::ARC_STEP_DEG;

/// `vantage bench motion`.
pub fn run(json: bool, walks: usize, steps: usize) -> anyhow::Result<()> {
    let mut rec = LatencyRecorder::new();
    let (mut arcs, mut joints, mut refused, mut worst_ratio) = (0usize, 0usize, 0usize, 0.0f64);
    let test = objects::library()
        .into_iter()
        .filter(|o| o.split == Split::Test);
    for object in test {
        for walk in 0..walks {
            let mut s = setup(&object.name, 100 + walk as u64)?;
            let mut rng = Rng::stream(100 + walk as u64, 2);
            let mut view = s.sphere.initial_view(&mut rng);
            s.world.move_camera(&s.sphere.camera_pose(&view), true)?;
            for _ in 0..steps {
                let from = s
                    .sphere
                    .direction_to(&s.world.camera_pose().translation.vector.into());
                let (world, sphere) = (&s.world, &s.sphere);
                let d = Direction::ALL[rng.below(8)];
                let clear = |v: &vantage_scene::viewsphere::View| {
                    world.reachable(&sphere.camera_pose(v))
                        && world
                            .plan_camera_move(&sphere.arc(&from, v, ARC_STEP_DEG))
                            .is_ok()
                };
                let Some(out) = sphere.move_or_replace(&view, d, &mut rng, clear) else {
                    refused += 1;
                    break;
                };
                view = out.view();
                // The old way first, from the same state.
                let before = s.world.snapshot()?;
                let target = s.sphere.camera_pose(&view);
                if let Ok(chord) = s.world.move_camera(&target, false) {
                    rec.record("chord", (chord.sim_s * 1e9) as u64);
                }
                s.world.restore(&before)?;
                let arc = s.sphere.arc(&from, &view, ARC_STEP_DEG);
                let r = s.world.move_camera_along(&arc)?;
                rec.record("move", (r.sim_s * 1e9) as u64);
                rec.record("profile", (r.planned_s * 1e9) as u64);
                worst_ratio =
                    worst_ratio.max((r.sim_s - r.planned_s).abs() / r.planned_s.max(1e-9));
                match r.route {
                    Route::Arc => arcs += 1,
                    _ => joints += 1,
                }
            }
        }
    }
    let get = |k: &str| {
        rec.summary(k)
            .ok_or_else(|| anyhow::anyhow!("no {k} measured"))
    };
    let (m, p, c) = (get("move")?, get("profile")?, get("chord")?);
    eprintln!(
        "{} viewsphere moves of 20 degrees under physics (5 test objects x {walks} walks x {steps} steps):\n  arc, profiled:   p50 {:.0} ms, p90 {:.0} ms, p99 {:.0} ms, max {:.0} ms ({arcs} along the arc, {joints} by a joint path; {refused} walks ran out of moves)\n  its profiles:    p50 {:.0} ms, p99 {:.0} ms; a move takes at most {:.1}% more or less than its profile\n  straight chord:  p50 {:.0} ms, p90 {:.0} ms, p99 {:.0} ms, max {:.0} ms",
        m.count, m.p50, m.p90, m.p99, m.max, p.p50, p.p99, worst_ratio * 100.0, c.p50, c.p90, c.p99, c.max
    );
    if json {
        println!(
            "{}",
            serde_json::json!({
                "moves": m.count, "p50_ms": m.p50, "p90_ms": m.p90, "p99_ms": m.p99, "max_ms": m.max,
                "profile_p50_ms": p.p50, "profile_p99_ms": p.p99, "worst_off_profile": worst_ratio,
                "arc": arcs, "joint": joints,
                "chord_p50_ms": c.p50, "chord_p99_ms": c.p99, "chord_max_ms": c.max,
            })
        );
    }
    Ok(())
}
