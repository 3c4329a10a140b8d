//! `vantage bench physics`: physics speed of the full world against real time.

use crate::cmd::common::setup;
use std::time::Instant;
use vantage_scene::rng::Rng;

pub fn run(json: bool, seconds: f64) -> anyhow::Result<()> {
    // The full world: table, arm with gripper, a settled drill; the arm moves
    // the camera along viewsphere steps while physics steps.
    let mut s = setup("drill", 5)?;
    let mut rng = Rng::stream(5, 2);
    let mut view = s.sphere.initial_view(&mut rng);
    s.world.move_camera(&s.sphere.camera_pose(&view), true)?;
    let start_sim = s.world.time_s();
    let t = Instant::now();
    let mut moves = 0;
    while t.elapsed().as_secs_f64() < seconds {
        let d = vantage_schemas::Direction::ALL[rng.below(8)];
        let (world, sphere) = (&s.world, &s.sphere);
        let from = sphere.direction_to(&world.camera_pose().translation.vector.into());
        let step = vantage_shells::motion::ARC_STEP_DEG;
        // As `vantage run` drives it: along the viewsphere arc, a move
        // without a clear route refused.
        let out = sphere
            .move_or_replace(&view, d, &mut rng, |v| {
                world.reachable(&sphere.camera_pose(v))
                    && world.plan_camera_move(&sphere.arc(&from, v, step)).is_ok()
            })
            .ok_or_else(|| anyhow::anyhow!("no valid move"))?;
        view = out.view();
        let arc = s.sphere.arc(&from, &view, step);
        s.world.move_camera_along(&arc)?;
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
