//! The in-process exploration loop: the episode loop (docs/method.md)
//! calling the actor cores directly (no IPC), deterministic for a seed, and
//! on it the experiments: the automated labelling (`gen-data`), fitting the
//! policy (`train`), the baselines and the evaluation protocol (`eval`). The
//! supervisor runs the same episodes across processes, by the same rules
//! (`vantage-episode`).
//!
//! Camera moves are kinematic: the camera is placed at the viewsphere pose
//! (after the arm's inverse kinematics has confirmed it is reachable), so an
//! episode costs renders and perception, not seconds of simulated motion.
#![warn(missing_docs)]

pub mod dataset;
mod error;
pub mod eval;
pub mod execution;
pub mod generate;
pub mod labelling;
pub mod learn;
pub mod merge;
pub mod methods;
pub mod mirror;
pub mod report;
pub mod shard;
pub mod trees;

pub use error::{DatasetError, ExperimentError};
pub use eval::{
    evaluate, summarize, EvalOptions, Evaluation, Observers, Replacement, Summary, MAX_REDRAWS,
};
pub use methods::{Method, MethodSet, Observation};
pub use report::{EvalReport, EvalSetup, MethodReport};

use serde::{Deserialize, Serialize};
use vantage_episode::execution::explore_on;
use vantage_episode::state::next_views;
pub use vantage_episode::EpisodeConfig;
use vantage_episode::{
    depth_view, end_after, initial_sphere, scene_at, settle_trial, EpisodeEnd, Stream,
};
use vantage_perception::grasp::PlannedGrasp;
use vantage_perception::{encode, synthesize, Fusion, FusionOutput, Grasp, GraspError};
use vantage_physics::World;
use vantage_scene::camera::{Renderer, Scene};
use vantage_scene::objects::ObjectModel;
use vantage_scene::rng::Rng;
use vantage_scene::viewsphere::{MoveOutcome, View, Viewsphere};
use vantage_schemas::Direction;

/// A scene ready for episodes: the object settled on the table, and a
/// renderer for it.
pub struct Trial {
    /// The object of the trial.
    pub object: ObjectModel,
    /// The trial's seed: the object's pose, the initial view and every other draw derive from it.
    pub seed: u64,
    /// Name of the rest the object settled in (`standing`, `lying`, ...).
    pub rest: String,
    scene: Scene,
    /// The physics world with the object settled, for reach checks and grasp execution.
    pub world: World,
    renderer: Renderer,
}

impl Trial {
    /// Samples the object's pose from `seed` and settles it with physics.
    pub fn new(
        object: &ObjectModel,
        seed: u64,
        config: &EpisodeConfig,
    ) -> Result<Trial, ExperimentError> {
        let settled = settle_trial(object, seed, config)?;
        Ok(Trial {
            object: object.clone(),
            seed,
            rest: settled.rest,
            scene: scene_at(object, &settled.pose)?,
            world: settled.world,
            renderer: Renderer::new(config.camera)?,
        })
    }

    /// Renders the explorer's current view, fuses it and synthesises a grasp.
    pub fn look(
        &mut self,
        ex: &mut Explorer,
        config: &EpisodeConfig,
    ) -> Result<Look, ExperimentError> {
        let pose = ex.sphere.camera_pose(&ex.view);
        let mut noise = Stream::Noise {
            frame: ex.fusion_frames,
        }
        .rng(self.seed);
        let frame = self.renderer.render(&mut self.scene, &pose, &mut noise)?;
        let fused = ex.fusion.add(&depth_view(&frame, &self.renderer))?;
        if ex.fusion_frames == 0 {
            // Re-centre the sphere on the first view's object centroid
            // (perception never reads the simulator's ground truth).
            ex.sphere = Viewsphere::new(fused.first_centroid.cast::<f64>(), config.viewsphere);
        }
        ex.fusion_frames += 1;
        let grasp = synthesize(&fused, &config.grasp);
        Ok(Look { fused, grasp })
    }

    /// Re-renders the scene with the object at `pose` (after a failed grasp
    /// moved it): the renderer's copy follows the physics.
    pub fn move_object(&mut self, pose: &nalgebra::Isometry3<f64>) -> Result<(), ExperimentError> {
        self.scene = scene_at(&self.object, pose)?;
        Ok(())
    }

    /// Whether `view` is inside the workspace and the arm reaches it.
    pub fn valid(&self, ex: &Explorer, view: &View, config: &EpisodeConfig) -> bool {
        ex.sphere.in_workspace(view)
            && (!config.check_reach || self.world.reachable(&ex.sphere.camera_pose(view)))
    }

    /// The state one move in direction `d` from `parent` and its view, or
    /// None when that view is not valid (the searches' step: no
    /// replacement, unlike an episode's move).
    pub fn look_from(
        &mut self,
        parent: &Explorer,
        d: Direction,
        config: &EpisodeConfig,
    ) -> Result<Option<(Explorer, Look)>, ExperimentError> {
        let to = parent.sphere.step(&parent.view, d);
        if !self.valid(parent, &to, config) {
            return Ok(None);
        }
        let mut child = parent.clone();
        child.view = to;
        child.moves += 1;
        let look = self.look(&mut child, config)?;
        Ok(Some((child, look)))
    }

    /// One move in `asked`, or a random valid replacement (docs/method.md section 3).
    pub fn move_or_replace(
        &self,
        ex: &mut Explorer,
        asked: Direction,
        rng: &mut Rng,
        config: &EpisodeConfig,
    ) -> Result<MoveOutcome, ExperimentError> {
        let world = &self.world;
        let sphere = ex.sphere;
        let check = config.check_reach;
        let outcome = sphere
            .move_or_replace(&ex.view, asked, rng, |v| {
                !check || world.reachable(&sphere.camera_pose(v))
            })
            .ok_or(ExperimentError::NoMove {
                theta_rad: ex.view.theta_rad,
                phi_rad: ex.view.phi_rad,
            })?;
        ex.view = outcome.view();
        ex.moves += 1;
        Ok(outcome)
    }
}

/// The state of one exploration: where the camera is and what has been
/// fused. Cloning it branches the exploration (labelling and the oracle try
/// every direction from the same state).
#[derive(Debug, Clone)]
pub struct Explorer {
    /// The viewsphere the camera moves on; the first look re-centres it on the first view's
    /// object centroid.
    pub sphere: Viewsphere,
    /// The episode's initial view.
    pub start: View,
    /// The current view.
    pub view: View,
    /// Moves made since the initial view.
    pub moves: usize,
    fusion: Fusion,
    fusion_frames: usize,
}

impl Explorer {
    /// A new exploration: the initial view drawn from `rng`.
    pub fn new(rng: &mut Rng, config: &EpisodeConfig) -> Explorer {
        // The first view is taken toward where objects are placed; `look`
        // re-centres the sphere on the first view's object centroid.
        let sphere = initial_sphere(config);
        let start = sphere.initial_view(rng);
        Explorer {
            sphere,
            start,
            view: start,
            moves: 0,
            fusion: Fusion::new(config.fusion),
            fusion_frames: 0,
        }
    }

    /// Forgets what was fused (the scene changed), keeping the view, the
    /// sphere and the frame count (so noise streams stay distinct).
    pub fn forget(&mut self, config: &EpisodeConfig) {
        self.fusion = Fusion::new(config.fusion);
    }

    /// The state of `fused` seen from the current view (52 numbers, 60 with
    /// the encoder's `gains`).
    pub fn state(&self, fused: &FusionOutput, config: &EpisodeConfig) -> Vec<f32> {
        let angles = |v: &View| [v.theta_rad, v.phi_rad];
        let next = next_views(&self.sphere, &self.view, &config.camera);
        let (view, start) = (angles(&self.view), angles(&self.start));
        encode(fused, view, start, &config.haf, &next)
    }
}

/// What one view gave: the fused data and the grasp planner's answer.
#[derive(Debug, Clone)]
pub struct Look {
    /// The fused data after this view.
    pub fused: FusionOutput,
    /// The planner's grasp, or why there is none.
    pub grasp: Result<Grasp, GraspError>,
}

impl Look {
    /// The best quality: of the grasp found, or the best pair seen.
    pub fn quality(&self) -> f32 {
        match &self.grasp {
            Ok(g) => g.quality_deg,
            Err(e) => e.best_quality(),
        }
    }
    /// Whether the planner found a good grasp: at or above the threshold and collision-free.
    pub fn good(&self) -> bool {
        self.grasp.is_ok()
    }
}

/// One episode's record (a line of episodes.jsonl; read back by `merge`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Episode {
    /// Name of the method that chose the moves: `policy`, `random`, `heuristic`,
    /// `infogain` or `oracle`.
    pub method: String,
    /// The object's name.
    pub object: String,
    /// The trial's seed.
    pub seed: u64,
    /// Name of the rest the object settled in.
    pub rest: String,
    /// The initial view had no good grasp (only hard cases count in the protocol).
    pub hard: bool,
    /// Moves until a good grasp (0 for an easy initial view); None when none came within max_steps.
    pub success_after: Option<usize>,
    /// Best grasp quality after the initial view and after each move.
    pub qualities: Vec<f32>,
    /// Directions asked for, by name (`N` to `NW`), one per move.
    pub asked: Vec<String>,
    /// Directions made, one per move: the asked one, or the random valid one that replaced it.
    pub made: Vec<String>,
    /// Viewsphere position (theta, phi) of the initial view, radians.
    pub initial_view: [f64; 2],
    /// With grasp execution on: whether the good grasp held in physics.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub held: Option<bool>,
    /// With grasp execution on: what happened (lifted and held, slipped, unreachable, ...).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub execution: Option<String>,
    /// With grasp execution on: every grasp tried, in order; after the first,
    /// each is re-planned from the current view.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub attempts: Vec<execution::Attempt>,
    /// With grasp execution on: the moves made when the grasp was executed
    /// (at or after `success_after`: the episode explores on until the
    /// planner expects a grasp to hold, or the step limit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub executed_after: Option<usize>,
    /// The good grasp the episode ended with (pose, contacts, width).
    #[serde(skip)]
    pub grasp: Option<Grasp>,
}

impl Episode {
    fn new(method: &str, trial: &Trial, start: View) -> Episode {
        Episode {
            method: method.to_string(),
            object: trial.object.name.clone(),
            seed: trial.seed,
            rest: trial.rest.to_string(),
            hard: true,
            success_after: None,
            qualities: Vec::new(),
            asked: Vec::new(),
            made: Vec::new(),
            initial_view: [start.theta_rad, start.phi_rad],
            held: None,
            execution: None,
            attempts: Vec::new(),
            executed_after: None,
            grasp: None,
        }
    }
}

/// Where an episode that found a good grasp ended: the exploration and
/// what it had fused, for executing the grasp.
pub struct Ending {
    /// The exploration at its last view.
    pub explorer: Explorer,
    /// The fused data after the last view.
    pub fused: FusionOutput,
    /// The grasps planned on `fused`, when the exploration planned them
    /// already (to judge whether to explore on); None: not yet planned.
    pub plans: Option<Vec<PlannedGrasp>>,
}

/// Runs one episode of `method` on `trial` (docs/method.md section 2).
pub fn run_episode(
    trial: &mut Trial,
    method: &mut dyn Method,
    config: &EpisodeConfig,
) -> Result<Episode, ExperimentError> {
    Ok(explore(trial, method, config)?.0)
}

/// [`run_episode`], and where it ended when it found a good grasp.
pub fn explore(
    trial: &mut Trial,
    method: &mut dyn Method,
    config: &EpisodeConfig,
) -> Result<(Episode, Option<Ending>), ExperimentError> {
    explore_for(trial, method, config, false)
}

/// [`explore`]; with `for_hold`, a hard episode that found a good grasp
/// explores on, the method choosing as before, until the planner expects
/// one of its grasps to hold or moves run out
/// ([`vantage_episode::execution::explore_on`]), and ends at its last good
/// view. The search's verdict (`success_after`) stays the first good view's.
pub fn explore_for(
    trial: &mut Trial,
    method: &mut dyn Method,
    config: &EpisodeConfig,
    for_hold: bool,
) -> Result<(Episode, Option<Ending>), ExperimentError> {
    let mut ex = Explorer::new(&mut Stream::InitialView.rng(trial.seed), config);
    let mut episode = Episode::new(method.name(), trial, ex.start);
    let mut found: Option<EpisodeEnd> = None;
    let mut last_good: Option<(FusionOutput, Option<Vec<PlannedGrasp>>)> = None;
    for step in 0..=config.max_steps {
        let look = trial.look(&mut ex, config)?;
        episode.qualities.push(look.quality());
        let verdict = found.or_else(|| end_after(step, look.good(), config.max_steps));
        if let Some(end) = verdict {
            let mut margin = None;
            if let Ok(g) = &look.grasp {
                episode.grasp = Some(g.clone());
                let plans = for_hold.then(|| execution::plans_on(&look.fused, config));
                // With no plan whose approach is clear, the found grasp's
                // grip: the approach check is strict (an unseen inside
                // blocks it), and a grip that carries the object has held.
                margin = plans.as_ref().map(|p| match p.first() {
                    Some(best) => best.margin() as f64,
                    None => execution::unchecked_margin(g, &look.fused, config),
                });
                last_good = Some((look.fused.clone(), plans));
            }
            if found.is_none() {
                // Good from the first view is an easy case, not counted in the protocol.
                episode.hard = end.hard();
                episode.success_after = end.success_after();
            }
            found = Some(end).filter(|e| e.success_after().is_some());
            let on =
                for_hold && found.is_some_and(|f| explore_on(f, step, config.max_steps, margin));
            if !on {
                if for_hold && episode.hard && found.is_some() {
                    episode.executed_after = Some(step);
                }
                let ending = last_good.map(|(fused, plans)| Ending {
                    explorer: ex,
                    fused,
                    plans,
                });
                return Ok((episode, ending));
            }
        }
        let state = ex.state(&look.fused, config);
        let asked = method.choose(&Observation {
            state: &state,
            step,
            explorer: &ex,
            look: &look,
            trial,
            config,
        });
        let outcome = trial.move_or_replace(
            &mut ex,
            asked,
            &mut Stream::Replace { k: step }.rng(trial.seed),
            config,
        )?;
        episode.asked.push(asked.name().to_string());
        episode.made.push(outcome.direction().name().to_string());
    }
    Ok((episode, None))
}

/// The oracle (docs/method.md section 9): breadth-first search over every
/// sequence of valid moves up to `depth`; the episode succeeds after the
/// fewest moves any sequence needs. The bound on what any policy can reach
/// in 1 to `depth` moves with this grasp planner.
pub fn run_oracle(
    trial: &mut Trial,
    depth: usize,
    config: &EpisodeConfig,
) -> Result<Episode, ExperimentError> {
    Ok(search(trial, depth, config)?.0)
}

/// [`run_oracle`], and where it ended when it found a good grasp.
pub fn search(
    trial: &mut Trial,
    depth: usize,
    config: &EpisodeConfig,
) -> Result<(Episode, Option<Ending>), ExperimentError> {
    let mut ex = Explorer::new(&mut Stream::InitialView.rng(trial.seed), config);
    let mut episode = Episode::new("oracle", trial, ex.start);
    let look = trial.look(&mut ex, config)?;
    episode.qualities.push(look.quality());
    if let Ok(g) = &look.grasp {
        episode.hard = false;
        episode.success_after = Some(0);
        episode.grasp = Some(g.clone());
        let ending = Ending {
            explorer: ex,
            fused: look.fused,
            plans: None,
        };
        return Ok((episode, Some(ending)));
    }
    // Each frontier entry: the state after a sequence, and the sequence.
    let mut frontier: Vec<(Explorer, Vec<Direction>)> = vec![(ex, Vec::new())];
    let mut best_per_level = Vec::new();
    for level in 1..=depth.min(config.max_steps) {
        let mut next = Vec::new();
        let mut best = 0.0f32;
        for (parent, seq) in &frontier {
            for d in Direction::ALL {
                let Some((child, look)) = trial.look_from(parent, d, config)? else {
                    continue;
                };
                best = best.max(look.quality());
                let mut path = seq.clone();
                path.push(d);
                if let Ok(g) = &look.grasp {
                    episode.success_after = Some(level);
                    episode.grasp = Some(g.clone());
                    episode.asked = path.iter().map(|d| d.name().to_string()).collect();
                    episode.made = episode.asked.clone();
                    best_per_level.push(look.quality());
                    episode.qualities.extend(best_per_level);
                    let ending = Ending {
                        explorer: child,
                        fused: look.fused,
                        plans: None,
                    };
                    return Ok((episode, Some(ending)));
                }
                // The last level's states need not be kept.
                if level < depth {
                    next.push((child, path));
                }
            }
        }
        best_per_level.push(best);
        frontier = next;
    }
    episode.qualities.extend(best_per_level);
    Ok((episode, None))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::methods::{HeuristicMethod, RandomMethod, HEURISTIC};
    use vantage_scene::objects::library;

    pub(crate) fn object(name: &str) -> ObjectModel {
        library().into_iter().find(|o| o.name == name).unwrap()
    }

    #[test]
    fn an_episode_is_deterministic_for_its_seed() {
        let config = EpisodeConfig::new();
        let run = || {
            let mut trial = Trial::new(&object("drill"), 21, &config).unwrap();
            run_episode(&mut trial, &mut RandomMethod, &config).unwrap()
        };
        let (a, b) = (run(), run());
        assert_eq!(a, b);
        assert!(!a.qualities.is_empty() && a.qualities.len() <= config.max_steps + 1);
        assert_eq!(a.asked.len(), a.made.len());
    }

    #[test]
    fn the_heuristic_asks_w_n_n_e_e_and_episodes_end_at_a_good_grasp_or_the_step_limit() {
        let config = EpisodeConfig::new();
        let mut hard = 0;
        for seed in 0..6 {
            let mut trial = Trial::new(&object("test_square_prism"), seed, &config).unwrap();
            let e = run_episode(&mut trial, &mut HeuristicMethod, &config).unwrap();
            let expected: Vec<&str> = HEURISTIC
                .iter()
                .take(e.asked.len())
                .map(|d| d.name())
                .collect();
            assert_eq!(e.asked, expected);
            match e.success_after {
                Some(0) => assert!(!e.hard && e.asked.is_empty()),
                Some(k) => {
                    assert!(e.hard && e.asked.len() == k && *e.qualities.last().unwrap() >= 150.0);
                }
                None => {
                    assert!(e.hard && e.asked.len() == config.max_steps);
                    assert_eq!(e.qualities.len(), config.max_steps + 1);
                }
            }
            hard += e.hard as usize;
        }
        eprintln!("{hard} of 6 initial views were hard");
    }

    #[test]
    fn the_oracle_is_never_beaten_by_a_method_within_its_depth() {
        let config = EpisodeConfig::new();
        let mut compared = 0;
        for seed in 0..4 {
            let mut trial = Trial::new(&object("drill"), seed, &config).unwrap();
            let o = run_oracle(&mut trial, 2, &config).unwrap();
            let h = run_episode(&mut trial, &mut HeuristicMethod, &config).unwrap();
            assert_eq!(o.hard, h.hard, "same initial view");
            if let Some(k) = h.success_after.filter(|&k| k <= 2) {
                // The heuristic's own sequence is one the oracle tried (its
                // moves are never replaced on this band), so the oracle is as fast.
                if h.asked == h.made {
                    assert!(o.success_after.is_some_and(|m| m <= k), "{o:?} vs {h:?}");
                    compared += 1;
                }
            }
            if let Some(m) = o.success_after.filter(|&m| m > 0) {
                assert_eq!(o.made.len(), m);
                assert!(*o.qualities.last().unwrap() >= 150.0);
            }
        }
        assert!(compared >= 1, "no heuristic success to compare with");
    }
}
