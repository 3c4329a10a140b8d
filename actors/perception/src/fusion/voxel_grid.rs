//! Voxel-grid downsampling: one point per occupied voxel, at the centroid of
//! the points that fell into it.

use crate::hash::{voxel_key, VoxelMap};
use crate::P3;

/// Accumulates points into voxels of side `size`; keeps, per voxel, the sum
/// and count (for the centroid) and the viewpoint that saw it last (to orient
/// normals toward the camera).
#[derive(Debug, Clone)]
pub struct VoxelGrid {
    /// Voxel side, metres.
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
    /// An empty grid of voxels of side `size` metres.
    pub fn new(size: f32) -> Self {
        Self {
            size,
            cells: VoxelMap::default(),
        }
    }

    /// Hash key of the voxel holding `p`: its indices floor(p / size), packed 21 bits each.
    pub fn key(&self, p: &P3) -> u64 {
        let inv = 1.0 / self.size;
        voxel_key(
            (p.x * inv).floor() as i32,
            (p.y * inv).floor() as i32,
            (p.z * inv).floor() as i32,
        )
    }

    /// Adds `p` to its voxel and records `view` as the viewpoint that saw the voxel last.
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

    /// Number of occupied voxels.
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    /// Whether no voxel is occupied.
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

/// A voxel grid over a fixed box, stored densely: adding a point is an index
/// computation and four additions, no hashing. Fusion uses it for the
/// workspace crop, where it takes every pixel of every frame.
#[derive(Debug, Clone)]
pub struct DenseVoxelGrid {
    /// Voxel side, metres.
    pub size: f32,
    /// Voxel boundaries are world multiples of `size`, as in [`VoxelGrid`];
    /// `first` is the index of the grid's first voxel on each axis.
    first: [i64; 3],
    dims: [usize; 3],
    cells: Vec<DenseCell>,
    occupied: Vec<u32>,
    /// Viewpoint of each frame, by frame number.
    views: Vec<[f32; 3]>,
}

/// One voxel: point sums relative to its corner (f32 stays exact enough for
/// thousands of points), the count, and the last frame that saw it, in one
/// 20-byte record so an insert touches one cache line.
#[derive(Debug, Clone, Copy, Default)]
struct DenseCell {
    sum: [f32; 3],
    count: u32,
    frame: u32,
}

impl DenseVoxelGrid {
    /// A grid covering [lo, hi) with voxels of side `size`.
    pub fn new(lo: [f32; 3], hi: [f32; 3], size: f32) -> Self {
        let first = [0, 1, 2].map(|k| (lo[k] / size).floor() as i64);
        let dims = [0, 1, 2].map(|k| (((hi[k] / size).ceil() as i64 - first[k]).max(1)) as usize);
        let n = dims[0] * dims[1] * dims[2];
        // Touch every page now, at the start of an episode, rather than in
        // the first frames (a zeroed allocation is mapped lazily).
        let mut cells = Vec::with_capacity(n);
        cells.resize(
            n,
            DenseCell {
                frame: u32::MAX,
                ..Default::default()
            },
        );
        Self {
            size,
            first,
            dims,
            cells,
            occupied: Vec::new(),
            views: Vec::new(),
        }
    }

    /// Starts a frame seen from `view`; later inserts belong to it.
    pub fn begin_frame(&mut self, view: &P3) {
        self.views.push([view.x, view.y, view.z]);
    }

    fn corner(&self, i: usize, j: usize, k: usize) -> [f32; 3] {
        [
            (self.first[0] + i as i64) as f32 * self.size,
            (self.first[1] + j as i64) as f32 * self.size,
            (self.first[2] + k as i64) as f32 * self.size,
        ]
    }

    /// Adds `p` to the current frame; points outside the box are ignored.
    /// Returns whether the point was inside.
    #[inline]
    pub fn insert(&mut self, p: &P3) -> bool {
        let inv = 1.0 / self.size;
        // Offsets are whole voxels, so truncating the non-negative offset
        // position is the floor: no libm call per coordinate.
        let fi = p.x * inv - self.first[0] as f32;
        let fj = p.y * inv - self.first[1] as f32;
        let fk = p.z * inv - self.first[2] as f32;
        if !(fi >= 0.0 && fj >= 0.0 && fk >= 0.0) {
            return false;
        }
        let (i, j, k) = (fi as usize, fj as usize, fk as usize);
        if i >= self.dims[0] || j >= self.dims[1] || k >= self.dims[2] {
            return false;
        }
        let idx = (k * self.dims[1] + j) * self.dims[0] + i;
        let corner = self.corner(i, j, k);
        let frame = self.views.len().saturating_sub(1) as u32;
        let cell = &mut self.cells[idx];
        if cell.count == 0 {
            self.occupied.push(idx as u32);
        }
        cell.sum[0] += p.x - corner[0];
        cell.sum[1] += p.y - corner[1];
        cell.sum[2] += p.z - corner[2];
        cell.count += 1;
        cell.frame = frame;
        true
    }

    /// Number of occupied voxels.
    pub fn len(&self) -> usize {
        self.occupied.len()
    }

    /// Whether no voxel is occupied.
    pub fn is_empty(&self) -> bool {
        self.occupied.is_empty()
    }

    /// Centroids, with the viewpoint of the last frame that saw each.
    pub fn centroids(&self) -> Vec<(P3, P3)> {
        let (nx, ny) = (self.dims[0], self.dims[1]);
        self.occupied
            .iter()
            .map(|&idx| {
                let idx = idx as usize;
                let (i, j, k) = (idx % nx, (idx / nx) % ny, idx / (nx * ny));
                let c = self.cells[idx];
                let n = c.count as f32;
                let v = self
                    .views
                    .get(c.frame as usize)
                    .copied()
                    .unwrap_or([0.0; 3]);
                let o = self.corner(i, j, k);
                (
                    P3::new(
                        o[0] + c.sum[0] / n,
                        o[1] + c.sum[1] / n,
                        o[2] + c.sum[2] / n,
                    ),
                    P3::new(v[0], v[1], v[2]),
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
    fn the_dense_grid_agrees_with_the_hashed_one() {
        let mut rng = 12345u64;
        let mut next = || {
            rng = rng
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (rng >> 40) as f32 / (1u64 << 24) as f32
        };
        let pts: Vec<P3> = (0..20000)
            .map(|_| P3::new(next() * 0.3 - 0.15, next() * 0.3 - 0.15, next() * 0.2))
            .collect();
        let mut dense = DenseVoxelGrid::new([-0.3, -0.3, -0.05], [0.3, 0.3, 0.5], 0.0075);
        dense.begin_frame(&P3::origin());
        for p in &pts {
            assert!(dense.insert(p));
        }
        assert!(!dense.insert(&P3::new(1.0, 0.0, 0.0)));
        let mut a: Vec<P3> = dense.centroids().into_iter().map(|(p, _)| p).collect();
        let mut b = downsample(&pts, 0.0075);
        assert_eq!(a.len(), b.len());
        let key = |p: &P3| ((p.x * 1e5) as i64, (p.y * 1e5) as i64, (p.z * 1e5) as i64);
        a.sort_by_key(key);
        b.sort_by_key(key);
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).norm() < 1e-5, "{x:?} vs {y:?}");
        }
    }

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
