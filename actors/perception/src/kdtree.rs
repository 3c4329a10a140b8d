//! The one k-nearest-neighbour index of vantage (kiddo), over f32 points.

use crate::P3;
use kiddo::{KdTree, SquaredEuclidean};

pub struct Index {
    tree: KdTree<f32, 3>,
}

impl Index {
    pub fn new(points: &[P3]) -> Self {
        let mut tree = KdTree::with_capacity(points.len().max(1));
        for (i, p) in points.iter().enumerate() {
            tree.add(&[p.x, p.y, p.z], i as u64);
        }
        Self { tree }
    }

    /// Indices of the `k` nearest points (the query point itself included when it is in the set).
    pub fn nearest(&self, p: &P3, k: usize) -> Vec<usize> {
        self.tree
            .nearest_n::<SquaredEuclidean>(&[p.x, p.y, p.z], k)
            .into_iter()
            .map(|n| n.item as usize)
            .collect()
    }

    /// Indices of every point within `radius` (unordered).
    pub fn within(&self, p: &P3, radius: f32) -> Vec<usize> {
        self.tree
            .within_unsorted::<SquaredEuclidean>(&[p.x, p.y, p.z], radius * radius)
            .into_iter()
            .map(|n| n.item as usize)
            .collect()
    }

    pub fn any_within(&self, p: &P3, radius: f32) -> bool {
        !self.within(p, radius).is_empty()
    }
}
