//! Voxel-grid downsampling: one point per occupied voxel, at the centroid of
//! the points that fell into it.

use crate::hash::{voxel_key, VoxelMap};
use crate::P3;

/// Accumulates points into voxels of side `size`; keeps, per voxel, the sum
/// and count (for the centroid) and the viewpoint that saw it last (to orient
/// normals toward the camera).
#[derive(Debug, Clone)]
pub struct VoxelGrid {
    pub size: f32,
    cells: VoxelMap<Cell>,
}

#[derive(Debug, Clone, Copy)]
struct Cell {
    sum: [f64; 3],
    count: u32,
    view: [f32; 3],
}

impl VoxelGrid {
    pub fn new(size: f32) -> Self {
        Self {
            size,
            cells: VoxelMap::default(),
        }
    }

    pub fn key(&self, p: &P3) -> u64 {
        let inv = 1.0 / self.size;
        voxel_key(
            (p.x * inv).floor() as i32,
            (p.y * inv).floor() as i32,
            (p.z * inv).floor() as i32,
        )
    }

    pub fn insert(&mut self, p: &P3, view: &P3) {
        let cell = self.cells.entry(self.key(p)).or_insert(Cell {
            sum: [0.0; 3],
            count: 0,
            view: [0.0; 3],
        });
        cell.sum[0] += p.x as f64;
        cell.sum[1] += p.y as f64;
        cell.sum[2] += p.z as f64;
        cell.count += 1;
        cell.view = [view.x, view.y, view.z];
    }

    pub fn len(&self) -> usize {
        self.cells.len()
    }

    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// Centroids, with the viewpoint of each.
    pub fn centroids(&self) -> Vec<(P3, P3)> {
        self.cells
            .values()
            .map(|c| {
                let n = c.count as f64;
                (
                    P3::new(
                        (c.sum[0] / n) as f32,
                        (c.sum[1] / n) as f32,
                        (c.sum[2] / n) as f32,
                    ),
                    P3::new(c.view[0], c.view[1], c.view[2]),
                )
            })
            .collect()
    }
}

/// Downsamples a cloud: one centroid per occupied voxel.
pub fn downsample(points: &[P3], size: f32) -> Vec<P3> {
    let mut grid = VoxelGrid::new(size);
    let origin = P3::origin();
    for p in points {
        grid.insert(p, &origin);
    }
    grid.centroids().into_iter().map(|(p, _)| p).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_in_one_voxel_become_one_point_at_their_centroid() {
        let pts = [
            P3::new(0.001, 0.002, 0.003),
            P3::new(0.006, 0.001, 0.007),
            P3::new(0.002, 0.006, 0.002),
        ];
        let out = downsample(&pts, 0.0075);
        assert_eq!(out.len(), 1);
        let c = out[0];
        assert!(
            (c.x - 0.003).abs() < 1e-6 && (c.y - 0.003).abs() < 1e-6 && (c.z - 0.004).abs() < 1e-6,
            "{c:?}"
        );
        // Two voxels apart: two points.
        let out = downsample(
            &[
                P3::new(0.001, 0.0, 0.0),
                P3::new(0.009, 0.0, 0.0),
                P3::new(-0.001, 0.0, 0.0),
            ],
            0.0075,
        );
        assert_eq!(out.len(), 3);
    }
}
