//! Time-parameterised joint paths: the fastest speed profile along a
//! piecewise-linear joint path within every joint's speed and acceleration
//! limits.
//!
//! The path is measured in "seconds at full speed": a segment's length is
//! the time its slowest joint needs at its speed limit. Moving along that
//! measure at rate at most 1 keeps every joint within its speed limit. On
//! each segment the rate's acceleration is bounded so that every joint's
//! stays within its own limit there; the profile is the time-optimal one
//! under those bounds (a forward pass accelerating as fast as each segment
//! allows, a backward pass braking as late as each allows, the lower of the
//! two). A path's segments differ: where the shoulder moves most, its low
//! limit bounds the rate; where only the wrist turns, it does not, so one
//! bound for the whole path (the tightest) would slow all of it. The
//! waypoints of a planned path are dense (a few degrees apart), so the
//! turns between segments ask little more.

use crate::arm::ArmDesign;

/// A stretch of the profile at constant acceleration of the coordinate.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Phase {
    /// When it starts, seconds from the profile's start.
    t0: f64,
    /// The coordinate where it starts.
    s0: f64,
    /// The rate where it starts.
    v0: f64,
    /// The rate's acceleration throughout.
    accel: f64,
}

/// The fastest profile of a path coordinate over segments of given
/// lengths, each with its own bound on the rate's acceleration, the rate
/// at most a cap; it starts and ends at rest.
#[derive(Debug, Clone, PartialEq)]
pub struct RateProfile {
    phases: Vec<Phase>,
    length: f64,
    duration: f64,
}

impl RateProfile {
    /// The fastest profile over `segments` (length, acceleration bound)
    /// with the rate at most `cap`, slowed (a lower cap) so that it takes
    /// at least `min_duration_s`.
    pub fn new(segments: &[(f64, f64)], cap: f64, min_duration_s: f64) -> Self {
        let segments: Vec<(f64, f64)> = segments
            .iter()
            .filter(|(len, accel)| *len > 0.0 && *accel > 0.0)
            .copied()
            .collect();
        let fastest = Self::capped(&segments, cap);
        if fastest.duration >= min_duration_s || segments.is_empty() {
            return fastest;
        }
        // The duration falls as the cap rises: bisect for the cap that
        // takes `min_duration_s` (to far below a physics step).
        let (mut lo, mut hi) = (0.0, cap);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if Self::capped(&segments, mid).duration > min_duration_s {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Self::capped(&segments, lo.max(1e-12))
    }

    /// The fastest profile with the rate at most `cap`.
    fn capped(segments: &[(f64, f64)], cap: f64) -> Self {
        let n = segments.len();
        let top = cap * cap;
        // Squared rate at each boundary: the least of how fast it can be
        // from the start and how fast it can be and still stop at the end.
        let mut limit = vec![top; n + 1];
        limit[0] = 0.0;
        for (k, (len, accel)) in segments.iter().enumerate() {
            limit[k + 1] = limit[k + 1].min(limit[k] + 2.0 * accel * len);
        }
        limit[n] = 0.0;
        for (k, (len, accel)) in segments.iter().enumerate().rev() {
            limit[k] = limit[k].min(limit[k + 1] + 2.0 * accel * len);
        }
        let mut phases = Vec::with_capacity(3 * n);
        let (mut t, mut s) = (0.0, 0.0);
        for (k, &(len, accel)) in segments.iter().enumerate() {
            let (in_sq, out_sq) = (limit[k], limit[k + 1]);
            let peak_sq = top.min(0.5 * (in_sq + out_sq) + accel * len);
            let (v_in, v_peak, v_out) = (in_sq.sqrt(), peak_sq.sqrt(), out_sq.sqrt());
            let speeding = (peak_sq - in_sq) / (2.0 * accel);
            let braking = (peak_sq - out_sq) / (2.0 * accel);
            let cruise = (len - speeding - braking).max(0.0);
            for (dur, v0, a, ds) in [
                ((v_peak - v_in) / accel, v_in, accel, speeding),
                (cruise / v_peak.max(1e-12), v_peak, 0.0, cruise),
                ((v_peak - v_out) / accel, v_peak, -accel, braking),
            ] {
                if dur > 0.0 {
                    phases.push(Phase {
                        t0: t,
                        s0: s,
                        v0,
                        accel: a,
                    });
                    t += dur;
                    s += ds;
                }
            }
        }
        RateProfile {
            phases,
            length: segments.iter().map(|(len, _)| len).sum(),
            duration: t,
        }
    }

    /// Seconds from start to stop.
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// The coordinate, its rate and its acceleration at time `t` (clamped
    /// to the profile).
    pub fn at(&self, t: f64) -> (f64, f64, f64) {
        if t >= self.duration || self.phases.is_empty() {
            return (self.length, 0.0, 0.0);
        }
        let t = t.max(0.0);
        let k = self.phases.partition_point(|p| p.t0 <= t).max(1) - 1;
        let p = self.phases[k];
        let tau = t - p.t0;
        let s = p.s0 + p.v0 * tau + 0.5 * p.accel * tau * tau;
        let rate = (p.v0 + p.accel * tau).max(0.0);
        (s.min(self.length), rate, p.accel)
    }
}

/// A joint path with its profile.
#[derive(Debug, Clone)]
pub struct TimedPath {
    points: Vec<[f64; 6]>,
    /// Cumulative length at each point, seconds at full speed.
    along: Vec<f64>,
    /// The profile of the coordinate along the path.
    profile: RateProfile,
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
        let accel = &design.config.max_accel_rad_s2;
        let scale = accel_scale.clamp(1e-3, 1.0);
        let mut along = vec![0.0];
        let mut segments = Vec::with_capacity(points.len());
        for w in points.windows(2) {
            let len = crate::ik::joint_time_s(design, &w[0], &w[1]);
            // On this segment joint i moves |dq_i| / len per unit of the
            // coordinate, so its acceleration is that times the rate's.
            let bound = (0..6)
                .map(|i| (w[1][i] - w[0][i]).abs() / len.max(1e-300))
                .zip(accel)
                .filter(|(per, _)| *per > 1e-12)
                .map(|(per, a)| a / per)
                .fold(f64::INFINITY, f64::min);
            if len > 1e-12 && bound.is_finite() {
                segments.push((len, bound * scale));
            } else {
                segments.push((0.0, 0.0));
            }
            along.push(along.last().copied().unwrap_or(0.0) + len.max(0.0));
        }
        TimedPath {
            profile: RateProfile::new(&segments, 1.0, min_duration_s),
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
        let t = RateProfile::new(&[(2.0, 4.0)], 1.0, 0.0);
        assert!((t.duration() - 2.25).abs() < 1e-12);
        assert_eq!(t.at(1.0), (0.875, 1.0, 0.0));
        assert!((t.at(t.duration()).0 - 2.0).abs() < 1e-12);
        let short = RateProfile::new(&[(0.25, 4.0)], 1.0, 0.0);
        assert!((short.duration() - 0.5).abs() < 1e-12);
        assert!((short.at(0.25).1 - 1.0).abs() < 1e-12, "peak at half time");
    }

    #[test]
    fn a_least_duration_slows_the_profile_to_it() {
        let t = RateProfile::new(&[(0.04, 4.0), (0.06, 8.0)], 1.0, 2.0);
        assert!((t.duration() - 2.0).abs() < 1e-9, "{}", t.duration());
        assert!(t.at(1.0).1 < 0.06);
        assert!((t.at(2.0).0 - 0.1).abs() < 1e-12);
    }

    #[test]
    fn each_segment_accelerates_as_fast_as_its_own_bound_allows() {
        // A slow-to-accelerate first segment, then a long quick one: one
        // bound for both (the lower) would take longer, and the profile
        // must still brake within the first's bound where it starts there.
        let both = RateProfile::new(&[(0.05, 2.0), (1.0, 20.0)], 1.0, 0.0);
        let one = RateProfile::new(&[(0.05, 2.0), (1.0, 2.0)], 1.0, 0.0);
        assert!(both.duration() < one.duration() - 0.25, "{both:?}");
        let (mut last_rate, dt) = (0.0, 1e-4);
        for k in 1..=(both.duration() / dt) as usize {
            let (s, rate, accel) = both.at(k as f64 * dt);
            let bound = if s < 0.05 { 2.0 } else { 20.0 };
            assert!(accel.abs() <= bound + 1e-9 && rate <= 1.0 + 1e-12);
            // Within the first segment the rate changes at most as its bound allows.
            if s < 0.049 {
                assert!((rate - last_rate).abs() <= 2.0 * dt + 1e-9);
            }
            last_rate = rate;
        }
        let (s, rate, _) = both.at(both.duration());
        assert_eq!((s, rate), (1.05, 0.0));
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
        // Within each segment (the corners between them are a few degrees
        // on a planned path) every joint's acceleration is within its limit.
        for k in 0..=1000 {
            let (_, _, a) = path.at(path.duration() * k as f64 / 1000.0);
            for (i, (a, limit)) in a.iter().zip(limits.max_accel_rad_s2).enumerate() {
                assert!(a.abs() <= limit * (1.0 + 1e-9), "joint {i}");
            }
        }
        assert_eq!(path.at(path.duration()).0, path.goal());
    }
}
