//! Stage latencies of a completed cycle, from the stamps its messages carry.

use vantage_runtime::latency::{ChromeTrace, LatencyRecorder};
use vantage_schemas::{Stage, Tag};

/// One camera frame at 30 Hz: the cycle's budget.
pub const FRAME_NS: u64 = 33_333_333;

/// Records each stage of a cycle in `latency` and `trace`; returns the
/// cycle's latency, capture to direction (0 without a direction).
pub fn record_cycle(
    latency: &mut LatencyRecorder,
    trace: &mut ChromeTrace,
    grasp: &Tag,
    direction: Option<&Tag>,
) -> u64 {
    let s = |t: &Tag, st: Stage| t.stamps_ns[st as usize];
    let mut span = |name: &str, a: u64, b: u64, track: u32| {
        if a > 0 && b >= a {
            latency.record(name, b - a);
            let args = [
                ("episode", serde_json::json!(grasp.episode)),
                ("cycle", serde_json::json!(grasp.cycle)),
            ];
            trace.span(track, name, name, a, b, &args);
        }
    };
    let g = |st| s(grasp, st);
    // The first view's request spawns and settles the object: `start`;
    // `motion` is the viewsphere moves alone.
    let moved = if grasp.cycle == 0 { "start" } else { "motion" };
    span(moved, g(Stage::Request), g(Stage::Motion), 1);
    span("render", g(Stage::Motion), g(Stage::Capture), 2);
    span("sensor_send", g(Stage::Capture), g(Stage::SensorSend), 2);
    span("fusion", g(Stage::SensorSend), g(Stage::Fusion), 3);
    span("grasp", g(Stage::Fusion), g(Stage::Grasp), 4);
    span("capture_to_grasp", g(Stage::Capture), g(Stage::Grasp), 7);
    let Some(d) = direction else {
        return 0;
    };
    span("encoder", s(d, Stage::Fusion), s(d, Stage::Encoder), 5);
    span("policy", s(d, Stage::Encoder), s(d, Stage::Policy), 6);
    // The cycle ends when both the direction and the grasp verdict are in.
    let (a, b) = (
        s(d, Stage::Capture),
        s(d, Stage::Policy).max(g(Stage::Grasp)),
    );
    span("cycle", a, b, 0);
    b.saturating_sub(a)
}
