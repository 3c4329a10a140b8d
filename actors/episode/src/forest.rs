//! Beyond the paper: a forest of extremely randomised regression trees
//! (Geurts, Ernst and Wehenkel, 2006) that predicts every direction's cost
//! (moves to a good grasp) from the whole state. `vantage train --regress
//! --forest` fits it; the policy blends the trees' scores (minus the mean
//! predicted cost) with its linear ones.

use crate::policy::CLASSES;
use serde::{Deserialize, Serialize};

/// The trees; a state's predicted costs are the trees' mean.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Forest {
    /// The fewest training samples a leaf was allowed (how it was grown).
    pub min_leaf: usize,
    /// 0 to 1: the share of the policy's linear scores in its scores, the
    /// rest the trees'. The linear model reads the state through the few
    /// directions PCA and LDA keep, and so holds up better on shapes unlike
    /// the training objects; the trees fit those objects more closely.
    pub linear_share: f64,
    /// At least one tree.
    pub trees: Vec<Tree>,
}

/// One tree, its nodes in pre-order: a split's left child is the next node.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tree {
    /// Per node: the state number a split compares, or -1 for a leaf.
    pub feature: Vec<i32>,
    /// Per node: a split sends a state whose number is below this left.
    pub threshold: Vec<f32>,
    /// Per node: a split's right child; a leaf's row in `costs`.
    pub link: Vec<u32>,
    /// Per leaf, CLASSES predicted costs, row-major.
    pub costs: Vec<f32>,
}

impl Tree {
    /// The predicted costs of the leaf `state` falls in.
    fn leaf(&self, state: &[f32]) -> &[f32] {
        let mut node = 0;
        loop {
            let link = self.link[node] as usize;
            let Ok(j) = usize::try_from(self.feature[node]) else {
                return &self.costs[link * CLASSES..(link + 1) * CLASSES];
            };
            let x = state.get(j).copied().unwrap_or(0.0);
            node = if x < self.threshold[node] {
                node + 1
            } else {
                link
            };
        }
    }

    /// Why this tree cannot be walked safely by states of `dims` numbers.
    fn problem(&self, dims: usize) -> Option<String> {
        let nodes = self.feature.len();
        if nodes == 0 || self.threshold.len() != nodes || self.link.len() != nodes {
            return Some(format!(
                "{nodes} features, {} thresholds and {} links: one of each per node, at least one node",
                self.threshold.len(),
                self.link.len()
            ));
        }
        if !self.costs.len().is_multiple_of(CLASSES) {
            return Some(format!("{} costs: {CLASSES} per leaf", self.costs.len()));
        }
        let leaves = self.costs.len() / CLASSES;
        for node in 0..nodes {
            let (f, link) = (self.feature[node], self.link[node] as usize);
            let bad = if f == -1 {
                (link >= leaves).then(|| format!("leaf row {link}, there are {leaves}"))
            } else if f < 0 || f as usize >= dims {
                Some(format!(
                    "feature {f}: -1 or a state number 0 to {}",
                    dims - 1
                ))
            } else if !self.threshold[node].is_finite() {
                Some("threshold is not finite".to_string())
            } else if link <= node + 1 || link >= nodes {
                // Children after their parent: every walk ends.
                Some(format!(
                    "right child {link}: after node {} and below {nodes}",
                    node + 1
                ))
            } else {
                None
            };
            if let Some(bad) = bad {
                return Some(format!("node {node}: {bad}"));
            }
        }
        let k = self.costs.iter().position(|c| !c.is_finite())?;
        Some(format!("cost {k} is not finite"))
    }
}

impl Forest {
    /// Per direction, minus the trees' mean predicted cost (higher is better).
    pub fn scores(&self, state: &[f32]) -> [f64; CLASSES] {
        let mut sum = [0.0f64; CLASSES];
        for tree in &self.trees {
            for (s, c) in sum.iter_mut().zip(tree.leaf(state)) {
                *s += *c as f64;
            }
        }
        let n = self.trees.len() as f64;
        sum.map(|s| -s / n)
    }

    /// The policy's scores from the linear ones and the trees': each
    /// direction's `linear_share` x linear + (1 - `linear_share`) x trees.
    pub fn blend(&self, linear: [f64; CLASSES], trees: [f64; CLASSES]) -> [f64; CLASSES] {
        let share = self.linear_share;
        std::array::from_fn(|c| share * linear[c] + (1.0 - share) * trees[c])
    }

    /// Why this forest cannot be used on states of `dims` numbers, naming the tree.
    pub fn problem(&self, dims: usize) -> Option<String> {
        if !(0.0..=1.0).contains(&self.linear_share) {
            return Some(format!("linear_share {}: use 0 to 1", self.linear_share));
        }
        if self.trees.is_empty() {
            return Some("no trees".to_string());
        }
        self.trees
            .iter()
            .enumerate()
            .find_map(|(t, tree)| tree.problem(dims).map(|p| format!("tree {t}: {p}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// x0 < 0.5 ? (x1 < 0.5 ? leaf 0 : leaf 1) : leaf 2; leaf k costs k + c.
    fn tree() -> Tree {
        Tree {
            feature: vec![0, 1, -1, -1, -1],
            threshold: vec![0.5, 0.5, 0.0, 0.0, 0.0],
            link: vec![4, 3, 0, 1, 2],
            costs: (0..3)
                .flat_map(|k| (0..CLASSES).map(move |c| (k + c) as f32))
                .collect(),
        }
    }

    #[test]
    fn a_state_walks_to_its_leaf_and_the_trees_are_averaged() {
        let t = tree();
        assert_eq!(t.problem(2), None);
        assert_eq!(t.leaf(&[0.2, 0.2])[0], 0.0);
        assert_eq!(t.leaf(&[0.2, 0.7])[0], 1.0);
        // At the threshold a state goes right, as in the Python reader.
        assert_eq!(t.leaf(&[0.5, 0.0])[0], 2.0);
        let mut shifted = t.clone();
        shifted.costs.iter_mut().for_each(|c| *c += 2.0);
        let mut forest = Forest {
            min_leaf: 1,
            linear_share: 0.0,
            trees: vec![t, shifted],
        };
        // Minus the mean cost: leaf 1 costs 1 + c and 3 + c, so -(2 + c).
        let s = forest.scores(&[0.2, 0.7]);
        assert_eq!(s, std::array::from_fn(|c| -(2.0 + c as f64)));
        forest.linear_share = 0.25;
        assert_eq!(forest.blend([4.0; CLASSES], [8.0; CLASSES]), [7.0; CLASSES]);
        forest.linear_share = 1.5;
        assert_eq!(forest.problem(2).unwrap(), "linear_share 1.5: use 0 to 1");
    }

    #[test]
    fn a_tree_that_could_loop_or_read_outside_is_named_by_node() {
        type Damage = fn(&mut Tree);
        let cases: [(Damage, &str); 5] = [
            (|t| t.link[1] = 1, "node 1: right child 1"),
            (|t| t.link[0] = 9, "node 0: right child 9"),
            (
                |t| t.feature[1] = 2,
                "node 1: feature 2: -1 or a state number 0 to 1",
            ),
            (|t| t.link[4] = 3, "node 4: leaf row 3, there are 3"),
            (|t| t.costs.truncate(7), "7 costs: 8 per leaf"),
        ];
        for (damage, says) in cases {
            let mut t = tree();
            damage(&mut t);
            let problem = t.problem(2).unwrap_or_default();
            assert!(problem.contains(says), "{problem}");
        }
        let mut t = tree();
        t.threshold[0] = f32::NAN;
        assert!(t.problem(2).unwrap().contains("threshold is not finite"));
        let mut t = tree();
        t.costs[9] = f32::INFINITY;
        assert_eq!(t.problem(2).unwrap(), "cost 9 is not finite");
        let none = Forest {
            min_leaf: 1,
            linear_share: 0.0,
            trees: vec![],
        };
        assert_eq!(none.problem(2).unwrap(), "no trees");
    }
}
