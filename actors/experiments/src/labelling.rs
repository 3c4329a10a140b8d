//! The automated labelling (docs/method.md section 8), with the published
//! pseudo-code's slips fixed: the walk loop runs over the walk index, the
//! record of the fewest steps starts at max_steps + 1 (never read unset),
//! and every walk restarts from the state after the first step, with that
//! state's fused data.

use crate::dataset::{Sample, SampleRecord};
use crate::ExperimentError;
use crate::{EpisodeConfig, Explorer, Look, Trial};
use vantage_episode::Stream;
use vantage_scene::objects::ObjectModel;
use vantage_schemas::Direction;

/// Labelling settings.
#[derive(Debug, Clone)]
pub struct LabelConfig {
    /// Random walks per direction after a first step that found no grasp.
    pub random_searches: usize,
    /// Draws of a new pose and view before a sample is given up (a sample
    /// whose view already has a good grasp is discarded and drawn again).
    pub max_attempts: usize,
    /// Beyond the paper: walks that follow this policy (with probability
    /// 1 - `epsilon` per move; a random move otherwise) instead of random
    /// ones. The labels then estimate Q of that policy, and training on them
    /// is a second step of policy improvement.
    pub walk_policy: Option<std::sync::Arc<vantage_episode::Policy>>,
    /// With `walk_policy`: the probability of a random move, per move (default 0.2).
    pub epsilon: f64,
    /// Beyond the paper: after the first step, every sequence of up to
    /// this many further valid moves is tried, breadth first as the oracle
    /// searches (default 0: none). A direction's cost within 1 + lookahead
    /// moves is then exact, not the walks' estimate; the walks judge the
    /// directions that need more.
    pub lookahead: usize,
}

impl Default for LabelConfig {
    fn default() -> Self {
        Self {
            random_searches: 3,
            max_attempts: 100,
            walk_policy: None,
            epsilon: 0.2,
            lookahead: 0,
        }
    }
}

/// The outcome of one direction: the fewest moves to a good grasp
/// (`max_steps` when none came) and the quality there (or the best seen).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    /// Fewest moves to a good grasp, the first step included; `max_steps` when none came.
    pub steps: usize,
    /// Quality of that grasp, degrees; without one, the best quality seen.
    pub quality: f32,
}

/// The label: the direction with the fewest steps; ties go to the higher
/// quality, then to the lower index.
pub fn label(outcomes: &[Outcome; 8]) -> usize {
    let mut best = 0;
    for k in 1..8 {
        let (a, b) = (outcomes[k], outcomes[best]);
        if a.steps < b.steps || (a.steps == b.steps && a.quality > b.quality) {
            best = k;
        }
    }
    best
}

/// The seed of attempt `a` of sample `s` of object `o`.
pub fn sample_seed(seed: u64, o: usize, s: usize, a: usize) -> u64 {
    seed.wrapping_mul(2_000_003)
        .wrapping_add(o as u64 * 10_000_000 + s as u64 * 1_000 + a as u64)
}

/// Evaluates direction `k` from `ex` (whose view had no good grasp): one
/// step, then random walks from the state after it.
pub fn direction_outcome(
    trial: &mut Trial,
    ex: &Explorer,
    k: usize,
    config: &EpisodeConfig,
    lc: &LabelConfig,
) -> Result<Outcome, ExperimentError> {
    let max = config.max_steps;
    let mut rng = Stream::LabelStart { k }.rng(trial.seed);
    let mut first = ex.clone();
    trial.move_or_replace(&mut first, Direction::ALL[k], &mut rng, config)?;
    let look: Look = trial.look(&mut first, config)?;
    if look.good() {
        return Ok(Outcome {
            steps: 1,
            quality: look.quality(),
        });
    }
    let depth = lc.lookahead.min(max.saturating_sub(1));
    if let Some(found) = search_from(trial, &first, depth, config)? {
        return Ok(found);
    }
    // The fix of the second slip: the record starts above any real count.
    let mut best_steps = max + 1;
    let mut best_quality = look.quality();
    let mut success_quality = 0.0f32;
    for n in 0..lc.random_searches {
        let mut walk_rng = Stream::LabelWalk { k, n }.rng(trial.seed);
        let mut walker = first.clone();
        let mut seen = look.fused.clone();
        for total in 2..=max {
            let d = match &lc.walk_policy {
                Some(p) if walk_rng.uniform() >= lc.epsilon => {
                    p.predict(&walker.state(&seen, config))
                }
                _ => Direction::ALL[walk_rng.below(8)],
            };
            trial.move_or_replace(&mut walker, d, &mut walk_rng, config)?;
            let look = trial.look(&mut walker, config)?;
            let q = look.quality();
            if look.good() {
                if total < best_steps || (total == best_steps && q > success_quality) {
                    best_steps = total;
                    success_quality = q;
                }
                break;
            }
            best_quality = best_quality.max(q);
            seen = look.fused;
            // A longer walk than the best found cannot improve the record.
            if total >= best_steps {
                break;
            }
        }
    }
    Ok(if best_steps <= max {
        Outcome {
            steps: best_steps,
            quality: success_quality,
        }
    } else {
        Outcome {
            steps: max,
            quality: best_quality,
        }
    })
}

/// The fewest further valid moves from `from` (whose view had no good
/// grasp, one move made) to a good grasp, breadth first up to `depth`
/// more, with the best quality at that level; None when none came.
fn search_from(
    trial: &mut Trial,
    from: &Explorer,
    depth: usize,
    config: &EpisodeConfig,
) -> Result<Option<Outcome>, ExperimentError> {
    let mut frontier = vec![from.clone()];
    for level in 1..=depth {
        let mut next = Vec::new();
        let mut found: Option<f32> = None;
        for parent in &frontier {
            for d in Direction::ALL {
                let Some((child, look)) = trial.look_from(parent, d, config)? else {
                    continue;
                };
                if look.good() {
                    found = Some(found.map_or(look.quality(), |q| q.max(look.quality())));
                } else if level < depth && found.is_none() {
                    next.push(child);
                }
            }
        }
        if let Some(quality) = found {
            return Ok(Some(Outcome {
                steps: 1 + level,
                quality,
            }));
        }
        frontier = next;
    }
    Ok(None)
}

/// A labelled sample and the draws it took.
#[derive(Debug, Clone, PartialEq)]
pub struct Labelled {
    /// The sample.
    pub sample: Sample,
    /// Draws whose trial could not be set up (the object never came to
    /// rest, no rest was reachable), each with its reason; each was
    /// replaced by the next draw.
    pub redrawn: Vec<String>,
}

/// One labelled sample of `object` (docs/method.md section 8, steps 1 to 4).
pub fn label_sample(
    object: &ObjectModel,
    seed: u64,
    o: usize,
    s: usize,
    config: &EpisodeConfig,
    lc: &LabelConfig,
) -> Result<Labelled, ExperimentError> {
    let mut redrawn = Vec::new();
    'attempt: for a in 0..lc.max_attempts {
        let trial_seed = sample_seed(seed, o, s, a);
        let mut trial = match Trial::new(object, trial_seed, config) {
            Ok(trial) => trial,
            Err(e) => {
                redrawn.push(format!("seed {trial_seed}: {e}"));
                continue;
            }
        };
        let mut rng = Stream::InitialView.rng(trial_seed);
        let mut ex = Explorer::new(&mut rng, config);
        // Samples from every stage of an exploration: 0 to max_steps - 1 earlier moves.
        let moves_before = rng.below(config.max_steps.max(1));
        let mut look = trial.look(&mut ex, config)?;
        for _ in 0..moves_before {
            if look.good() {
                continue 'attempt;
            }
            let d = Direction::ALL[rng.below(8)];
            trial.move_or_replace(&mut ex, d, &mut rng, config)?;
            look = trial.look(&mut ex, config)?;
        }
        if look.good() {
            continue;
        }
        let mut outcomes = [Outcome {
            steps: 0,
            quality: 0.0,
        }; 8];
        for (k, slot) in outcomes.iter_mut().enumerate() {
            *slot = direction_outcome(&mut trial, &ex, k, config, lc)?;
        }
        let fused = look.fused;
        let sample = Sample {
            record: SampleRecord {
                object: object.name.clone(),
                trial_seed,
                moves_before,
                start: [ex.start.theta_rad, ex.start.phi_rad],
                view: [ex.view.theta_rad, ex.view.phi_rad],
                plane: fused.plane,
                first_centroid: fused.first_centroid.coords.into(),
                steps: outcomes.map(|o| o.steps),
                qualities: outcomes.map(|o| o.quality),
                label: label(&outcomes),
            },
            object: fused.object,
            unexplored: fused.unexplored,
        };
        return Ok(Labelled { sample, redrawn });
    }
    Err(ExperimentError::NoHardSample {
        object: object.name.clone(),
        attempts: lc.max_attempts,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tests::object;

    fn o(steps: usize, quality: f32) -> Outcome {
        Outcome { steps, quality }
    }

    #[test]
    fn the_label_is_the_fewest_steps_and_a_tie_goes_to_the_higher_quality() {
        // Hand-built: E (2) needs two moves, SW (5) and NW (7) one move each,
        // NW with the better grasp; the rest found nothing.
        let mut out = [o(5, 120.0); 8];
        out[2] = o(2, 170.0);
        out[5] = o(1, 152.0);
        out[7] = o(1, 163.0);
        assert_eq!(label(&out), 7);
        // Without NW, SW's single move beats E's better quality.
        out[7] = o(5, 149.0);
        assert_eq!(label(&out), 5);
        // All failed: the best quality seen decides.
        let mut fail = [o(5, 100.0); 8];
        fail[3] = o(5, 140.0);
        assert_eq!(label(&fail), 3);
        // A success at the last move (quality >= 150) beats a failure recorded as max_steps.
        fail[6] = o(5, 151.0);
        assert_eq!(label(&fail), 6);
    }

    #[test]
    fn a_sample_is_hard_labelled_and_deterministic() {
        let config = EpisodeConfig::new();
        let lc = LabelConfig {
            random_searches: 1,
            ..LabelConfig::default()
        };
        let prism = object("square_prism");
        let a = label_sample(&prism, 5, 0, 0, &config, &lc).unwrap().sample;
        let b = label_sample(&prism, 5, 0, 0, &config, &lc).unwrap().sample;
        assert_eq!(a, b);
        let r = &a.record;
        assert!(r.steps.iter().all(|&s| (1..=config.max_steps).contains(&s)));
        assert_eq!(r.steps[r.label], *r.steps.iter().min().unwrap());
        for k in 0..8 {
            if r.steps[k] < config.max_steps {
                assert!(
                    r.qualities[k] >= 150.0,
                    "a success has a good quality: {r:?}"
                );
            }
        }
        assert!(!a.object.is_empty() && !a.unexplored.is_empty());
        // The default encoder's state: 52 HAF numbers and 8 gains in [0, 1].
        let state = a.state(&config.haf, &config);
        assert_eq!(state.len(), 60);
        assert!(state[52..].iter().all(|g| (0.0..=1.0).contains(g)));
        assert!(
            state[52..].contains(&1.0),
            "some view reveals most: {state:?}"
        );

        // Walks that follow a policy: the same sample state (walks come after
        // it), labels still consistent and deterministic.
        let states: Vec<Vec<f32>> = (0..16)
            .map(|i| {
                (0..60)
                    .map(|j| ((i * 7 + j * 3) % 11) as f32 / 11.0)
                    .collect()
            })
            .collect();
        let labels: Vec<usize> = (0..16).map(|i| i % 8).collect();
        let costs: Vec<[f64; 8]> = labels
            .iter()
            .map(|&l| std::array::from_fn(|k| if k == l { 1.0 } else { 3.0 }))
            .collect();
        let policy = crate::learn::fit_with(
            &states,
            &labels,
            Some(&costs),
            config.haf,
            &crate::learn::FitOptions::default(),
            1,
        )
        .unwrap();
        let guided = LabelConfig {
            walk_policy: Some(std::sync::Arc::new(policy)),
            ..lc.clone()
        };
        let c = label_sample(&prism, 5, 0, 0, &config, &guided).unwrap();
        assert!(c.redrawn.is_empty());
        assert_eq!(c, label_sample(&prism, 5, 0, 0, &config, &guided).unwrap());
        let c = c.sample;
        assert_eq!(c.object, a.object);
        let r = &c.record;
        assert_eq!(r.steps[r.label], *r.steps.iter().min().unwrap());

        // A lookahead of one further move: the same state; a direction the
        // walks judged at two moves or fewer is at most that, and one it
        // judged at two is never said to need one.
        let ahead = LabelConfig {
            lookahead: 1,
            ..lc.clone()
        };
        let d = label_sample(&prism, 5, 0, 0, &config, &ahead)
            .unwrap()
            .sample;
        assert_eq!(d.object, a.object);
        for k in 0..8 {
            let (walked, exact) = (a.record.steps[k], d.record.steps[k]);
            if walked <= 2 {
                assert!(exact <= walked, "direction {k}: {exact} after {walked}");
            }
            if exact == 2 {
                assert!(walked >= 2, "direction {k}");
            }
        }
        assert_eq!(
            d.record.steps[d.record.label],
            *d.record.steps.iter().min().unwrap()
        );
    }
}
