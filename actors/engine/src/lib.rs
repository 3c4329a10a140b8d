//! The in-process exploration engine: METHOD.md section 2's episode loop
//! calling the actor cores directly (no IPC), deterministic for a seed.
//! The supervisor runs the same loop across processes (issue 6); the
//! evaluator and the training-data generator (issue 5) run it here.
//!
//! Camera moves are kinematic: the camera is placed at the viewsphere pose
//! (after the arm's inverse kinematics has confirmed it is reachable), so an
//! episode costs renders and perception, not seconds of simulated motion.

use nalgebra::Point3;
use serde::Serialize;
use vantage_motion::{MotionConfig, World};
use vantage_perception::fusion::DepthView;
use vantage_perception::{
    encode, synthesize, Fusion, FusionConfig, FusionOutput, GraspConfig, HafConfig,
};
use vantage_schemas::Direction;
use vantage_world::camera::{CameraConfig, DepthFrame, Renderer, Scene, Table};
use vantage_world::objects::{ObjectModel, PoseSampler};
use vantage_world::rng::Rng;
use vantage_world::viewsphere::{View, Viewsphere, ViewsphereConfig};

/// Every setting of an episode, METHOD.md's defaults.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EngineConfig {
    pub max_steps: usize,
    pub camera: CameraConfig,
    pub viewsphere: ViewsphereConfig,
    pub fusion: FusionConfig,
    pub grasp: GraspConfig,
    pub haf: HafConfig,
    pub motion: MotionConfig,
    pub sampler: PoseSampler,
    /// Check every move with the arm's inverse kinematics (a view the arm
    /// cannot reach is refused like one outside the workspace).
    pub check_reach: bool,
}

impl EngineConfig {
    pub fn new() -> Self {
        Self {
            max_steps: 5,
            check_reach: true,
            ..Default::default()
        }
    }
}

/// What a method sees when it chooses a move.
pub struct Observation<'a> {
    /// The 52-number HAF state.
    pub state: &'a [f32],
    /// Moves made so far in this episode.
    pub step: usize,
    pub view: View,
    pub fused: &'a FusionOutput,
}

/// A way of choosing the next direction.
pub trait Method {
    fn name(&self) -> &str;
    fn choose(&mut self, obs: &Observation, rng: &mut Rng) -> Direction;
}

/// Uniform among the eight directions.
pub struct RandomMethod;

impl Method for RandomMethod {
    fn name(&self) -> &str {
        "random"
    }
    fn choose(&mut self, _: &Observation, rng: &mut Rng) -> Direction {
        Direction::ALL[rng.below(8)]
    }
}

/// The fixed sequence W, N, N, E, E (METHOD.md section 9).
pub struct HeuristicMethod;

pub const HEURISTIC: [Direction; 5] = [
    Direction::W,
    Direction::N,
    Direction::N,
    Direction::E,
    Direction::E,
];

impl Method for HeuristicMethod {
    fn name(&self) -> &str {
        "heuristic"
    }
    fn choose(&mut self, obs: &Observation, _: &mut Rng) -> Direction {
        HEURISTIC[obs.step % HEURISTIC.len()]
    }
}

/// One episode's record.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Episode {
    pub method: String,
    pub object: String,
    pub seed: u64,
    pub rest: String,
    /// The initial view had no good grasp (only hard cases count in the protocol).
    pub hard: bool,
    /// Moves until a good grasp (0 for an easy initial view); None when none came within max_steps.
    pub success_after: Option<usize>,
    /// Best grasp quality after the initial view and after each move.
    pub qualities: Vec<f32>,
    /// Directions asked for and made (a refused move is replaced by a random valid one).
    pub asked: Vec<String>,
    pub made: Vec<String>,
    pub initial_view: [f64; 2],
}

/// A scene ready for episodes: the object settled on the table.
pub struct Trial {
    pub object: ObjectModel,
    pub seed: u64,
    pub rest: &'static str,
    scene: Scene,
    world: World,
}

impl Trial {
    /// Samples the object's pose from `seed` and settles it with physics.
    pub fn new(object: &ObjectModel, seed: u64, config: &EngineConfig) -> Result<Trial, String> {
        let mut rng = Rng::stream(seed, 1);
        let pose = config.sampler.sample(object, &mut rng)?;
        let table = Table::default();
        let mut world = World::new(config.motion, table)?;
        let rest = world.spawn_object(object, &pose.iso)?;
        let scene = Scene::new(table, object.mesh.transformed(&rest.cast::<f32>()))?;
        Ok(Trial {
            object: object.clone(),
            seed,
            rest: pose.rest_name,
            scene,
            world,
        })
    }
}

/// A rendered frame as fusion reads it.
pub fn depth_view<'a>(frame: &'a DepthFrame, r: &Renderer) -> DepthView<'a> {
    let i = r.intrinsics();
    DepthView {
        width: frame.width,
        height: frame.height,
        fx: i.fx,
        fy: i.fy,
        cx: i.cx,
        cy: i.cy,
        depth: &frame.depth_m,
        camera_pose: frame.camera_pose,
        min_range_m: r.config.min_range_m,
        max_range_m: r.config.max_range_m,
    }
}

/// Runs one episode of `method` on `trial` (METHOD.md section 2).
pub fn run_episode(
    trial: &mut Trial,
    method: &mut dyn Method,
    config: &EngineConfig,
) -> Result<Episode, String> {
    let mut rng = Rng::stream(trial.seed, 2);
    let mut noise = Rng::stream(trial.seed, 3);
    let mut renderer = Renderer::new(config.camera)?;
    // The first view is taken toward where objects are placed; the sphere is
    // then re-centred on the first view's object centroid (perception never
    // reads the simulator's ground truth).
    let mut sphere = Viewsphere::new(Point3::new(0.0, 0.0, 0.05), config.viewsphere);
    let start = sphere.initial_view(&mut rng);
    let mut view = start;
    let mut fusion = Fusion::new(config.fusion);
    let mut episode = Episode {
        method: method.name().to_string(),
        object: trial.object.name.clone(),
        seed: trial.seed,
        rest: trial.rest.to_string(),
        hard: true,
        success_after: None,
        qualities: Vec::new(),
        asked: Vec::new(),
        made: Vec::new(),
        initial_view: [start.theta_rad, start.phi_rad],
    };
    for step in 0..=config.max_steps {
        let frame = renderer.render(&mut trial.scene, &sphere.camera_pose(&view), &mut noise)?;
        let fused = fusion.add(&depth_view(&frame, &renderer))?;
        if step == 0 {
            sphere = Viewsphere::new(fused.first_centroid.cast::<f64>(), config.viewsphere);
        }
        let grasp = synthesize(&fused, &config.grasp);
        episode.qualities.push(match &grasp {
            Ok(g) => g.quality_deg,
            Err(e) => e.best_quality(),
        });
        if grasp.is_ok() {
            // Good from the first view: an easy case, not counted in the protocol.
            episode.hard = step > 0;
            episode.success_after = Some(step);
            return Ok(episode);
        }
        if step == config.max_steps {
            break;
        }
        let state = encode(
            &fused,
            view.theta_rad - start.theta_rad,
            view.phi_rad - start.phi_rad,
            &config.haf,
        );
        let asked = method.choose(
            &Observation {
                state: &state,
                step,
                view,
                fused: &fused,
            },
            &mut rng,
        );
        let world = &trial.world;
        let check = config.check_reach;
        let outcome = sphere
            .move_or_replace(&view, asked, &mut rng, |v| {
                !check || world.reachable(&sphere.camera_pose(v))
            })
            .ok_or_else(|| {
                format!(
                    "no valid move from theta {:.2} phi {:.2}",
                    view.theta_rad, view.phi_rad
                )
            })?;
        episode.asked.push(asked.name().to_string());
        episode.made.push(outcome.direction().name().to_string());
        view = outcome.view();
    }
    Ok(episode)
}

#[cfg(test)]
mod tests {
    use super::*;
    use vantage_world::objects::library;

    fn object(name: &str) -> ObjectModel {
        library().into_iter().find(|o| o.name == name).unwrap()
    }

    #[test]
    fn evaluation_is_the_same_on_one_thread_and_on_two() {
        let config = EngineConfig::new();
        let objects = [object("rectangular_prism"), object("glass")];
        let methods = vec!["random".to_string(), "heuristic".to_string()];
        let a = evaluate(&objects, &methods, 3, 7, 1, &config).unwrap();
        let b = evaluate(&objects, &methods, 3, 7, 2, &config).unwrap();
        assert_eq!(a.len(), 2 * 3 * 2);
        assert_eq!(a, b);
        // Every method saw the same trials: same poses and initial views.
        for pair in a.chunks(2) {
            assert_eq!(pair[0].initial_view, pair[1].initial_view);
            assert_eq!(pair[0].rest, pair[1].rest);
            assert_eq!(pair[0].hard, pair[1].hard);
        }
        let hard: Vec<&Episode> = a.iter().filter(|e| e.method == "random").collect();
        let s = summarize(&hard, config.max_steps);
        assert_eq!(s.success_at.len(), 5);
        assert!(
            s.success_at.windows(2).all(|w| w[0] <= w[1]),
            "cumulative: {:?}",
            s.success_at
        );
        assert!(method("oracle").is_err());
    }

    #[test]
    fn an_episode_is_deterministic_for_its_seed() {
        let config = EngineConfig::new();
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
        let config = EngineConfig::new();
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
            eprintln!(
                "seed {seed} ({}): success after {:?}, qualities {:?}",
                e.rest, e.success_after, e.qualities
            );
            hard += e.hard as usize;
        }
        eprintln!("{hard} of 6 initial views were hard");
    }
}

/// Builds a method by name.
pub fn method(name: &str) -> Result<Box<dyn Method + Send>, String> {
    match name {
        "random" => Ok(Box::new(RandomMethod)),
        "heuristic" => Ok(Box::new(HeuristicMethod)),
        other => Err(format!(
            "unknown method `{other}`: available now are random and heuristic (policy, infogain and oracle are not implemented yet)"
        )),
    }
}

/// Per object and method: the protocol's figures over the hard trials.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub hard_trials: usize,
    /// Cumulative share of hard trials that succeeded within k moves, k = 1..=max_steps.
    pub success_at: Vec<f64>,
    /// Mean moves of the hard trials that succeeded.
    pub mean_steps: f64,
}

/// Summarises episodes (only hard ones count, as in the paper).
pub fn summarize(episodes: &[&Episode], max_steps: usize) -> Summary {
    let hard: Vec<&&Episode> = episodes.iter().filter(|e| e.hard).collect();
    let n = hard.len();
    let success_at = (1..=max_steps)
        .map(|k| {
            if n == 0 {
                0.0
            } else {
                hard.iter()
                    .filter(|e| e.success_after.is_some_and(|s| s <= k))
                    .count() as f64
                    / n as f64
            }
        })
        .collect();
    let done: Vec<usize> = hard.iter().filter_map(|e| e.success_after).collect();
    Summary {
        hard_trials: n,
        success_at,
        mean_steps: if done.is_empty() {
            0.0
        } else {
            done.iter().sum::<usize>() as f64 / done.len() as f64
        },
    }
}

/// Runs `trials` episodes of every method on every object, the same trials
/// (object pose and initial view from the trial's seed) for every method, on
/// `threads` threads. Results do not depend on the thread count.
pub fn evaluate(
    objects: &[ObjectModel],
    methods: &[String],
    trials: usize,
    seed: u64,
    threads: usize,
    config: &EngineConfig,
) -> Result<Vec<Episode>, String> {
    for m in methods {
        method(m)?;
    }
    // One job per (object, trial): settle once, run every method on the same scene.
    let jobs: Vec<(usize, u64)> = (0..objects.len())
        .flat_map(|o| {
            (0..trials).map(move |t| {
                (
                    o,
                    seed.wrapping_mul(1_000_003)
                        .wrapping_add(o as u64 * 100_000 + t as u64),
                )
            })
        })
        .collect();
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results = std::sync::Mutex::new(vec![Vec::new(); jobs.len()]);
    let error = std::sync::Mutex::new(None::<String>);
    std::thread::scope(|scope| {
        for _ in 0..threads.max(1) {
            scope.spawn(|| loop {
                let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                if k >= jobs.len() {
                    break;
                }
                let (o, trial_seed) = jobs[k];
                let run = || -> Result<Vec<Episode>, String> {
                    let mut trial = Trial::new(&objects[o], trial_seed, config)?;
                    methods
                        .iter()
                        .map(|m| {
                            let mut method = method(m)?;
                            let mut e = run_episode(&mut trial, method.as_mut(), config)?;
                            e.object = objects[o].name.clone();
                            Ok(e)
                        })
                        .collect()
                };
                match run() {
                    Ok(eps) => {
                        if let Ok(mut r) = results.lock() {
                            r[k] = eps;
                        }
                    }
                    Err(e) => {
                        if let Ok(mut slot) = error.lock() {
                            slot.get_or_insert(format!(
                                "object `{}`, seed {trial_seed}: {e}",
                                objects[o].name
                            ));
                        }
                    }
                }
            });
        }
    });
    if let Some(e) = error
        .into_inner()
        .map_err(|_| "a worker panicked".to_string())?
    {
        return Err(e);
    }
    Ok(results
        .into_inner()
        .map_err(|_| "a worker panicked".to_string())?
        .into_iter()
        .flatten()
        .collect())
}
