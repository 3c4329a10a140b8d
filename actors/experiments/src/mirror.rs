//! Mirrored samples (`train --mirror`): each labelled sample seen in a
//! mirror, as a second sample. The mirror is the vertical plane through
//! the viewsphere's centre and the camera. It leaves the camera where it is
//! and swaps its left and right, so east and west trade their labels, and
//! so do the diagonals; north and south keep theirs. The viewsphere's
//! workspace bounds only the polar angle, and the grasp planner scores a
//! pair of contacts alike in the mirror, so the mirrored scene's labels are
//! nearly the mirrored labels: a policy fitted on both sees every situation
//! from both sides. What is not mirror-symmetric (the arm's reach, the
//! world-aligned voxel grid and gains' box, and more) is listed in
//! docs/method.md section 9.

use crate::dataset::Sample;
use nalgebra::{Point3, Vector3};
use vantage_perception::{Plane, P3};

/// The direction that `k` (0 = N to 7 = NW, clockwise) becomes in the
/// mirror: N and S stay, E and W swap, and so do NE and NW, SE and SW.
pub fn mirrored_direction(k: usize) -> usize {
    (8 - k) % 8
}

/// `sample` seen in the mirror through its viewsphere's centre and its camera.
pub fn mirrored(sample: &Sample) -> Sample {
    let r = &sample.record;
    let centre = Point3::from(r.first_centroid);
    let theta = r.view[0];
    // The mirror's normal: horizontal, square to the camera's azimuth.
    let normal = Vector3::new(-theta.sin() as f32, theta.cos() as f32, 0.0);
    let reflect = |v: Vector3<f32>| v - normal * (2.0 * v.dot(&normal));
    let point = |p: &P3| centre + reflect(p - centre);
    let mut record = r.clone();
    // The start's azimuth reflects about the camera's; the polar angle stays.
    record.start[0] = wrap_angle(2.0 * theta - r.start[0]);
    let n = Vector3::from(r.plane.normal);
    let n_mirrored = reflect(n);
    record.plane = Plane {
        normal: n_mirrored.into(),
        // The plane keeps its height over the centre.
        d: r.plane.d + n.dot(&centre.coords) - n_mirrored.dot(&centre.coords),
    };
    for k in 0..8 {
        record.steps[mirrored_direction(k)] = r.steps[k];
        record.qualities[mirrored_direction(k)] = r.qualities[k];
    }
    record.label = mirrored_direction(r.label);
    Sample {
        record,
        object: sample.object.iter().map(point).collect(),
        unexplored: sample.unexplored.iter().map(point).collect(),
    }
}

/// `a` in (-pi, pi], as the viewsphere keeps azimuths.
fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let w = a.rem_euclid(TAU);
    if w > PI {
        w - TAU
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::SampleRecord;

    fn sample(view_theta: f64) -> Sample {
        Sample {
            record: SampleRecord {
                object: "box".into(),
                trial_seed: 7,
                moves_before: 1,
                start: [view_theta - 0.3, 0.6],
                view: [view_theta, 0.8],
                plane: Plane {
                    normal: [0.0, 0.0, 1.0],
                    d: -0.01,
                },
                first_centroid: [0.5, 0.1, 0.05],
                steps: [1, 2, 3, 4, 5, 5, 2, 1],
                qualities: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8],
                label: 7,
            },
            object: vec![Point3::new(0.52, 0.13, 0.07), Point3::new(0.47, 0.08, 0.02)],
            unexplored: vec![Point3::new(0.55, 0.05, 0.04)],
        }
    }

    #[test]
    fn east_and_west_trade_labels_and_north_south_keep_theirs() {
        let m = mirrored(&sample(0.4));
        assert_eq!(m.record.steps, [1, 1, 2, 5, 5, 4, 3, 2]);
        assert_eq!(m.record.qualities[2], 0.7, "E holds what W held");
        assert_eq!(m.record.qualities[4], 0.5, "S keeps its own");
        assert_eq!(m.record.label, 1, "NW's label becomes NE");
    }

    #[test]
    fn the_mirror_keeps_the_camera_and_heights_and_turns_the_start_about_it() {
        let s = sample(2.9);
        let m = mirrored(&s);
        assert_eq!(m.record.view, s.record.view);
        // 2 x 2.9 - 2.6 = 3.2, wrapped into (-pi, pi].
        assert!((m.record.start[0] - (3.2 - std::f64::consts::TAU)).abs() < 1e-12);
        assert_eq!(m.record.start[1], s.record.start[1]);
        let c = Point3::from(s.record.first_centroid);
        for (p, q) in s.object.iter().zip(&m.object) {
            assert!((p.z - q.z).abs() < 1e-6, "heights stay");
            assert!(
                ((p - c).norm() - (q - c).norm()).abs() < 1e-6,
                "distances stay"
            );
        }
        // The camera's azimuth line is the mirror: a point on it stays.
        let on_line = c + Vector3::new(2.9f32.cos(), 2.9f32.sin(), 0.3) * 0.1;
        let mut t = s.clone();
        t.object = vec![on_line];
        assert!((mirrored(&t).object[0] - on_line).norm() < 1e-6);
    }

    #[test]
    fn mirroring_twice_gives_the_sample_back() {
        let s = sample(-1.1);
        let back = mirrored(&mirrored(&s));
        assert_eq!(back.record.steps, s.record.steps);
        assert_eq!(back.record.label, s.record.label);
        assert!((back.record.start[0] - s.record.start[0]).abs() < 1e-12);
        for (p, q) in s.object.iter().zip(&back.object) {
            assert!((p - q).norm() < 1e-6);
        }
    }

    /// The mirror acts on the state as it should: a 5 x 5 grid's columns
    /// (the camera's left to right) reverse, the azimuth from the start
    /// changes sign, and the gains of east and west trade places. (With the
    /// camera on the world's x axis the mirror is square to the world's
    /// axes, as fusion's grid and the gains' box are.)
    #[test]
    fn the_mirrored_sample_encodes_as_the_mirrored_state() {
        let mut s = sample(0.0);
        s.record.first_centroid = [0.5, 0.0, 0.05];
        s.record.plane = Plane {
            normal: [0.0, 0.0, 1.0],
            d: 0.0,
        };
        // An L of two boxes, not symmetric about the mirror, and hidden
        // space behind it, away from the camera (which is on +x).
        let mut object = Vec::new();
        let mut unexplored = Vec::new();
        for i in 0..12 {
            for j in 0..12 {
                for k in 0..8 {
                    let (x, y, z) = (i as f32 * 0.005, j as f32 * 0.005, k as f32 * 0.01);
                    object.push(Point3::new(0.47 + x * 0.5, -0.03 + y, 0.001 + z));
                    if j < 6 {
                        object.push(Point3::new(0.47 + x, 0.03 + y * 0.5, 0.001 + z * 0.5));
                    }
                    unexplored.push(Point3::new(0.40 + x * 1.2, -0.04 + y * 1.3, 0.003 + z));
                }
            }
        }
        s.object = object;
        s.unexplored = unexplored;
        let haf = vantage_perception::HafConfig::default();
        let episode = vantage_episode::EpisodeConfig::new();
        let a = s.state(&haf, &episode);
        let b = mirrored(&s).state(&haf, &episode);
        assert_eq!(a.len(), 60);
        let n = haf.cells;
        for grid in 0..2 {
            for row in 0..n {
                for col in 0..n {
                    let at = |c: usize| grid * n * n + row * n + c;
                    assert!(
                        (a[at(col)] - b[at(n - 1 - col)]).abs() < 1e-4,
                        "grid {grid} row {row} col {col}: {} against {}",
                        a[at(col)],
                        b[at(n - 1 - col)]
                    );
                }
            }
        }
        assert!(a.iter().take(2 * n * n).any(|&h| h > 0.0));
        assert!((a[50] + b[50]).abs() < 1e-6, "the azimuth from the start");
        assert_eq!(a[51], b[51], "the polar angle");
        for k in 0..8 {
            let (g, h) = (a[52 + k], b[52 + mirrored_direction(k)]);
            assert!((g - h).abs() < 0.05, "gain {k}: {g} against {h}");
        }
        assert!(
            a[52..].iter().any(|&g| g > 0.0),
            "some view reveals something"
        );
    }
}
