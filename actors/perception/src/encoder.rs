//! The state vector (docs/method.md section 7): Height Accumulated Features.

use crate::fusion::FusionOutput;
use crate::gain::{gains, NextViews};
use crate::P3;
use serde::{Deserialize, Serialize};
use vantage_schemas::{STATE_CAPACITY, STATE_LEN};

/// The axes of the height grids on the table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HafFrame {
    /// World x and y, as in the paper. The moves are the camera's own
    /// (east is camera-right), so with a world-aligned grid the same scene
    /// asks for different moves from different azimuths, and the state
    /// does not say which azimuth it was seen from.
    World,
    /// Turned with the camera's azimuth: columns run to the camera's right,
    /// rows away from it, so that a region on the camera's right is in the
    /// same cells whichever side of the object the camera is on.
    ///
    /// The last number is then the camera's polar angle itself, not its
    /// change since the start: the table is what a view's elevation is
    /// measured from, and over the top of an object (the workspace's
    /// 5-degree limit) only it says where the camera is.
    Camera,
}

impl HafFrame {
    /// A policy file written before the frame existed was fitted on
    /// world-aligned grids.
    fn legacy() -> Self {
        HafFrame::World
    }
}

/// Encoder settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HafConfig {
    /// Cells per side of each height grid (default 5; the 52-number state needs 5).
    pub cells: usize,
    /// The unexplored grid's side relative to the object grid's.
    pub unexplored_scale: f32,
    /// The grids' axes: `world` (the paper's) or `camera`.
    #[serde(default = "HafFrame::legacy")]
    pub frame: HafFrame,
    /// Beyond the paper: append each direction's information gain (8
    /// numbers, [`crate::gain::gains`]) to the state, 60 numbers in all.
    /// A policy file written before it existed has none.
    #[serde(default)]
    pub gains: bool,
    /// With `gains`: only unexplored points within this distance of the
    /// object cloud's box are counted, metres (default 0.04, half the
    /// gripper's 80 mm stroke: where a hidden face that pairs with a seen
    /// one can be).
    #[serde(default = "default_gain_margin")]
    pub gain_margin_m: f32,
}

fn default_gain_margin() -> f32 {
    0.04
}

impl Default for HafConfig {
    fn default() -> Self {
        Self {
            cells: 5,
            unexplored_scale: 1.5,
            // The shipped policy's (docs/results.md, "A state in the
            // camera's frame").
            frame: HafFrame::Camera,
            // The shipped policy's (docs/results.md, "Information gain in
            // the state").
            gains: true,
            gain_margin_m: default_gain_margin(),
        }
    }
}

/// The grid's two axes on the table, unit xy vectors: columns, rows.
fn axes(frame: HafFrame, theta_rad: f64) -> ([f32; 2], [f32; 2]) {
    match frame {
        HafFrame::World => ([1.0, 0.0], [0.0, 1.0]),
        HafFrame::Camera => {
            // The camera sits at azimuth theta and looks at the centre:
            // away from it is -(cos, sin), its right (away x up) (-sin, cos).
            let (st, ct) = (theta_rad.sin() as f32, theta_rad.cos() as f32);
            ([-st, ct], [-ct, -st])
        }
    }
}

/// A point's coordinates along the grid's axes. World axes give x and y
/// exactly (so world-aligned states are what they always were).
fn project(x: f32, y: f32, (cols, rows): ([f32; 2], [f32; 2])) -> [f32; 2] {
    [x * cols[0] + y * cols[1], x * rows[0] + y * rows[1]]
}

/// Largest height above the table per cell of a `cells` x `cells` grid of
/// side `side` centred on `centre`, divided by the side; `uv` holds the
/// points' coordinates along the grid's axes, as `centre` is.
fn grid(
    points: &[P3],
    uv: &[[f32; 2]],
    fused: &FusionOutput,
    centre: [f32; 2],
    side: f32,
    cells: usize,
) -> Vec<f32> {
    let mut out = vec![0.0f32; cells * cells];
    if side <= 0.0 {
        return out;
    }
    let cell = side / cells as f32;
    for (p, [pu, pv]) in points.iter().zip(uv) {
        let u = ((pu - (centre[0] - side / 2.0)) / cell).floor();
        let v = ((pv - (centre[1] - side / 2.0)) / cell).floor();
        if u < 0.0 || v < 0.0 || u >= cells as f32 || v >= cells as f32 {
            continue;
        }
        let h = fused.plane.height(p).max(0.0) / side;
        let k = v as usize * cells + u as usize;
        out[k] = out[k].max(h);
    }
    out
}

/// The 52-number state: 25 object heights, 25 unexplored heights, then the
/// camera's displacement on the viewsphere since the episode's start
/// (delta theta wrapped into (-pi, pi], delta phi; in the camera frame phi
/// itself), radians; with `gains`, then the eight directions' gains from
/// `next`. `view` and `start` are (theta, phi) of the current and the
/// first view.
pub fn encode(
    fused: &FusionOutput,
    view: [f64; 2],
    start: [f64; 2],
    config: &HafConfig,
    next: &NextViews,
) -> Vec<f32> {
    let mut state = heights(fused, view, start, config);
    if config.gains {
        state.extend(gains(fused, next, config.gain_margin_m));
    }
    state
}

/// The state's numbers under `config`: 52, or 60 with `gains`.
pub fn state_len(config: &HafConfig) -> usize {
    if config.gains {
        STATE_CAPACITY
    } else {
        STATE_LEN
    }
}

/// The paper's 52 numbers.
fn heights(fused: &FusionOutput, view: [f64; 2], start: [f64; 2], config: &HafConfig) -> Vec<f32> {
    let n = config.cells;
    let obj = &fused.object;
    let (cx, cy) = if obj.is_empty() {
        (fused.first_centroid.x, fused.first_centroid.y)
    } else {
        let s = obj.iter().fold((0.0f64, 0.0f64), |a, p| {
            (a.0 + p.x as f64, a.1 + p.y as f64)
        });
        (
            (s.0 / obj.len() as f64) as f32,
            (s.1 / obj.len() as f64) as f32,
        )
    };
    let axes = axes(config.frame, view[0]);
    let centre = project(cx, cy, axes);
    let uv = |points: &[P3]| -> Vec<[f32; 2]> {
        points.iter().map(|p| project(p.x, p.y, axes)).collect()
    };
    let obj_uv = uv(obj);
    // The smallest square centred on the centroid that covers the object cloud
    // (slightly enlarged so the farthest point falls inside its cell).
    let half = obj_uv
        .iter()
        .map(|[u, v]| (u - centre[0]).abs().max((v - centre[1]).abs()))
        .fold(0.0f32, f32::max)
        * (1.0 + 1e-4);
    let side = 2.0 * half;
    let mut state = grid(obj, &obj_uv, fused, centre, side, n);
    let unexplored = &fused.unexplored;
    let scale = config.unexplored_scale;
    state.extend(grid(
        unexplored,
        &uv(unexplored),
        fused,
        centre,
        side * scale,
        n,
    ));
    let delta_theta = view[0] - start[0];
    let wrapped = (delta_theta + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
        - std::f64::consts::PI;
    state.push(wrapped as f32);
    state.push(match config.frame {
        HafFrame::World => (view[1] - start[1]) as f32,
        HafFrame::Camera => view[1] as f32,
    });
    state
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    fn box_cloud(cx: f32, cy: f32, sx: f32, sy: f32, h: f32, step: f32) -> Vec<P3> {
        let mut pts = Vec::new();
        let (nx, ny) = ((sx / step) as i32, (sy / step) as i32);
        for i in 0..=nx {
            for j in 0..=ny {
                pts.push(Point3::new(
                    cx - sx / 2.0 + i as f32 * step,
                    cy - sy / 2.0 + j as f32 * step,
                    h,
                ));
            }
        }
        pts
    }

    /// The paper's world-aligned grids (the default is the camera's frame).
    fn world() -> HafConfig {
        HafConfig {
            frame: HafFrame::World,
            ..HafConfig::default()
        }
    }

    fn fused(object: Vec<P3>, unexplored: Vec<P3>) -> FusionOutput {
        FusionOutput::of(object, unexplored)
    }

    #[test]
    fn a_box_gives_the_expected_heights_and_scaling_changes_nothing() {
        // The top face of a 10 x 10 cm box, 5 cm tall, centred at (0.2, -0.1):
        // the grid's side is 10 cm, every cell holds 0.05 / 0.10 = 0.5.
        let f = fused(box_cloud(0.2, -0.1, 0.1, 0.1, 0.05, 0.005), vec![]);
        let s = heights(&f, [0.3, -0.2], [0.0, 0.0], &world());
        assert_eq!(s.len(), 52);
        for (k, v) in s[..25].iter().enumerate() {
            assert!((v - 0.5).abs() < 1e-4, "cell {k}: {v}");
        }
        assert!(s[25..50].iter().all(|&v| v == 0.0));
        assert!((s[50] - 0.3).abs() < 1e-6 && (s[51] + 0.2).abs() < 1e-6);
        // A box twice as tall on one half: those cells hold twice the height.
        let mut tall = box_cloud(0.2, -0.1, 0.1, 0.1, 0.05, 0.005);
        tall.retain(|p| p.x < 0.2 - 0.01);
        tall.extend(box_cloud(0.225, -0.1, 0.05, 0.1, 0.10, 0.005));
        let s2 = heights(
            &fused(tall.clone(), vec![]),
            [0.0, 0.0],
            [0.0, 0.0],
            &world(),
        );
        // The taller half's cells hold twice what the shorter half's do.
        assert!(
            s2[4] > 0.0 && (s2[4] - 2.0 * s2[0]).abs() < 1e-3,
            "{} vs {}",
            s2[4],
            s2[0]
        );
        // Scaling the whole scene by 3 leaves the state unchanged.
        let scaled: Vec<P3> = tall.iter().map(|p| Point3::from(p.coords * 3.0)).collect();
        let s3 = heights(&fused(scaled, vec![]), [0.0, 0.0], [0.0, 0.0], &world());
        for (a, b) in s2.iter().zip(&s3) {
            assert!((a - b).abs() < 1e-4, "{a} vs {b}");
        }
    }

    #[test]
    fn delta_theta_wraps() {
        let f = fused(box_cloud(0.0, 0.0, 0.05, 0.05, 0.02, 0.005), vec![]);
        let s = heights(
            &f,
            [1.5 * std::f64::consts::TAU + 0.1, 0.0],
            [0.0, 0.0],
            &world(),
        );
        // 3 pi + 0.1 is the same azimuth as -pi + 0.1.
        assert!(
            (s[50] as f64 - (0.1 - std::f64::consts::PI)).abs() < 1e-5,
            "{}",
            s[50]
        );
        // A small negative change stays as it is.
        let s = heights(&f, [-0.3, 0.2], [0.0, 0.0], &world());
        assert!((s[50] + 0.3).abs() < 1e-6 && (s[51] - 0.2).abs() < 1e-6);
    }

    #[test]
    fn a_camera_frame_state_turns_with_the_camera() {
        // An L of two boxes, one taller, seen from azimuth 0.3; then the
        // whole scene and the camera turned together by 1.1 rad about the
        // vertical through the origin.
        let mut scene = box_cloud(0.03, 0.01, 0.06, 0.02, 0.04, 0.0033);
        scene.extend(box_cloud(0.0, 0.04, 0.02, 0.06, 0.09, 0.0033));
        let turn = |points: &[P3], a: f32| -> Vec<P3> {
            let (s, c) = a.sin_cos();
            let turned = points
                .iter()
                .map(|p| Point3::new(c * p.x - s * p.y, s * p.x + c * p.y, p.z));
            turned.collect()
        };
        let hole = box_cloud(-0.04, 0.0, 0.02, 0.02, 0.03, 0.0033);
        let (t0, a) = (0.3, 1.1f32);
        let camera = HafConfig {
            frame: HafFrame::Camera,
            ..HafConfig::default()
        };
        let before = heights(
            &fused(scene.clone(), hole.clone()),
            [t0, 0.8],
            [t0, 0.8],
            &camera,
        );
        let after_fused = fused(turn(&scene, a), turn(&hole, a));
        let after = heights(
            &after_fused,
            [t0 + a as f64, 0.8],
            [t0 + a as f64, 0.8],
            &camera,
        );
        assert!(before[..25].iter().any(|&v| v > 0.0) && before[25..50].iter().any(|&v| v > 0.0));
        for (k, (b, t)) in before.iter().zip(&after).enumerate() {
            assert!((b - t).abs() < 1e-4, "cell {k}: {b} vs {t}");
        }
        // World-aligned grids see the turned scene differently.
        let w = world();
        let w0 = heights(&fused(scene, hole), [t0, 0.8], [t0, 0.8], &w);
        let w1 = heights(&after_fused, [t0 + a as f64, 0.8], [t0 + a as f64, 0.8], &w);
        assert!(w0.iter().zip(&w1).any(|(b, t)| (b - t).abs() > 1e-2));
    }

    #[test]
    fn a_policy_file_without_a_frame_was_fitted_on_world_grids() {
        let old: HafConfig =
            serde_json::from_str(r#"{"cells": 5, "unexplored_scale": 1.5}"#).unwrap();
        assert_eq!(old.frame, HafFrame::World);
        let cam: HafConfig = serde_json::from_str(r#"{"frame": "camera"}"#).unwrap();
        assert_eq!(cam.frame, HafFrame::Camera);
        let bad = serde_json::from_str::<HafConfig>(r#"{"frame": "camra"}"#).unwrap_err();
        assert!(bad.to_string().contains("unknown variant `camra`"), "{bad}");
    }
}
