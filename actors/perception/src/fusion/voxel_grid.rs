//! Voxel-grid downsampling: one point per occupied voxel (per side of a
//! thin wall, in fusion's dense grid), at the centroid of the points that
//! fell into it.

use crate::hash::{voxel_key, VoxelMap};
use crate::P3;
use nalgebra::Vector3;

/// Accumulates points into voxels of side `size`; keeps, per voxel, the sum
/// and count (for the centroid). The reference the dense grid is tested
/// against, and [`downsample`]'s grid.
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

    /// Adds `p` to its voxel.
    pub fn insert(&mut self, p: &P3) {
        let cell = self.cells.entry(self.key(p)).or_insert(Cell {
            sum: [0.0; 3],
            count: 0,
        });
        cell.sum[0] += p.x as f64;
        cell.sum[1] += p.y as f64;
        cell.sum[2] += p.z as f64;
        cell.count += 1;
    }

    /// Number of occupied voxels.
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    /// Whether no voxel is occupied.
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// The centroid of each occupied voxel.
    pub fn centroids(&self) -> Vec<P3> {
        self.cells
            .values()
            .map(|c| {
                let n = c.count as f64;
                P3::new(
                    (c.sum[0] / n) as f32,
                    (c.sum[1] / n) as f32,
                    (c.sum[2] / n) as f32,
                )
            })
            .collect()
    }
}

/// A voxel grid over a fixed box, stored densely: adding a point is an index
/// computation and a few additions, no hashing. Fusion uses it for the
/// workspace crop, where it takes every pixel of every frame.
///
/// Each voxel keeps up to two sides (docs/method.md section 5): points whose
/// surface normals face more than [`SIDE_SPLIT_DEG`] apart go to separate
/// accumulators, so the two faces of a wall thinner than a voxel (a glass,
/// a 5 mm bowl) stay two sheets of points, each at its own surface, instead
/// of merging into one sheet between them.
///
/// One camera never sees both faces of a wall, so a voxel's points in one
/// frame all belong to one side: the side is decided, and the normal
/// sampled, at the first point a frame puts in a voxel, not at every pixel.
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
    /// The second sides of the voxels that have one, by `DenseCell::second`.
    seconds: Vec<Side>,
    /// The current frame's number, from 1 (0: none yet).
    frame: u32,
}

/// Normals further apart than this are two sides of a thin wall, not one
/// curved or creased surface: 120 degrees keeps a box's 90 degree edges and
/// corners one side, and splits a wall's faces (180 degrees).
pub const SIDE_SPLIT_DEG: f32 = 120.0;

/// One side of a voxel: point sums relative to the voxel's corner (f32 stays
/// exact enough for thousands of points), the count, and the sum of the unit
/// normals sampled in it (one a frame).
#[derive(Debug, Clone, Copy, Default)]
struct Side {
    sum: [f32; 3],
    normal: [f32; 3],
    count: u32,
}

impl Side {
    fn add(&mut self, d: [f32; 3]) {
        for (s, d) in self.sum.iter_mut().zip(d) {
            *s += d;
        }
        self.count += 1;
    }

    fn add_normal(&mut self, n: &Vector3<f32>) {
        for (s, n) in self.normal.iter_mut().zip(n.iter()) {
            *s += n;
        }
    }

    /// Whether a point of normal `n` belongs to this side: within
    /// [`SIDE_SPLIT_DEG`] of its mean normal (the cosine test is done on the
    /// unnormalised sum, without a square root).
    fn takes(&self, n: &Vector3<f32>) -> bool {
        let m = Vector3::from(self.normal);
        let dot = m.dot(n);
        let cos = SIDE_SPLIT_DEG.to_radians().cos();
        dot >= 0.0 || dot * dot < cos * cos * m.norm_squared()
    }
}

/// One voxel in one 36-byte record, so an insert touches at most two cache
/// lines: its first side, the index of its second in `seconds` (`NO_SECOND`
/// if none), and the last frame that put a point in it with the side that
/// frame's points go to (`SECOND_SIDE` set: the second).
#[derive(Debug, Clone, Copy)]
struct DenseCell {
    first: Side,
    second: u32,
    frame: u32,
}

const NO_SECOND: u32 = u32::MAX;
const SECOND_SIDE: u32 = 1 << 31;

impl DenseVoxelGrid {
    /// Bytes the grid takes per voxel of its box.
    pub const CELL_BYTES: usize = std::mem::size_of::<DenseCell>();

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
                first: Side::default(),
                second: NO_SECOND,
                frame: 0,
            },
        );
        Self {
            size,
            first,
            dims,
            cells,
            occupied: Vec::new(),
            seconds: Vec::new(),
            frame: 0,
        }
    }

    /// Starts a frame: its points' sides are decided afresh.
    pub fn begin_frame(&mut self) {
        // Frame numbers stay below SECOND_SIDE: 2^31 frames is 2 years at 30 Hz.
        self.frame = (self.frame + 1) & !SECOND_SIDE;
    }

    fn corner(&self, i: usize, j: usize, k: usize) -> [f32; 3] {
        [
            (self.first[0] + i as i64) as f32 * self.size,
            (self.first[1] + j as i64) as f32 * self.size,
            (self.first[2] + k as i64) as f32 * self.size,
        ]
    }

    /// Adds `p` of the current frame to the side of its voxel that faces as
    /// its surface does; `normal` gives that surface's unit normal (facing
    /// the camera), asked for at the frame's first point in the voxel only.
    /// Points outside the box are ignored. Returns whether the point was inside.
    #[inline]
    pub fn insert(&mut self, p: &P3, normal: impl FnOnce() -> Vector3<f32>) -> bool {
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
        let o = self.corner(i, j, k);
        let d = [p.x - o[0], p.y - o[1], p.z - o[2]];
        let cell = &mut self.cells[idx];
        if cell.frame & !SECOND_SIDE != self.frame {
            let n = normal();
            if cell.first.count == 0 {
                self.occupied.push(idx as u32);
            }
            if cell.first.count == 0 || cell.first.takes(&n) {
                cell.first.add_normal(&n);
                cell.frame = self.frame;
            } else {
                if cell.second == NO_SECOND {
                    cell.second = self.seconds.len() as u32;
                    self.seconds.push(Side::default());
                }
                self.seconds[cell.second as usize].add_normal(&n);
                cell.frame = self.frame | SECOND_SIDE;
            }
        }
        if cell.frame & SECOND_SIDE == 0 {
            cell.first.add(d);
        } else {
            self.seconds[cell.second as usize].add(d);
        }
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

    /// One point per side of each occupied voxel: the centroid of the side's
    /// points with their mean normal (unit). Voxels in the order they were
    /// first occupied, a voxel's first side before its second.
    pub fn centroids(&self) -> Vec<(P3, Vector3<f32>)> {
        let (nx, ny) = (self.dims[0], self.dims[1]);
        let mut out = Vec::with_capacity(self.occupied.len() + self.seconds.len());
        for &idx in &self.occupied {
            let idx = idx as usize;
            let (i, j, k) = (idx % nx, (idx / nx) % ny, idx / (nx * ny));
            let o = Vector3::from(self.corner(i, j, k));
            let cell = &self.cells[idx];
            let second = (cell.second != NO_SECOND).then(|| &self.seconds[cell.second as usize]);
            for side in std::iter::once(&cell.first).chain(second) {
                let n = side.count as f32;
                let normal = Vector3::from(side.normal);
                out.push((
                    P3::from(o + Vector3::from(side.sum) / n),
                    normal.try_normalize(1e-6).unwrap_or_else(Vector3::z),
                ));
            }
        }
        out
    }
}

/// Downsamples a cloud: one centroid per occupied voxel.
pub fn downsample(points: &[P3], size: f32) -> Vec<P3> {
    let mut grid = VoxelGrid::new(size);
    for p in points {
        grid.insert(p);
    }
    grid.centroids()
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
        // One facing: every voxel keeps one side, as the hashed grid does.
        dense.begin_frame();
        for p in &pts {
            assert!(dense.insert(p, Vector3::z));
        }
        assert!(!dense.insert(&P3::new(1.0, 0.0, 0.0), Vector3::z));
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

    #[test]
    fn a_wall_thinner_than_a_voxel_keeps_both_faces() {
        // A 3 mm wall across x = 2 mm .. 5 mm, inside one 7.5 mm voxel
        // column: its outer face seen from +x, its inner face from -x.
        // Two frames, one from each side.
        let mut grid = DenseVoxelGrid::new([-0.03, -0.03, -0.03], [0.03, 0.03, 0.03], 0.0075);
        for (x, facing) in [(0.005, 1.0), (0.002, -1.0)] {
            grid.begin_frame();
            for a in 0..10 {
                for b in 0..10 {
                    let (y, z) = (a as f32 * 0.0007, b as f32 * 0.0007);
                    grid.insert(&P3::new(x, y, z), || Vector3::new(facing, 0.0, 0.0));
                }
            }
        }
        // A 90 degree crease (the wall's top, facing up) stays with a side.
        grid.begin_frame();
        grid.insert(&P3::new(0.0035, 0.003, 0.0069), Vector3::z);
        let mut sides = grid.centroids();
        assert_eq!(grid.len(), 1, "one voxel");
        assert_eq!(sides.len(), 2, "two sides: {sides:?}");
        sides.sort_by(|a, b| a.0.x.total_cmp(&b.0.x));
        let ((p_in, n_in), (p_out, n_out)) = (sides[0], sides[1]);
        assert!(
            (p_in.x - 0.002).abs() < 2e-4 && (p_out.x - 0.005).abs() < 2e-4,
            "{sides:?}"
        );
        // One normal a frame: the crease's frame counts as much as the
        // outer face's, so that side's mean leans 45 degrees up (a hint of
        // facing; grasp synthesis fits its own normals).
        assert!(n_in.x < -0.99 && n_out.x > 0.7, "{sides:?}");
        // Merged into one, the wall would sit at 3.5 mm, between its faces.
    }
}
