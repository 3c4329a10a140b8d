//! The viewsphere (docs/method.md section 3): camera positions on a sphere around
//! the object, eight compass moves along great circles, no camera roll.

use crate::rng::Rng;
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use vantage_schemas::Direction;

/// Viewsphere settings; defaults are docs/method.md's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ViewsphereConfig {
    /// Sphere radius, metres (default 0.40).
    pub radius_m: f64,
    /// Great-circle arc of one move, degrees (default 20).
    pub step_deg: f64,
    /// Smallest polar angle of the workspace, degrees from world +z (default 5).
    pub phi_min_deg: f64,
    /// Largest polar angle of the workspace, degrees from world +z (default 80).
    pub phi_max_deg: f64,
    /// Lower end of the initial polar-angle range, degrees (default 20): the
    /// initial phi is uniform between it and `initial_phi_max_deg`.
    pub initial_phi_min_deg: f64,
    /// Upper end of the initial polar-angle range, degrees (default 70).
    pub initial_phi_max_deg: f64,
}

impl Default for ViewsphereConfig {
    fn default() -> Self {
        Self {
            radius_m: 0.40,
            step_deg: 20.0,
            phi_min_deg: 5.0,
            phi_max_deg: 80.0,
            initial_phi_min_deg: 20.0,
            initial_phi_max_deg: 70.0,
        }
    }
}

/// A point on the viewsphere: polar angle from world +z and azimuth.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct View {
    /// Azimuth about world +z, from +x toward +y, radians in (-pi, pi].
    pub theta_rad: f64,
    /// Polar angle from world +z, radians in [0, pi].
    pub phi_rad: f64,
}

impl View {
    /// Unit vector from the sphere's centre toward the view.
    pub fn unit(&self) -> Vector3<f64> {
        let (st, ct) = self.theta_rad.sin_cos();
        let (sp, cp) = self.phi_rad.sin_cos();
        Vector3::new(sp * ct, sp * st, cp)
    }

    /// The view in the direction of the unit vector `u` from the centre.
    pub fn from_unit(u: &Vector3<f64>) -> View {
        View {
            theta_rad: u.y.atan2(u.x),
            phi_rad: u.z.clamp(-1.0, 1.0).acos(),
        }
    }
}

/// What a move did: made as asked, or replaced.
#[derive(Debug, Clone, PartialEq)]
pub enum MoveOutcome {
    /// Made as asked.
    Moved {
        /// The direction asked for, and made.
        direction: Direction,
        /// The view reached.
        view: View,
    },
    /// The asked direction left the workspace; `direction` is the random
    /// replacement that was made instead.
    Replaced {
        /// The direction asked for, which left the workspace or could not be reached.
        refused: Direction,
        /// The direction made instead.
        direction: Direction,
        /// The view reached.
        view: View,
    },
}

impl MoveOutcome {
    /// The view reached.
    pub fn view(&self) -> View {
        match self {
            MoveOutcome::Moved { view, .. } | MoveOutcome::Replaced { view, .. } => *view,
        }
    }

    /// The direction made: the asked one, or its replacement.
    pub fn direction(&self) -> Direction {
        match self {
            MoveOutcome::Moved { direction, .. } | MoveOutcome::Replaced { direction, .. } => {
                *direction
            }
        }
    }
}

/// The viewsphere around a centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Viewsphere {
    /// Centre of the sphere, world frame, metres: the camera always looks at it.
    pub centre: Point3<f64>,
    /// Radius, step and workspace.
    pub config: ViewsphereConfig,
}

impl Viewsphere {
    /// The viewsphere of `config` around `centre`.
    pub fn new(centre: Point3<f64>, config: ViewsphereConfig) -> Self {
        Self { centre, config }
    }

    /// The camera position for `view`, world frame, metres.
    pub fn position(&self, view: &View) -> Point3<f64> {
        self.centre + view.unit() * self.config.radius_m
    }

    /// Camera frame into world: optical convention (x right, y down, z
    /// forward), looking at the centre, image "up" the projection of world +z.
    pub fn camera_pose(&self, view: &View) -> Isometry3<f64> {
        let eye = self.position(view);
        let forward = (self.centre - eye).normalize();
        let right = forward.cross(&Vector3::z()).normalize();
        let down = forward.cross(&right);
        let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[right, down, forward]));
        Isometry3::from_parts(
            eye.coords.into(),
            UnitQuaternion::from_rotation_matrix(&rot),
        )
    }

    /// Camera poses along the great-circle arc from the direction `from`
    /// (a unit vector from the centre; for the camera's own position, see
    /// `View::from_unit`) to `to`, each looking at the centre, at most
    /// `max_step_deg` apart in position and in orientation (near the pole
    /// the camera's roll turns faster than it moves); the last is `to`'s
    /// pose, the start is left out.
    pub fn arc(&self, from: &Vector3<f64>, to: &View, max_step_deg: f64) -> Vec<Isometry3<f64>> {
        let (a, b) = (from.normalize(), to.unit());
        let angle = a.angle(&b);
        let turn = self
            .camera_pose(&View::from_unit(&a))
            .rotation
            .angle_to(&self.camera_pose(to).rotation);
        let widest = angle.max(turn).to_degrees();
        let n = ((widest / max_step_deg.max(1e-3)).ceil() as usize).max(1);
        (1..=n)
            .map(|k| {
                let s = k as f64 / n as f64;
                // (Opposite directions have no one arc: go straight there.)
                let u = if !(1e-9..=std::f64::consts::PI - 1e-6).contains(&angle) {
                    b
                } else {
                    // Slerp of the two directions: the arc stays on the sphere.
                    (a * ((1.0 - s) * angle).sin() + b * (s * angle).sin()) / angle.sin()
                };
                let view = if k == n { *to } else { View::from_unit(&u) };
                self.camera_pose(&view)
            })
            .collect()
    }

    /// The unit direction from the centre to `point` (a camera position).
    pub fn direction_to(&self, point: &Point3<f64>) -> Vector3<f64> {
        (point - self.centre).normalize()
    }

    /// Unit tangent at `view` for a compass direction: north toward the pole
    /// (image up), east to camera-right, diagonals halfway.
    pub fn tangent(&self, view: &View, direction: Direction) -> Vector3<f64> {
        let pose = self.camera_pose(view);
        let right = pose.rotation * Vector3::x();
        let up = -(pose.rotation * Vector3::y());
        let (n, e) = match direction {
            Direction::N => (1.0, 0.0),
            Direction::NE => (1.0, 1.0),
            Direction::E => (0.0, 1.0),
            Direction::SE => (-1.0, 1.0),
            Direction::S => (-1.0, 0.0),
            Direction::SW => (-1.0, -1.0),
            Direction::W => (0.0, -1.0),
            Direction::NW => (1.0, -1.0),
        };
        (up * n + right * e).normalize()
    }

    /// Where one step in `direction` leads: a great-circle arc of `step_deg`.
    pub fn step(&self, view: &View, direction: Direction) -> View {
        let u = view.unit();
        let t = self.tangent(view, direction);
        let a = self.config.step_deg.to_radians();
        View::from_unit(&(u * a.cos() + t * a.sin()))
    }

    /// Whether `view`'s polar angle lies in [phi_min_deg, phi_max_deg]; reach is not checked here.
    pub fn in_workspace(&self, view: &View) -> bool {
        let phi = view.phi_rad.to_degrees();
        phi >= self.config.phi_min_deg - 1e-9 && phi <= self.config.phi_max_deg + 1e-9
    }

    /// Moves one step, or, when that leaves the workspace or `reachable`
    /// refuses it, one step in a random other direction among the valid ones
    /// (docs/method.md section 3). `None` when no direction is valid.
    pub fn move_or_replace(
        &self,
        view: &View,
        direction: Direction,
        rng: &mut Rng,
        mut reachable: impl FnMut(&View) -> bool,
    ) -> Option<MoveOutcome> {
        let asked = self.step(view, direction);
        if self.in_workspace(&asked) && reachable(&asked) {
            return Some(MoveOutcome::Moved {
                direction,
                view: asked,
            });
        }
        let valid: Vec<(Direction, View)> = Direction::ALL
            .iter()
            .filter(|&&d| d != direction)
            .map(|&d| (d, self.step(view, d)))
            .filter(|(_, v)| self.in_workspace(v) && reachable(v))
            .collect();
        if valid.is_empty() {
            return None;
        }
        let (d, v) = valid[rng.below(valid.len())];
        Some(MoveOutcome::Replaced {
            refused: direction,
            direction: d,
            view: v,
        })
    }

    /// The initial view: uniform azimuth, polar angle uniform in the initial range.
    pub fn initial_view(&self, rng: &mut Rng) -> View {
        View {
            theta_rad: rng.range(-std::f64::consts::PI, std::f64::consts::PI),
            phi_rad: rng
                .range(
                    self.config.initial_phi_min_deg,
                    self.config.initial_phi_max_deg,
                )
                .to_radians(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sphere() -> Viewsphere {
        Viewsphere::new(Point3::new(0.1, -0.05, 0.04), ViewsphereConfig::default())
    }

    fn angle(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
        a.dot(b).clamp(-1.0, 1.0).acos().to_degrees()
    }

    #[test]
    fn every_step_is_exactly_twenty_degrees_on_the_sphere() {
        let s = sphere();
        let mut rng = Rng::new(11);
        for _ in 0..200 {
            let v = View {
                theta_rad: rng.range(-3.1, 3.1),
                phi_rad: rng.range(10.0, 75.0).to_radians(),
            };
            for d in Direction::ALL {
                let w = s.step(&v, d);
                assert!((angle(&v.unit(), &w.unit()) - 20.0).abs() < 1e-9);
                assert!(((s.position(&w) - s.centre).norm() - 0.40).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn north_decreases_phi_and_east_moves_to_camera_right() {
        let s = sphere();
        let v = View {
            theta_rad: 0.7,
            phi_rad: 50f64.to_radians(),
        };
        let n = s.step(&v, Direction::N);
        assert!(((v.phi_rad - n.phi_rad).to_degrees() - 20.0).abs() < 1e-9);
        assert!(
            (n.theta_rad - v.theta_rad).abs() < 1e-12,
            "north keeps the azimuth"
        );
        assert!(s.step(&v, Direction::S).phi_rad > v.phi_rad);
        let pose = s.camera_pose(&v);
        let right = pose.rotation * Vector3::x();
        let moved = s.position(&s.step(&v, Direction::E)) - s.position(&v);
        assert!(moved.dot(&right) > 0.9 * moved.norm());
        // No roll: the camera's x axis stays horizontal; it looks at the centre.
        assert!(right.z.abs() < 1e-12);
        let forward = pose.rotation * Vector3::z();
        assert!(angle(&forward, &(s.centre - s.position(&v)).normalize()) < 1e-9);
        // Image up has a positive world-z component.
        assert!((-(pose.rotation * Vector3::y())).z > 0.0);
    }

    #[test]
    fn a_move_out_of_the_workspace_is_refused_and_replaced() {
        let s = sphere();
        let v = View {
            theta_rad: 0.3,
            phi_rad: 70f64.to_radians(),
        };
        let mut rng = Rng::new(5);
        // S would go to phi = 90 > 80: refused, replaced by a valid other direction.
        for _ in 0..20 {
            match s
                .move_or_replace(&v, Direction::S, &mut rng, |_| true)
                .unwrap()
            {
                MoveOutcome::Replaced {
                    refused,
                    direction,
                    view,
                } => {
                    assert_eq!(refused, Direction::S);
                    assert_ne!(direction, Direction::S);
                    assert!(s.in_workspace(&view));
                }
                other => panic!("expected a replacement, got {other:?}"),
            }
        }
        // N is fine.
        assert!(matches!(
            s.move_or_replace(&v, Direction::N, &mut rng, |_| true),
            Some(MoveOutcome::Moved {
                direction: Direction::N,
                ..
            })
        ));
        // An unreachable target counts as refused too.
        let out = s
            .move_or_replace(&v, Direction::N, &mut rng, |w| w.phi_rad > v.phi_rad - 0.1)
            .unwrap();
        assert!(matches!(
            out,
            MoveOutcome::Replaced {
                refused: Direction::N,
                ..
            }
        ));
        // Nothing valid: None.
        assert!(s
            .move_or_replace(&v, Direction::N, &mut rng, |_| false)
            .is_none());
    }

    #[test]
    fn initial_views_lie_in_their_band() {
        let s = sphere();
        let mut rng = Rng::new(9);
        for _ in 0..500 {
            let v = s.initial_view(&mut rng);
            let phi = v.phi_rad.to_degrees();
            assert!((20.0..=70.0).contains(&phi));
        }
    }
}
