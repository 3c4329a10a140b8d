//! Time-parameterised joint paths: a trapezoidal speed profile along a
//! piecewise-linear joint path, within every joint's speed and acceleration
//! limits.
//!
//! The path is measured in "seconds at full speed": a segment's length is
//! the time its slowest joint needs at its speed limit. Moving along that
//! measure at rate at most 1 keeps every joint within its speed limit; the
//! rate's acceleration is bounded so that every joint's stays within its
//! own limit on every segment. The waypoints of a planned path are dense
//! (a few degrees apart), so the turns between segments ask little more.

use crate::arm::ArmDesign;

/// A trapezoidal profile of a path coordinate: accelerate at `accel`,
/// cruise at `speed`, decelerate at `accel`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trapezoid {
    /// Path length, in the coordinate's units.
    pub length: f64,
    /// Cruise rate (the peak, for a triangular profile).
    pub speed: f64,
    /// Acceleration and deceleration.
    pub accel: f64,
}

impl Trapezoid {
    /// The fastest profile over `length` within `speed` and `accel`, slowed
    /// so that it takes at least `min_duration_s`.
    pub fn new(length: f64, speed: f64, accel: f64, min_duration_s: f64) -> Self {
        let length = length.max(0.0);
        // Triangular when the cruise speed cannot be reached.
        let speed = speed.min((length * accel).sqrt());
        let mut t = Trapezoid {
            length,
            speed,
            accel,
        };
        let least = 2.0 * (length / accel).sqrt();
        if t.duration() < min_duration_s && length > 0.0 {
            // T = L / v + v / a, solved for the slower v.
            let total = min_duration_s.max(least);
            let disc = (total * total - 4.0 * length / accel).max(0.0);
            t.speed = (total - disc.sqrt()) * accel / 2.0;
        }
        t
    }

    /// Seconds from start to stop.
    pub fn duration(&self) -> f64 {
        if self.length <= 0.0 || self.speed <= 0.0 {
            return 0.0;
        }
        self.length / self.speed + self.speed / self.accel
    }

    /// The coordinate, its rate and its acceleration at time `t` (clamped
    /// to the profile).
    pub fn at(&self, t: f64) -> (f64, f64, f64) {
        let total = self.duration();
        if total <= 0.0 {
            return (self.length, 0.0, 0.0);
        }
        let t = t.clamp(0.0, total);
        let ramp = self.speed / self.accel;
        if t < ramp {
            (0.5 * self.accel * t * t, self.accel * t, self.accel)
        } else if t > total - ramp {
            let r = total - t;
            (
                self.length - 0.5 * self.accel * r * r,
                self.accel * r,
                if r > 0.0 { -self.accel } else { 0.0 },
            )
        } else {
            (
                0.5 * self.speed * ramp + self.speed * (t - ramp),
                self.speed,
                0.0,
            )
        }
    }
}

/// A joint path with its profile.
#[derive(Debug, Clone)]
pub struct TimedPath {
    points: Vec<[f64; 6]>,
    /// Cumulative length at each point, seconds at full speed.
    along: Vec<f64>,
    /// The profile of the coordinate along the path.
    pub profile: Trapezoid,
}

impl TimedPath {
    /// Times `points` (the first is where the arm is) within `design`'s
    /// limits, the accelerations scaled by `accel_scale`, taking at least
    /// `min_duration_s`.
    pub fn new(
        design: &ArmDesign,
        points: Vec<[f64; 6]>,
        min_duration_s: f64,
        accel_scale: f64,
    ) -> Self {
        let (speed, accel) = (
            &design.config.max_speed_rad_s,
            &design.config.max_accel_rad_s2,
        );
        let mut along = vec![0.0];
        // The rate's acceleration: on each segment joint i moves
        // |dq_i| / len per unit of the coordinate, so its acceleration is
        // that times the rate's.
        let mut rate_accel = f64::INFINITY;
        for w in points.windows(2) {
            let len = crate::ik::joint_time_s(design, &w[0], &w[1]);
            if len > 1e-12 {
                for i in 0..6 {
                    let per = (w[1][i] - w[0][i]).abs() / len;
                    if per > 1e-12 {
                        rate_accel = rate_accel.min(accel[i] / per);
                    }
                }
            }
            along.push(along.last().copied().unwrap_or(0.0) + len);
        }
        if !rate_accel.is_finite() {
            rate_accel = speed
                .iter()
                .zip(accel)
                .map(|(v, a)| a / v)
                .fold(f64::INFINITY, f64::min);
        }
        let length = along.last().copied().unwrap_or(0.0);
        let rate_accel = rate_accel * accel_scale.clamp(1e-3, 1.0);
        TimedPath {
            profile: Trapezoid::new(length, 1.0, rate_accel, min_duration_s),
            points,
            along,
        }
    }

    /// Seconds the profile takes.
    pub fn duration(&self) -> f64 {
        self.profile.duration()
    }

    /// The joint angles, velocities and accelerations at time `t`.
    pub fn at(&self, t: f64) -> ([f64; 6], [f64; 6], [f64; 6]) {
        let (s, rate, rate_dot) = self.profile.at(t);
        let last = self.points.len() - 1;
        if last == 0 {
            return (self.points[0], [0.0; 6], [0.0; 6]);
        }
        let k = self.along.partition_point(|&c| c < s).clamp(1, last);
        let len = (self.along[k] - self.along[k - 1]).max(1e-12);
        let f = ((s - self.along[k - 1]) / len).clamp(0.0, 1.0);
        let (a, b) = (self.points[k - 1], self.points[k]);
        let q = std::array::from_fn(|i| a[i] + (b[i] - a[i]) * f);
        let v = std::array::from_fn(|i| (b[i] - a[i]) / len * rate);
        let acc = std::array::from_fn(|i| (b[i] - a[i]) / len * rate_dot);
        (q, v, acc)
    }

    /// The goal.
    pub fn goal(&self) -> [f64; 6] {
        self.points[self.points.len() - 1]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::ArmConfig;

    #[test]
    fn a_long_move_cruises_and_a_short_one_is_triangular() {
        let t = Trapezoid::new(2.0, 1.0, 4.0, 0.0);
        assert!((t.duration() - 2.25).abs() < 1e-12);
        assert_eq!(t.at(1.0), (0.875, 1.0, 0.0));
        assert!((t.at(t.duration()).0 - 2.0).abs() < 1e-12);
        let short = Trapezoid::new(0.25, 1.0, 4.0, 0.0);
        assert!((short.duration() - 0.5).abs() < 1e-12);
        assert!((short.at(0.25).1 - 1.0).abs() < 1e-12, "peak at half time");
    }

    #[test]
    fn a_least_duration_slows_the_profile_to_it() {
        let t = Trapezoid::new(0.1, 1.0, 4.0, 2.0);
        assert!((t.duration() - 2.0).abs() < 1e-9, "{}", t.duration());
        assert!(t.speed < 0.06);
    }

    /// Largest speed and acceleration of each joint along `path`, sampled.
    fn peaks(path: &TimedPath) -> ([f64; 6], [f64; 6]) {
        let dt = 1e-3;
        let (mut v_max, mut a_max, mut last) = ([0.0f64; 6], [0.0f64; 6], [0.0; 6]);
        for k in 0..=(path.duration() / dt) as usize + 1 {
            let (_, v, _) = path.at(k as f64 * dt);
            for i in 0..6 {
                v_max[i] = v_max[i].max(v[i].abs());
                a_max[i] = a_max[i].max((v[i] - last[i]).abs() / dt);
            }
            last = v;
        }
        (v_max, a_max)
    }

    #[test]
    fn a_timed_path_keeps_every_joint_within_its_limits() {
        let design = ArmDesign::new(ArmConfig::default());
        let limits = design.config;
        // One segment: speed and acceleration both bounded, one joint at a limit.
        let long = TimedPath::new(
            &design,
            vec![[0.0; 6], [1.5, 0.4, -0.2, 0.0, 0.5, 0.0]],
            0.0,
            1.0,
        );
        let (v, a) = peaks(&long);
        for i in 0..6 {
            assert!(
                v[i] <= limits.max_speed_rad_s[i] + 1e-9,
                "joint {i}: {} rad/s",
                v[i]
            );
            assert!(
                a[i] <= limits.max_accel_rad_s2[i] * 1.001,
                "joint {i}: {} rad/s^2",
                a[i]
            );
        }
        assert!(
            (v[0] - limits.max_speed_rad_s[0]).abs() < 1e-6,
            "the yaw cruises at its limit"
        );
        // Several segments: speeds bounded, the goal reached at the end.
        let points = vec![
            [0.0; 6],
            [0.3, 0.1, -0.2, 0.0, 0.5, 0.0],
            [0.6, 0.15, -0.3, 0.2, 0.7, -0.4],
        ];
        let path = TimedPath::new(&design, points, 0.0, 1.0);
        let (v, _) = peaks(&path);
        for (v, limit) in v.iter().zip(limits.max_speed_rad_s) {
            assert!(*v <= limit + 1e-9);
        }
        assert_eq!(path.at(path.duration()).0, path.goal());
    }
}
