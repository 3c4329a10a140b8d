//! The state vector (docs/method.md section 7): Height Accumulated Features.

use crate::fusion::FusionOutput;
use crate::P3;
use serde::{Deserialize, Serialize};

/// Encoder settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HafConfig {
    /// Cells per side of each height grid (default 5; the 52-number state needs 5).
    pub cells: usize,
    /// The unexplored grid's side relative to the object grid's.
    pub unexplored_scale: f32,
}

impl Default for HafConfig {
    fn default() -> Self {
        Self {
            cells: 5,
            unexplored_scale: 1.5,
        }
    }
}

/// Largest height above the table per cell of a `cells` x `cells` grid of
/// side `side` centred on (cx, cy), divided by the side.
fn grid(
    points: &[P3],
    fused: &FusionOutput,
    cx: f32,
    cy: f32,
    side: f32,
    cells: usize,
) -> Vec<f32> {
    let mut out = vec![0.0f32; cells * cells];
    if side <= 0.0 {
        return out;
    }
    let cell = side / cells as f32;
    for p in points {
        let u = ((p.x - (cx - side / 2.0)) / cell).floor();
        let v = ((p.y - (cy - side / 2.0)) / cell).floor();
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
/// (delta theta wrapped into (-pi, pi], delta phi), radians.
pub fn encode(
    fused: &FusionOutput,
    delta_theta_rad: f64,
    delta_phi_rad: f64,
    config: &HafConfig,
) -> Vec<f32> {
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
    // The smallest square centred on the centroid that covers the object cloud
    // (slightly enlarged so the farthest point falls inside its cell).
    let half = obj
        .iter()
        .map(|p| (p.x - cx).abs().max((p.y - cy).abs()))
        .fold(0.0f32, f32::max)
        * (1.0 + 1e-4);
    let side = 2.0 * half;
    let mut state = grid(obj, fused, cx, cy, side, n);
    state.extend(grid(
        &fused.unexplored,
        fused,
        cx,
        cy,
        side * config.unexplored_scale,
        n,
    ));
    let wrapped = (delta_theta_rad + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
        - std::f64::consts::PI;
    state.push(wrapped as f32);
    state.push(delta_phi_rad as f32);
    state
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fusion::Plane;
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

    fn fused(object: Vec<P3>, unexplored: Vec<P3>) -> FusionOutput {
        FusionOutput {
            object_normals: vec![nalgebra::Vector3::z(); object.len()],
            voxel_size_m: 0.0075,
            object,
            table: vec![],
            plane: Plane {
                normal: [0.0, 0.0, 1.0],
                d: 0.0,
            },
            unexplored,
            first_centroid: Point3::origin(),
            frames: 1,
        }
    }

    #[test]
    fn a_box_gives_the_expected_heights_and_scaling_changes_nothing() {
        // The top face of a 10 x 10 cm box, 5 cm tall, centred at (0.2, -0.1):
        // the grid's side is 10 cm, every cell holds 0.05 / 0.10 = 0.5.
        let f = fused(box_cloud(0.2, -0.1, 0.1, 0.1, 0.05, 0.005), vec![]);
        let s = encode(&f, 0.3, -0.2, &HafConfig::default());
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
        let s2 = encode(
            &fused(tall.clone(), vec![]),
            0.0,
            0.0,
            &HafConfig::default(),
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
        let s3 = encode(&fused(scaled, vec![]), 0.0, 0.0, &HafConfig::default());
        for (a, b) in s2.iter().zip(&s3) {
            assert!((a - b).abs() < 1e-4, "{a} vs {b}");
        }
    }

    #[test]
    fn delta_theta_wraps() {
        let f = fused(box_cloud(0.0, 0.0, 0.05, 0.05, 0.02, 0.005), vec![]);
        let s = encode(
            &f,
            1.5 * std::f64::consts::TAU + 0.1,
            0.0,
            &HafConfig::default(),
        );
        // 3 pi + 0.1 is the same azimuth as -pi + 0.1.
        assert!(
            (s[50] as f64 - (0.1 - std::f64::consts::PI)).abs() < 1e-5,
            "{}",
            s[50]
        );
        // A small negative change stays as it is.
        let s = encode(&f, -0.3, 0.2, &HafConfig::default());
        assert!((s[50] + 0.3).abs() < 1e-6 && (s[51] - 0.2).abs() < 1e-6);
    }
}
