//! Closed-form inverse kinematics of the arm. Its joints are yaw, shoulder
//! pitch, elbow pitch and a spherical wrist (roll, pitch, roll whose axes
//! meet at the wrist centre, `wrist_m` above the flange), so every flange
//! pose has at most eight solutions: shoulder in front or behind (yaw and
//! yaw + pi), elbow one way or the other, wrist pitch positive or negative.
//! Choosing the solution nearest the previous one keeps a path on one
//! branch; no iteration, no seeds that can land on another branch.

use crate::arm::ArmDesign;
use nalgebra::{Isometry3, Matrix3, Vector3};
use std::f64::consts::{PI, TAU};

/// Below this sine of the wrist pitch the two wrist rolls are one rotation.
const WRIST_SINGULAR: f64 = 1e-9;
/// Below this distance of the wrist centre from the base axis, metres, the
/// yaw is free.
const AXIS_SINGULAR_M: f64 = 1e-9;

/// Why a flange pose has no joint solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NoSolution {
    /// The wrist centre is out of the arm's reach.
    OutOfReach {
        /// Distance from the shoulder to the wrist centre, metres.
        distance_m: f64,
        /// Nearest and farthest distances the arm reaches, metres.
        reach_m: [f64; 2],
    },
    /// Solutions exist, but each has a joint beyond its limits.
    Limits,
}

impl std::fmt::Display for NoSolution {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NoSolution::OutOfReach {
                distance_m,
                reach_m: [lo, hi],
            } => write!(
                f,
                "the wrist centre is {:.0} mm from the shoulder, outside the arm's reach of {:.0} to {:.0} mm",
                distance_m * 1e3,
                lo * 1e3,
                hi * 1e3
            ),
            NoSolution::Limits => write!(f, "every joint solution has a joint beyond its limits"),
        }
    }
}

/// Wraps an angle into (-pi, pi].
fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(TAU);
    if w > PI {
        w - TAU
    } else {
        w
    }
}

fn rot_y(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

fn rot_z(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Every joint solution of `flange` (the flange frame into the world),
/// limits not applied; `seed` fixes the free angles at singularities.
pub fn all_solutions(
    design: &ArmDesign,
    flange: &Isometry3<f64>,
    seed: &[f64; 6],
) -> Result<Vec<[f64; 6]>, NoSolution> {
    let c = &design.config;
    let (l1, l2) = (c.upper_arm_m, c.forearm_m);
    let r_f = flange.rotation.to_rotation_matrix().into_inner();
    // The flange hangs `wrist_m` below the wrist centre along its own z.
    let wrist = flange.translation.vector + r_f * Vector3::new(0.0, 0.0, c.wrist_m);
    let shoulder = Vector3::new(c.base_m[0], c.base_m[1], c.base_m[2] - c.base_offset_m);
    let d = wrist - shoulder;
    let distance_m = d.norm();
    let cos_elbow = (distance_m * distance_m - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
    if !(-1.0..=1.0).contains(&cos_elbow) {
        return Err(NoSolution::OutOfReach {
            distance_m,
            reach_m: [(l1 - l2).abs(), l1 + l2],
        });
    }
    let horizontal = d.x.hypot(d.y);
    let heading = if horizontal < AXIS_SINGULAR_M {
        seed[0]
    } else {
        d.y.atan2(d.x)
    };
    let mut out = Vec::with_capacity(8);
    // The planar arm reaches out by `a` along the yawed x and down by `b`:
    // a = -(L1 sin q2 + L2 sin(q2 + q3)), b = -(L1 cos q2 + L2 cos(q2 + q3)).
    for (q1, reach) in [(heading, horizontal), (wrap(heading + PI), -horizontal)] {
        let (a, b) = (-reach, -d.z);
        for q3 in [cos_elbow.acos(), -cos_elbow.acos()] {
            let q2 = a.atan2(b) - (l2 * q3.sin()).atan2(l1 + l2 * q3.cos());
            let r03 = rot_z(q1) * rot_y(q2 + q3);
            let m = r03.transpose() * r_f;
            for wrist_q in wrist_angles(&m, seed) {
                out.push([q1, wrap(q2), q3, wrist_q[0], wrist_q[1], wrist_q[2]]);
            }
        }
    }
    Ok(out)
}

/// The two roll-pitch-roll (z-y-z) decompositions of the wrist's rotation `m`.
fn wrist_angles(m: &Matrix3<f64>, seed: &[f64; 6]) -> [[f64; 3]; 2] {
    let s5 = m[(0, 2)].hypot(m[(1, 2)]);
    if s5 < WRIST_SINGULAR {
        // Pitch 0: only q4 + q6 is fixed; keep q4 where it was.
        let sum = m[(1, 0)].atan2(m[(0, 0)]);
        let q4 = seed[3];
        let one = [q4, 0.0, wrap(sum - q4)];
        return [one, one];
    }
    let q5 = s5.atan2(m[(2, 2)]);
    let q4 = m[(1, 2)].atan2(m[(0, 2)]);
    let q6 = m[(2, 1)].atan2(-m[(2, 0)]);
    [[q4, q5, q6], [wrap(q4 + PI), -q5, wrap(q6 + PI)]]
}

/// Time for the slowest joint to go from `a` to `b` at the joint speed
/// limits: how far apart two configurations are for the arm.
pub fn joint_time_s(design: &ArmDesign, a: &[f64; 6], b: &[f64; 6]) -> f64 {
    (0..6)
        .map(|i| (a[i] - b[i]).abs() / design.config.max_speed_rad_s[i])
        .fold(0.0, f64::max)
}

/// The solution within the joint limits nearest `seed` (by the slowest
/// joint's time), each angle taken modulo a full turn nearest the seed.
pub fn nearest(
    design: &ArmDesign,
    flange: &Isometry3<f64>,
    seed: &[f64; 6],
) -> Result<[f64; 6], NoSolution> {
    let limits = &design.config.limits_rad;
    let within = |i: usize, a: f64| a >= limits[i][0] - 1e-9 && a <= limits[i][1] + 1e-9;
    let mut best: Option<(f64, [f64; 6])> = None;
    'solutions: for raw in all_solutions(design, flange, seed)? {
        let mut q = [0.0; 6];
        for i in 0..6 {
            let base = seed[i] + wrap(raw[i] - seed[i]);
            let pick = [base, base - TAU, base + TAU]
                .into_iter()
                .filter(|a| within(i, *a))
                .min_by(|a, b| (a - seed[i]).abs().total_cmp(&(b - seed[i]).abs()));
            match pick {
                Some(a) => q[i] = a,
                None => continue 'solutions,
            }
        }
        let cost = joint_time_s(design, &q, seed);
        if best.is_none_or(|(c, _)| cost < c) {
            best = Some((cost, q));
        }
    }
    best.map(|(_, q)| q).ok_or(NoSolution::Limits)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::ArmConfig;
    use vantage_scene::rng::Rng;

    fn design() -> ArmDesign {
        ArmDesign::new(ArmConfig::default())
    }

    fn random_q(rng: &mut Rng, d: &ArmDesign) -> [f64; 6] {
        std::array::from_fn(|i| {
            let [lo, hi] = d.config.limits_rad[i];
            lo + (hi - lo) * rng.uniform()
        })
    }

    #[test]
    fn every_solution_reproduces_the_pose_and_the_nearest_is_the_one_it_came_from() {
        let d = design();
        let mut rng = Rng::new(7);
        for _ in 0..2000 {
            let q = random_q(&mut rng, &d);
            let pose = d.flange_pose(&q);
            let solutions = all_solutions(&d, &pose, &q).unwrap();
            assert!(!solutions.is_empty());
            for s in &solutions {
                let back = d.flange_pose(s);
                let err = (back.translation.vector - pose.translation.vector).norm();
                assert!(err < 1e-9, "{q:?} -> {s:?}: {err} m");
                assert!(back.rotation.angle_to(&pose.rotation) < 1e-9);
            }
            let near = nearest(&d, &pose, &q).unwrap();
            assert!(joint_time_s(&d, &near, &q) < 1e-6, "{q:?} -> {near:?}");
        }
    }

    #[test]
    fn a_pose_beyond_reach_says_how_far_it_is() {
        let d = design();
        let far = Isometry3::translation(2.0, 0.0, 0.9);
        let e = nearest(&d, &far, &[0.0; 6]).unwrap_err();
        assert!(matches!(e, NoSolution::OutOfReach { .. }));
        assert!(e.to_string().contains("outside the arm's reach"), "{e}");
    }
}
