//! The ways of choosing the next move (docs/method.md section 9): the learned
//! policy, random, the fixed heuristic and information gain. The oracle is a
//! search over moves, not a per-step choice: `crate::run_oracle`.

use crate::ExperimentError;
use crate::{EpisodeConfig, Explorer, Look, Trial};
use std::sync::Arc;
pub use vantage_episode::baselines::{heuristic_direction, random_direction, HEURISTIC};
use vantage_episode::state::next_views;
use vantage_episode::Policy;
use vantage_perception::gain::revealed;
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
/// unexplored points ([`vantage_perception::gain::revealed`]: the unexplored
/// cloud projected into the view behind a depth buffer of the measured
/// object points), on the encoder's 80 x 60 counting image.
pub struct InfoGainMethod;

impl Method for InfoGainMethod {
    fn name(&self) -> &str {
        "infogain"
    }
    fn choose(&mut self, obs: &Observation) -> Direction {
        let ex = obs.explorer;
        let voxel = obs.config.fusion.voxel_size_m;
        // Only views the camera can take (reach is checked when moving).
        let next = next_views(&ex.sphere, &ex.view, &obs.config.camera);
        let mut best: Option<(usize, Direction)> = None;
        for (d, pose) in Direction::ALL.into_iter().zip(&next.world_to_camera) {
            let Some(pose) = pose else { continue };
            let fused = &obs.look.fused;
            let n = revealed(&fused.object, &fused.unexplored, pose, &next.camera, voxel);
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
        for (k, n) in names.iter().enumerate() {
            if !METHODS.contains(&n.as_str()) {
                return Err(ExperimentError::UnknownMethod {
                    name: n.clone(),
                    known: METHODS.join(", "),
                });
            }
            if names[..k].contains(n) {
                return Err(ExperimentError::RepeatedMethod { name: n.clone() });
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
            "infogain" => Some(Box::new(InfoGainMethod)),
            "policy" => self
                .policy
                .clone()
                .map(|p| Box::new(PolicyMethod(p)) as Box<dyn Method>),
            _ => None,
        }
    }
}
