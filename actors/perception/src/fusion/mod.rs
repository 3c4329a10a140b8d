//! Fusion (docs/method.md section 5): world-frame stitching of depth frames, a
//! voxel grid, the table plane by RANSAC, the object crop, and the unexplored
//! region carved by every view.

mod image;
pub mod plane;
pub mod unexplored;
pub mod voxel_grid;

pub use plane::Plane;

use crate::P3;
use image::Image;
use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};
use voxel_grid::DenseVoxelGrid;

/// Why a frame could not be fused. The first three mean the frame itself is
/// invalid (another copy of it may be fine); the last two are what a valid
/// frame of this scene gives, every time.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FusionError {
    /// The depth image's length does not match its width and height.
    #[error("depth image has {got} pixels, {width}x{height} needs {}", *width as usize * *height as usize)]
    PixelCount {
        /// Pixels received.
        got: usize,
        /// Declared width.
        width: u32,
        /// Declared height.
        height: u32,
    },
    /// A depth is not finite or negative.
    #[error("depth pixel {pixel} is {depth_m}: not a finite non-negative depth")]
    BadDepth {
        /// The pixel's index, row-major.
        pixel: usize,
        /// Its depth.
        depth_m: f32,
    },
    /// The focal lengths cannot be used.
    #[error("focal lengths fx {fx} fy {fy} must be positive")]
    BadFocalLength {
        /// Horizontal focal length, pixels.
        fx: f32,
        /// Vertical focal length, pixels.
        fy: f32,
    },
    /// No plane within the tilt limit was found among the workspace's voxels.
    #[error("no table plane: too few points in the workspace ({voxels} voxels)")]
    NoTablePlane {
        /// Occupied voxels in the workspace.
        voxels: usize,
    },
    /// The first view shows nothing above the table.
    #[error("the first view shows no object above the table")]
    NoObject,
}

/// The memory the dense voxel grid may take: 256 MiB, about 8 million
/// 32-byte voxels (the default 7.5 mm grid takes 7.8 MB).
pub const GRID_BUDGET_BYTES: f64 = 256.0 * 1024.0 * 1024.0;

/// The unexplored points the unexplored box may hold (the default holds 37 thousand).
pub const MAX_UNEXPLORED_POINTS: f64 = 4_000_000.0;

impl FusionError {
    /// Whether the frame itself was invalid (as opposed to a valid frame of
    /// a scene without a table plane or object).
    pub fn invalid_frame(&self) -> bool {
        matches!(
            self,
            FusionError::PixelCount { .. }
                | FusionError::BadDepth { .. }
                | FusionError::BadFocalLength { .. }
        )
    }
}

/// Fusion settings; defaults are docs/method.md's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FusionConfig {
    /// Voxel side of the fused grid, and spacing of the unexplored points, metres (default 7.5 mm).
    pub voxel_size_m: f32,
    /// RANSAC inlier band (half-width) of the table plane.
    pub plane_band_m: f32,
    /// RANSAC hypotheses for the table plane (default 100; 0 never finds one).
    pub plane_iterations: usize,
    /// The table's normal is within this of world up.
    pub plane_max_tilt_deg: f32,
    /// Workspace crop: a box centred on `crop_centre_m` (x, y) on the table,
    /// `crop_half_m` to each side and `crop_height_m` above the table.
    pub crop_centre_m: [f32; 2],
    /// Half side of the crop box in x and y, metres (default 0.2).
    pub crop_half_m: f32,
    /// Height of the crop box above the table, metres (default 0.4).
    pub crop_height_m: f32,
    /// Object points lie at least this far above the plane.
    pub object_min_height_m: f32,
    /// Size of the unexplored box (x, y, z), resting on the table.
    pub unexplored_box_m: [f32; 3],
}

impl Default for FusionConfig {
    fn default() -> Self {
        Self {
            voxel_size_m: 0.0075,
            plane_band_m: 0.005,
            plane_iterations: 100,
            plane_max_tilt_deg: 20.0,
            crop_centre_m: [0.0, 0.0],
            crop_half_m: 0.2,
            crop_height_m: 0.4,
            object_min_height_m: 0.005,
            unexplored_box_m: [0.25, 0.25, 0.25],
        }
    }
}

/// One depth frame as fusion reads it: an organised z-depth image (0 = no
/// return), the pinhole intrinsics and the camera pose at capture.
#[derive(Debug, Clone, Copy)]
pub struct DepthView<'a> {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Horizontal focal length, pixels.
    pub fx: f32,
    /// Vertical focal length, pixels.
    pub fy: f32,
    /// Principal point column, pixels (pixel u's centre is at u + 0.5).
    pub cx: f32,
    /// Principal point row, pixels (pixel v's centre is at v + 0.5).
    pub cy: f32,
    /// z-depth of each pixel, metres, row-major, `width * height` of them; 0 is no return.
    pub depth: &'a [f32],
    /// Camera frame (x right, y down, z forward) into world.
    pub camera_pose: Isometry3<f64>,
    /// The camera's nearest range, metres: an unexplored point nearer than it is not carved.
    pub min_range_m: f32,
    /// The camera's farthest range, metres: an unexplored point farther than it is not carved.
    pub max_range_m: f32,
}

/// What fusion hands to grasp synthesis and the encoder.
#[derive(Debug, Clone, PartialEq)]
pub struct FusionOutput {
    /// Object points: voxel centroids (one per side of a thin wall) more than `object_min_height_m` above the plane, world frame.
    pub object: Vec<P3>,
    /// For each object point, the unit normal of its surface, facing the
    /// cameras that saw it (the mean of its pixels' normals).
    pub object_normals: Vec<Vector3<f32>>,
    /// Table points: voxel centroids within `plane_band_m` of the plane, world frame.
    pub table: Vec<P3>,
    /// The table plane, refitted after every frame.
    pub plane: Plane,
    /// Unexplored points that no view has shown free or on a surface yet, world frame.
    pub unexplored: Vec<P3>,
    /// Centroid of the object points of the first view: the viewsphere's centre.
    pub first_centroid: P3,
    /// Frames fused in the episode so far, this one included.
    pub frames: usize,
    /// Side of the voxels the cloud was fused on, metres.
    pub voxel_size_m: f32,
}

impl FusionOutput {
    /// For tests: `object` (normals up) and `unexplored` above a level
    /// table at z = 0, fused on 7.5 mm voxels from one frame.
    #[cfg(test)]
    pub(crate) fn of(object: Vec<P3>, unexplored: Vec<P3>) -> FusionOutput {
        FusionOutput {
            object_normals: vec![Vector3::z(); object.len()],
            voxel_size_m: 0.0075,
            object,
            table: Vec::new(),
            plane: Plane {
                normal: [0.0, 0.0, 1.0],
                d: 0.0,
            },
            unexplored,
            first_centroid: Point3::origin(),
            frames: 1,
        }
    }
}

/// An episode's fusion state.
#[derive(Debug, Clone)]
pub struct Fusion {
    /// The settings it fuses with.
    pub config: FusionConfig,
    grid: DenseVoxelGrid,
    unexplored: Vec<P3>,
    plane: Option<Plane>,
    first_centroid: Option<P3>,
    frames: usize,
}

impl Fusion {
    /// An empty episode's fusion: no frame yet, the crop's voxel grid allocated.
    pub fn new(config: FusionConfig) -> Self {
        let (cx, cy, h) = (
            config.crop_centre_m[0],
            config.crop_centre_m[1],
            config.crop_half_m,
        );
        Self {
            // The crop box: the table may sit a little off z = 0, so reach below it.
            grid: DenseVoxelGrid::new(
                [cx - h, cy - h, -0.1],
                [cx + h, cy + h, config.crop_height_m + 0.1],
                config.voxel_size_m,
            ),
            config,
            unexplored: Vec::new(),
            plane: None,
            first_centroid: None,
            frames: 0,
        }
    }

    /// Validates a frame before use: sizes agree and depths are finite.
    pub fn check(view: &DepthView) -> Result<(), FusionError> {
        let n = view.width as usize * view.height as usize;
        if view.depth.len() != n {
            return Err(FusionError::PixelCount {
                got: view.depth.len(),
                width: view.width,
                height: view.height,
            });
        }
        if let Some(i) = view.depth.iter().position(|d| !d.is_finite() || *d < 0.0) {
            return Err(FusionError::BadDepth {
                pixel: i,
                depth_m: view.depth[i],
            });
        }
        if !(view.fx > 0.0 && view.fy > 0.0 && view.fx.is_finite() && view.fy.is_finite()) {
            return Err(FusionError::BadFocalLength {
                fx: view.fx,
                fy: view.fy,
            });
        }
        Ok(())
    }

    /// The depths along the optical axis between which a pixel can land in
    /// the crop box. Depth is linear in the world point, so a pixel deeper or
    /// shallower than every corner of the box cannot: it is skipped before
    /// the transform (the far table and floor).
    fn crop_depths(&self, inverse: &Isometry3<f32>) -> (f32, f32) {
        let c = &self.config;
        let (bx, by, h) = (c.crop_centre_m[0], c.crop_centre_m[1], c.crop_half_m);
        let (mut dmin, mut dmax) = (f32::MAX, f32::MIN);
        for corner in 0..8 {
            let q = inverse
                * Point3::new(
                    if corner & 1 == 0 { bx - h } else { bx + h },
                    if corner & 2 == 0 { by - h } else { by + h },
                    if corner & 4 == 0 {
                        -0.1
                    } else {
                        c.crop_height_m + 0.1
                    },
                );
            dmin = dmin.min(q.z);
            dmax = dmax.max(q.z);
        }
        (dmin, dmax)
    }

    /// Fuses one frame; returns the fused state after it.
    pub fn add(&mut self, view: &DepthView) -> Result<FusionOutput, FusionError> {
        Self::check(view)?;
        let pose = view.camera_pose.cast::<f32>();
        let inverse = pose.inverse();
        let c = &self.config;
        // Once the table is known, only what lies above it (and a little
        // below, for the plane fit) is kept.
        let (zlo, zhi) = match self.plane {
            Some(p) => (-p.d - 0.05, -p.d + c.crop_height_m),
            None => (f32::MIN, f32::MAX),
        };
        // p = z * R (rx, ry, 1) + t: per row R (0, ry, 1) is fixed, so a
        // pixel costs six multiply-adds.
        let r = pose.rotation.to_rotation_matrix().into_inner();
        let (c0, c1, c2) = (
            r.column(0).into_owned(),
            r.column(1).into_owned(),
            r.column(2).into_owned(),
        );
        let t = pose.translation.vector;
        let (dmin, dmax) = self.crop_depths(&inverse);
        let image = Image::new(view);
        self.grid.begin_frame();
        for v in 0..image.height {
            let row_dir = c1 * image.ry[v] + c2;
            let row = image.row(v);
            for (u, &z) in row.iter().enumerate() {
                if z <= 0.0 || z < dmin || z > dmax {
                    continue;
                }
                let p = Point3::from((c0 * image.rx[u] + row_dir) * z + t);
                if p.z < zlo || p.z > zhi {
                    continue;
                }
                // The grid is the workspace crop: it ignores what falls outside.
                self.grid.insert(&p, || r * image.normal(u, v));
            }
        }
        self.frames += 1;
        let cells = self.grid.centroids();
        let points: Vec<P3> = cells.iter().map(|(p, _)| *p).collect();
        let plane = plane::ransac(
            &points,
            c.plane_band_m,
            c.plane_iterations,
            &Vector3::z(),
            c.plane_max_tilt_deg,
            7,
        )
        .ok_or(FusionError::NoTablePlane {
            voxels: points.len(),
        })?;
        self.plane = Some(plane);
        let mut object = Vec::new();
        let mut object_normals = Vec::new();
        let mut table = Vec::new();
        for (p, normal) in &cells {
            let h = plane.height(p);
            if h.abs() <= c.plane_band_m {
                table.push(*p);
            } else if h > c.object_min_height_m && h <= c.crop_height_m {
                object.push(*p);
                object_normals.push(*normal);
            }
        }
        if self.first_centroid.is_none() {
            if object.is_empty() {
                return Err(FusionError::NoObject);
            }
            let centroid = P3::from(
                object.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / object.len() as f32,
            );
            self.first_centroid = Some(centroid);
            self.unexplored =
                unexplored::fill(&centroid, &plane, c.unexplored_box_m, c.voxel_size_m);
        }
        let tol = c.voxel_size_m;
        self.unexplored
            .retain(|p| !unexplored::seen(view, &inverse, p, tol));
        Ok(FusionOutput {
            object,
            object_normals,
            table,
            plane,
            unexplored: self.unexplored.clone(),
            first_centroid: self.first_centroid.unwrap_or_else(P3::origin),
            frames: self.frames,
            voxel_size_m: c.voxel_size_m,
        })
    }
}

#[cfg(test)]
mod config_tests {
    use super::*;

    #[test]
    fn the_defaults_pass_and_each_unusable_setting_is_refused_by_name() {
        assert!(FusionConfig::default().validate().is_ok());
        let with = |f: fn(&mut FusionConfig)| {
            let mut c = FusionConfig::default();
            f(&mut c);
            c.validate().unwrap_err().to_string()
        };
        // 10 micrometre voxels used to allocate petabytes; zero or below was accepted.
        let tiny = with(|c| c.voxel_size_m = 0.00001);
        assert!(
            tiny.contains("voxel_size_m = 0.00001:") && tiny.contains("0.0005 to 0.1"),
            "{tiny}"
        );
        // The bounds are the f32 values they name: 0.1 itself passes the
        // range (an f32 0.1 is 0.10000000149 as f64, which was refused).
        let coarse = FusionConfig {
            voxel_size_m: 0.1,
            ..Default::default()
        };
        assert!(coarse.validate().is_ok());
        assert!(with(|c| c.voxel_size_m = 0.0).contains("voxel_size_m"));
        assert!(with(|c| c.voxel_size_m = -1.0).contains("voxel_size_m"));
        assert!(with(|c| c.voxel_size_m = f32::NAN).contains("voxel_size_m"));
        // Within its own range, but too fine for the crop's memory budget.
        let crop = with(|c| {
            c.voxel_size_m = 0.001;
            c.crop_half_m = 1.0;
        });
        assert!(crop.contains("GiB of its 0.25 GiB budget"), "{crop}");
        assert!(with(|c| c.crop_half_m = 0.0).contains("crop_half_m"));
        assert!(with(|c| c.plane_iterations = 1 << 30).contains("plane_iterations"));
    }
}
