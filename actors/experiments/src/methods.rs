//! The ways of choosing the next move (docs/method.md section 9): the learned
//! policy, random, the fixed heuristic and information gain. The oracle is a
//! search over moves, not a per-step choice: `crate::run_oracle`.

use crate::ExperimentError;
use crate::{EpisodeConfig, Explorer, Look, Trial};
use nalgebra::Point3;
use std::sync::Arc;
pub use vantage_episode::baselines::{heuristic_direction, random_direction, HEURISTIC};
use vantage_episode::Policy;
use vantage_schemas::Direction;

/// What a method sees when it chooses a move.
pub struct Observation<'a> {
    /// The 52-number HAF state.
    pub state: &'a [f32],
    /// Moves made so far in this episode.
    pub step: usize,
    /// The exploration: viewsphere, initial and current view, moves made.
    pub explorer: &'a Explorer,
    /// What the current view gave: the fused data and the planner's answer.
    pub look: &'a Look,
    /// The trial: object, seed, rendered scene and physics world.
    pub trial: &'a Trial,
    /// The episode settings.
    pub config: &'a EpisodeConfig,
}

/// A way of choosing the next direction.
pub trait Method {
    /// The method's name in records and reports (`random`, `heuristic`, `policy`, `infogain`).
    fn name(&self) -> &str;
    /// The direction to ask for next; the episode loop replaces a refused one.
    fn choose(&mut self, obs: &Observation) -> Direction;
}

/// Uniform among the eight directions.
pub struct RandomMethod;

impl Method for RandomMethod {
    fn name(&self) -> &str {
        "random"
    }
    fn choose(&mut self, obs: &Observation) -> Direction {
        random_direction(obs.trial.seed, obs.step)
    }
}

/// The fixed sequence W, N, N, E, E (docs/method.md section 9).
pub struct HeuristicMethod;

impl Method for HeuristicMethod {
    fn name(&self) -> &str {
        "heuristic"
    }
    fn choose(&mut self, obs: &Observation) -> Direction {
        heuristic_direction(obs.step)
    }
}

/// The learned policy: the state through the fitted model.
pub struct PolicyMethod(pub Arc<Policy>);

impl Method for PolicyMethod {
    fn name(&self) -> &str {
        "policy"
    }
    fn choose(&mut self, obs: &Observation) -> Direction {
        self.0.predict(obs.state)
    }
}

/// Information gain: the direction whose next view would reveal the most
/// unexplored points. Each candidate view is simulated by projecting the
/// unexplored cloud into it, behind a depth buffer of the measured object
/// points (what is known to be solid hides what lies behind it).
pub struct InfoGainMethod {
    /// Columns of the simulated views, pixels (default 80; a coarse image is enough to count).
    pub width: usize,
    /// Rows of the simulated views, pixels (default 60).
    pub height: usize,
}

impl Default for InfoGainMethod {
    fn default() -> Self {
        Self {
            width: 80,
            height: 60,
        }
    }
}

impl InfoGainMethod {
    /// How many unexplored points a camera at `pose` (camera into world) would reveal.
    pub fn revealed(
        &self,
        obs: &Observation,
        pose: &nalgebra::Isometry3<f64>,
        voxel: f32,
    ) -> usize {
        let cam = pose.cast::<f32>().inverse();
        let c = obs.config.camera;
        let (w, h) = (self.width, self.height);
        let fx = w as f32 / 2.0 / (c.hfov_deg.to_radians() / 2.0).tan();
        let fy = h as f32 / 2.0 / (c.vfov_deg.to_radians() / 2.0).tan();
        let project = |p: &Point3<f32>| -> Option<(usize, f32)> {
            let q = cam * p;
            if q.z < c.min_range_m || q.z > c.max_range_m {
                return None;
            }
            let u = (q.x / q.z * fx + w as f32 / 2.0).floor();
            let v = (q.y / q.z * fy + h as f32 / 2.0).floor();
            if u < 0.0 || v < 0.0 || u >= w as f32 || v >= h as f32 {
                return None;
            }
            Some((v as usize * w + u as usize, q.z))
        };
        let mut zbuf = vec![f32::INFINITY; w * h];
        for p in &obs.look.fused.object {
            if let Some((k, z)) = project(p) {
                zbuf[k] = zbuf[k].min(z);
            }
        }
        obs.look
            .fused
            .unexplored
            .iter()
            .filter_map(project)
            .filter(|&(k, z)| z <= zbuf[k] + voxel)
            .count()
    }
}

impl Method for InfoGainMethod {
    fn name(&self) -> &str {
        "infogain"
    }
    fn choose(&mut self, obs: &Observation) -> Direction {
        let ex = obs.explorer;
        let voxel = obs.config.fusion.voxel_size_m;
        let mut best: Option<(usize, Direction)> = None;
        for d in Direction::ALL {
            let to = ex.sphere.step(&ex.view, d);
            // Only views the camera can take (reach is checked when moving).
            if !ex.sphere.in_workspace(&to) {
                continue;
            }
            let n = self.revealed(obs, &ex.sphere.camera_pose(&to), voxel);
            if best.is_none_or(|(m, _)| n > m) {
                best = Some((n, d));
            }
        }
        best.map(|(_, d)| d)
            .unwrap_or_else(|| random_direction(obs.trial.seed, obs.step))
    }
}

/// The methods of an evaluation, by name, with the policy loaded once.
#[derive(Clone)]
pub struct MethodSet {
    /// Method names, in the order each trial runs them.
    pub names: Vec<String>,
    policy: Option<Arc<Policy>>,
    /// The oracle's search depth.
    pub oracle_depth: usize,
}

/// Every method name [`MethodSet::new`] accepts.
pub const METHODS: [&str; 5] = ["policy", "random", "heuristic", "infogain", "oracle"];

impl MethodSet {
    /// Checks the names; method "policy" uses `policy`, a loaded policy
    /// with the file it came from, or else the shipped one.
    pub fn new(
        names: &[String],
        policy: Option<(Policy, String)>,
        oracle_depth: usize,
        haf: &vantage_perception::HafConfig,
    ) -> Result<MethodSet, ExperimentError> {
        for n in names {
            if !METHODS.contains(&n.as_str()) {
                return Err(ExperimentError::UnknownMethod {
                    name: n.clone(),
                    known: METHODS.join(", "),
                });
            }
        }
        let policy = if names.iter().any(|n| n == "policy") {
            // Without a file, the policy that ships inside the binary.
            let (loaded, origin) = match policy {
                Some(given) => given,
                None => (Policy::shipped()?, "(shipped)".to_string()),
            };
            loaded.check_encoder(haf, &origin)?;
            Some(Arc::new(loaded))
        } else {
            None
        };
        // A method named twice runs once: its episodes would count twice.
        let mut unique: Vec<String> = Vec::new();
        for n in names {
            if !unique.contains(n) {
                unique.push(n.clone());
            }
        }
        Ok(MethodSet {
            names: unique,
            policy,
            oracle_depth,
        })
    }

    /// A fresh stepwise method (None for the oracle, which searches instead).
    pub fn make(&self, name: &str) -> Option<Box<dyn Method>> {
        match name {
            "random" => Some(Box::new(RandomMethod)),
            "heuristic" => Some(Box::new(HeuristicMethod)),
            "infogain" => Some(Box::new(InfoGainMethod::default())),
            "policy" => self
                .policy
                .clone()
                .map(|p| Box::new(PolicyMethod(p)) as Box<dyn Method>),
            _ => None,
        }
    }
}
