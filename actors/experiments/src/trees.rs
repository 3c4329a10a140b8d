//! Fitting the forest of extremely randomised trees (Geurts, Ernst and
//! Wehenkel, 2006) to every direction's cost: at each node, one random
//! threshold per state number between the node's smallest and largest
//! value, and the split that most lowers the squared error of the eight
//! costs together. The randomness replaces bootstrap samples; the mean of
//! many such trees is smooth where one tree is not.

use vantage_episode::forest::{Forest, Tree};
use vantage_episode::CLASSES;
use vantage_scene::rng::Rng;

/// How to grow the forest.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ForestOptions {
    /// Trees (default 50).
    pub trees: usize,
    /// Fewest samples in a leaf (default 5): fewer would fit the labels' noise.
    pub min_leaf: usize,
    /// The linear scores' share in the policy's (default 0.75: on meshes
    /// unlike the training objects the trees alone lose to the linear
    /// model, and a quarter of the trees keeps most of what they add on the
    /// protocol; docs/results.md).
    pub linear_share: f64,
}

impl Default for ForestOptions {
    fn default() -> Self {
        Self {
            trees: 50,
            min_leaf: 5,
            linear_share: 0.75,
        }
    }
}

/// Grows the forest on `states` (rows) and their per-direction `costs`;
/// tree `t` draws its thresholds from the stream `(seed, t)`.
pub fn fit_forest(
    states: &[Vec<f32>],
    costs: &[[f64; CLASSES]],
    opts: &ForestOptions,
    seed: u64,
) -> Forest {
    // The leaf size used is the one the file records.
    let min_leaf = opts.min_leaf.max(1);
    let trees = (0..opts.trees)
        .map(|t| {
            let mut grower = Grower {
                states,
                costs,
                min_leaf,
                rng: Rng::stream(seed, t as u64),
                tree: Tree::default(),
            };
            let mut all: Vec<usize> = (0..states.len()).collect();
            grower.grow(&mut all);
            grower.tree
        })
        .collect();
    Forest {
        min_leaf,
        linear_share: opts.linear_share,
        trees,
    }
}

/// The split a node makes: the state number, the threshold and its score
/// (the sum over both sides of each cost's squared sum over the count; the
/// higher, the lower the squared error).
struct Split {
    feature: usize,
    threshold: f32,
    score: f64,
}

struct Grower<'a> {
    states: &'a [Vec<f32>],
    costs: &'a [[f64; CLASSES]],
    min_leaf: usize,
    rng: Rng,
    tree: Tree,
}

impl Grower<'_> {
    /// Grows the tree of the samples `idx` in pre-order, with a stack of
    /// the subtrees still to grow rather than recursion: a tree's depth
    /// grows with the samples, a thread's stack does not.
    fn grow(&mut self, idx: &mut [usize]) {
        // (first sample, end, the split whose right child this subtree is)
        let mut todo = vec![(0, idx.len(), None::<usize>)];
        while let Some((start, end, parent)) = todo.pop() {
            let node = self.tree.feature.len();
            if let Some(p) = parent {
                self.tree.link[p] = node as u32;
            }
            let here = &mut idx[start..end];
            let Some(split) = self.best_split(here) else {
                self.leaf(here);
                continue;
            };
            self.tree.feature.push(split.feature as i32);
            self.tree.threshold.push(split.threshold);
            self.tree.link.push(0);
            let left = partition(here, |i| self.states[i][split.feature] < split.threshold);
            // The left subtree is grown next, so it follows its parent.
            todo.push((start + left, end, Some(node)));
            todo.push((start, start + left, None));
        }
    }

    fn leaf(&mut self, idx: &[usize]) {
        let row = self.tree.costs.len() / CLASSES;
        self.tree.feature.push(-1);
        self.tree.threshold.push(0.0);
        self.tree.link.push(row as u32);
        for c in 0..CLASSES {
            let mean = idx.iter().map(|&i| self.costs[i][c]).sum::<f64>() / idx.len() as f64;
            self.tree.costs.push(mean as f32);
        }
    }

    fn best_split(&mut self, idx: &[usize]) -> Option<Split> {
        if idx.len() < 2 * self.min_leaf {
            return None;
        }
        let dims = self.states[idx[0]].len();
        let mut best: Option<Split> = None;
        for feature in 0..dims {
            let (lo, hi) = idx
                .iter()
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &i| {
                    let x = self.states[i][feature];
                    (lo.min(x), hi.max(x))
                });
            if hi <= lo {
                continue;
            }
            let threshold = lo + (hi - lo) * self.rng.uniform() as f32;
            let Some(score) = self.score(idx, feature, threshold) else {
                continue;
            };
            if best.as_ref().is_none_or(|b| score > b.score) {
                best = Some(Split {
                    feature,
                    threshold,
                    score,
                });
            }
        }
        best
    }

    /// The split's score, or None when a side would have too few samples.
    fn score(&self, idx: &[usize], feature: usize, threshold: f32) -> Option<f64> {
        let (mut sums, mut counts) = ([[0.0f64; CLASSES]; 2], [0usize; 2]);
        for &i in idx {
            let side = usize::from(self.states[i][feature] >= threshold);
            counts[side] += 1;
            for (s, c) in sums[side].iter_mut().zip(&self.costs[i]) {
                *s += c;
            }
        }
        if counts.iter().any(|&n| n < self.min_leaf) {
            return None;
        }
        let side = |k: usize| sums[k].iter().map(|s| s * s).sum::<f64>() / counts[k] as f64;
        Some(side(0) + side(1))
    }
}

/// Moves the indices that satisfy `left` to the front; returns their count.
fn partition(idx: &mut [usize], left: impl Fn(usize) -> bool) -> usize {
    let mut k = 0;
    for j in 0..idx.len() {
        if left(idx[j]) {
            idx.swap(j, k);
            k += 1;
        }
    }
    k
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Direction 0 is cheap where exactly one of x0, x1 is high (which no
    /// linear score can tell apart), direction 1 elsewhere.
    fn xor(n: usize, seed: u64) -> (Vec<Vec<f32>>, Vec<[f64; CLASSES]>) {
        let mut rng = Rng::new(seed);
        let states: Vec<Vec<f32>> = (0..n)
            .map(|_| (0..4).map(|_| rng.uniform() as f32).collect())
            .collect();
        let costs = states
            .iter()
            .map(|s| {
                let one = (s[0] > 0.5) != (s[1] > 0.5);
                std::array::from_fn(|c| match (c, one) {
                    (0, true) | (1, false) => 1.0,
                    _ => 3.0,
                })
            })
            .collect();
        (states, costs)
    }

    fn cheapest(f: &Forest, s: &[f32]) -> usize {
        let scores = f.scores(s);
        (0..CLASSES).fold(0, |b, c| if scores[c] > scores[b] { c } else { b })
    }

    #[test]
    fn the_forest_learns_an_interaction_and_grows_the_same_trees_from_a_seed() {
        let (states, costs) = xor(800, 1);
        let opts = ForestOptions::default();
        let forest = fit_forest(&states, &costs, &opts, 7);
        assert_eq!(forest.trees.len(), opts.trees);
        assert_eq!(forest.problem(4), None);
        let (test, test_costs) = xor(400, 2);
        let right = test
            .iter()
            .zip(&test_costs)
            .filter(|(s, c)| c[cheapest(&forest, s)] == 1.0)
            .count();
        assert!(right > 360, "{right} of 400 held-out states");
        assert_eq!(forest, fit_forest(&states, &costs, &opts, 7));
        assert_ne!(forest, fit_forest(&states, &costs, &opts, 8));
    }

    #[test]
    fn no_leaf_holds_fewer_samples_than_asked() {
        let (states, costs) = xor(300, 3);
        let opts = ForestOptions {
            trees: 5,
            min_leaf: 40,
            linear_share: 0.0,
        };
        let forest = fit_forest(&states, &costs, &opts, 0);
        for tree in &forest.trees {
            let mut held = vec![0usize; tree.costs.len() / CLASSES];
            for s in &states {
                let mut node = 0;
                while tree.feature[node] >= 0 {
                    let j = tree.feature[node] as usize;
                    let right = s[j] >= tree.threshold[node];
                    node = if right {
                        tree.link[node] as usize
                    } else {
                        node + 1
                    };
                }
                held[tree.link[node] as usize] += 1;
            }
            assert!(held.iter().all(|&n| n >= 40), "{held:?}");
        }
    }
}
