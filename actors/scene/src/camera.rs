//! The eye-in-hand depth camera (docs/method.md section 4): a pinhole model that
//! casts one ray per pixel against the table and the object.
//!
//! Each pixel's depth is the exact intersection of that pixel's ray with the
//! nearest surface. To find which triangle a ray hits first without walking a
//! BVH per pixel, the object's triangles are first projected into the image
//! (a visibility pass: a triangle can only be hit by the rays whose pixel
//! centres fall inside its projection); the depth itself is then the ray's
//! intersection with that triangle's plane. The table is a plane, intersected
//! analytically. [`Renderer::render_reference`] does the same with parry's
//! ray casts against a BVH, pixel by pixel: the tests hold the two to each
//! other, and the fast path falls back to it when a triangle comes closer to
//! the camera than its near limit (where projection breaks down).

use crate::convert;
use crate::error::SceneError;
use crate::mesh::Mesh;
use crate::rng::Rng;
use nalgebra::{Isometry3, Point3, Vector3};
use parry3d::query::{Ray, RayCast};
use parry3d::shape::TriMesh;
use serde::{Deserialize, Serialize};
use vantage_schemas::Point;

/// Depth noise: Kinect-like, standard deviation `a + b (z - z0)^2` metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NoiseModel {
    /// Whether depths get noise; off by default (exact depths).
    pub enabled: bool,
    /// Constant term a of the standard deviation, metres (default 1.2 mm).
    pub a_m: f32,
    /// Quadratic coefficient b, per metre: b (z - z0)^2 metres are added to a (default 0.0019).
    pub b_per_m: f32,
    /// Depth z0 of the smallest deviation (a), metres (default 0.4).
    pub z0_m: f32,
}

impl Default for NoiseModel {
    fn default() -> Self {
        // Nguyen, Izadi, Lovell (2012), axial noise of a Kinect v1.
        Self {
            enabled: false,
            a_m: 0.0012,
            b_per_m: 0.0019,
            z0_m: 0.4,
        }
    }
}

/// Camera settings; defaults are docs/method.md's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraConfig {
    /// Image width in pixels, 1 to 8192 (default 640).
    pub width: u32,
    /// Image height in pixels, 1 to 8192 (default 480).
    pub height: u32,
    /// Horizontal field of view, degrees in (1, 170) (default 58).
    pub hfov_deg: f32,
    /// Vertical field of view, degrees in (1, 170) (default 45).
    pub vfov_deg: f32,
    /// Nearest depth returned, metres (default 0.2); nearer surfaces give no return (0).
    pub min_range_m: f32,
    /// Farthest depth returned, metres (default 3.0); farther surfaces give no return (0).
    pub max_range_m: f32,
    /// Depth noise (off by default).
    pub noise: NoiseModel,
}

impl Default for CameraConfig {
    fn default() -> Self {
        Self {
            width: 640,
            height: 480,
            hfov_deg: 58.0,
            vfov_deg: 45.0,
            min_range_m: 0.2,
            max_range_m: 3.0,
            noise: NoiseModel::default(),
        }
    }
}

impl CameraConfig {
    /// Checks that the configuration describes a usable depth camera.
    pub fn validate(&self) -> Result<(), SceneError> {
        let bad = |field, value: String, rule| Err(SceneError::Camera { field, value, rule });
        for (field, n) in [("width", self.width), ("height", self.height)] {
            if n == 0 || n > 8192 {
                return bad(field, n.to_string(), "must be 1 to 8192 pixels");
            }
        }
        for (field, v) in [("hfov_deg", self.hfov_deg), ("vfov_deg", self.vfov_deg)] {
            if !(v.is_finite() && v > 1.0 && v < 170.0) {
                return bad(field, v.to_string(), "must be in (1, 170) degrees");
            }
        }
        if !(self.min_range_m > 0.0 && self.max_range_m > self.min_range_m) {
            let range = format!("[{}, {}] m", self.min_range_m, self.max_range_m);
            return bad("range", range, "must satisfy 0 < min_range_m < max_range_m");
        }
        Ok(())
    }

    /// Focal lengths and principal point in pixels.
    pub fn intrinsics(&self) -> Intrinsics {
        let fx = self.width as f32 / 2.0 / (self.hfov_deg.to_radians() / 2.0).tan();
        let fy = self.height as f32 / 2.0 / (self.vfov_deg.to_radians() / 2.0).tan();
        Intrinsics {
            fx,
            fy,
            cx: self.width as f32 / 2.0,
            cy: self.height as f32 / 2.0,
        }
    }
}

/// Pinhole intrinsics in pixels (pixel u's centre is at u + 0.5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    /// Horizontal focal length, pixels.
    pub fx: f32,
    /// Vertical focal length, pixels.
    pub fy: f32,
    /// Principal point column, pixels (width / 2).
    pub cx: f32,
    /// Principal point row, pixels (height / 2).
    pub cy: f32,
}

/// The table: its top is the plane z = `top_z_m`, a rectangle centred on the
/// world origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Table {
    /// Half the table's extent along world x, metres (default 0.6).
    pub half_x_m: f32,
    /// Half the table's extent along world y, metres (default 0.6).
    pub half_y_m: f32,
    /// Height of the table top (world z), metres (default 0).
    pub top_z_m: f32,
}

impl Default for Table {
    fn default() -> Self {
        Self {
            half_x_m: 0.6,
            half_y_m: 0.6,
            top_z_m: 0.0,
        }
    }
}

/// What the camera sees: the table and the object mesh in the world frame.
pub struct Scene {
    /// The table, intersected analytically.
    pub table: Table,
    /// The object mesh, world frame.
    pub object: Mesh,
    /// The same mesh with parry's BVH, for reference ray casts.
    bvh: Option<TriMesh>,
}

impl Scene {
    /// The scene of `table` and `object` (world frame); an invalid mesh is refused.
    pub fn new(table: Table, object: Mesh) -> Result<Self, SceneError> {
        object.validate("scene object")?;
        Ok(Self {
            table,
            object,
            bvh: None,
        })
    }

    fn bvh(&mut self) -> Result<&TriMesh, SceneError> {
        let bvh = match self.bvh.take() {
            Some(built) => built,
            None => {
                let vertices = self
                    .object
                    .vertices
                    .iter()
                    .map(convert::point_to_glam)
                    .collect();
                TriMesh::new(vertices, self.object.triangles.clone())?
            }
        };
        Ok(self.bvh.insert(bvh))
    }
}

/// One depth frame: organised, row-major, `width * height` pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthFrame {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// z-depth in metres along the optical axis; 0 where there is no return.
    pub depth_m: Vec<f32>,
    /// Camera frame into world frame at capture.
    pub camera_pose: Isometry3<f64>,
}

impl DepthFrame {
    /// Camera-frame points, one per pixel (all-zero where there is no return).
    pub fn points(&self, intr: &Intrinsics) -> Vec<Point> {
        let mut out = Vec::with_capacity(self.depth_m.len());
        for v in 0..self.height {
            let y = (v as f32 + 0.5 - intr.cy) / intr.fy;
            for u in 0..self.width {
                let z = self.depth_m[(v * self.width + u) as usize];
                let x = (u as f32 + 0.5 - intr.cx) / intr.fx;
                out.push(Point::new(x * z, y * z, z));
            }
        }
        out
    }

    /// World-frame points of the pixels with a return.
    pub fn world_points(&self, intr: &Intrinsics) -> Vec<Point3<f32>> {
        let pose = self.camera_pose.cast::<f32>();
        self.points(intr)
            .into_iter()
            .filter(|p| p.z > 0.0)
            .map(|p| pose * Point3::new(p.x, p.y, p.z))
            .collect()
    }

    /// Number of pixels with a return (depth > 0).
    pub fn valid_count(&self) -> usize {
        self.depth_m.iter().filter(|&&d| d > 0.0).count()
    }
}

/// Renders depth frames; keeps its buffers between frames.
pub struct Renderer {
    /// The camera settings it renders with (validated).
    pub config: CameraConfig,
    intr: Intrinsics,
    /// Per-pixel ray direction in the camera frame, scaled so that z = 1.
    rays: Vec<Vector3<f32>>,
    cam_vertices: Vec<Point3<f32>>,
}

/// Vertices closer than this along the optical axis make projection unsafe.
const NEAR_CLIP_M: f32 = 0.01;

impl Renderer {
    /// A renderer for `config`, with its per-pixel rays; an invalid configuration is refused.
    pub fn new(config: CameraConfig) -> Result<Self, SceneError> {
        config.validate()?;
        let intr = config.intrinsics();
        let mut rays = Vec::with_capacity((config.width * config.height) as usize);
        for v in 0..config.height {
            for u in 0..config.width {
                rays.push(Vector3::new(
                    (u as f32 + 0.5 - intr.cx) / intr.fx,
                    (v as f32 + 0.5 - intr.cy) / intr.fy,
                    1.0,
                ));
            }
        }
        Ok(Self {
            config,
            intr,
            rays,
            cam_vertices: Vec::new(),
        })
    }

    /// The pinhole intrinsics of `config`.
    pub fn intrinsics(&self) -> Intrinsics {
        self.intr
    }

    /// Renders the scene from `camera_pose` (camera frame into world).
    /// `noise` supplies the depth noise when the model is enabled.
    pub fn render(
        &mut self,
        scene: &mut Scene,
        camera_pose: &Isometry3<f64>,
        noise: &mut Rng,
    ) -> Result<DepthFrame, SceneError> {
        let (w, h) = (self.config.width as usize, self.config.height as usize);
        let mut depth = vec![f32::INFINITY; w * h];
        let cam = camera_pose.cast::<f32>();
        let inv = cam.inverse();
        self.cam_vertices.clear();
        self.cam_vertices
            .extend(scene.object.vertices.iter().map(|p| inv * p));
        if self.cam_vertices.iter().any(|p| p.z < NEAR_CLIP_M) {
            // Part of the object is at or behind the camera: ray-cast it.
            self.object_by_bvh(scene, camera_pose, &mut depth)?;
        } else {
            self.object_by_projection(&scene.object.triangles, &mut depth);
        }
        self.table(&scene.table, &cam, &mut depth);
        self.finish(depth, camera_pose, noise)
    }

    /// The reference: parry's ray cast against the object's BVH for every
    /// pixel, and the analytic table. Slow; for tests and the near-field case.
    pub fn render_reference(
        &mut self,
        scene: &mut Scene,
        camera_pose: &Isometry3<f64>,
    ) -> Result<DepthFrame, SceneError> {
        let (w, h) = (self.config.width as usize, self.config.height as usize);
        let mut depth = vec![f32::INFINITY; w * h];
        self.object_by_bvh(scene, camera_pose, &mut depth)?;
        self.table(&scene.table, &camera_pose.cast::<f32>(), &mut depth);
        self.finish(depth, camera_pose, &mut Rng::new(0))
    }

    fn object_by_bvh(
        &self,
        scene: &mut Scene,
        camera_pose: &Isometry3<f64>,
        depth: &mut [f32],
    ) -> Result<(), SceneError> {
        let cam = camera_pose.cast::<f32>();
        let origin = convert::point_to_glam(&Point3::from(cam.translation.vector));
        let max = self.config.max_range_m * 2.0;
        let bvh = scene.bvh()?;
        for (i, d) in self.rays.iter().enumerate() {
            // The direction has z = 1 in the camera frame, so the ray parameter is the z-depth.
            let ray = Ray::new(origin, convert::vec_to_glam(&(cam.rotation * d)));
            if let Some(t) = bvh.cast_local_ray(&ray, max, true) {
                depth[i] = depth[i].min(t);
            }
        }
        Ok(())
    }

    fn object_by_projection(&self, triangles: &[[u32; 3]], depth: &mut [f32]) {
        let (w, h) = (self.config.width as i32, self.config.height as i32);
        let Intrinsics { fx, fy, cx, cy } = self.intr;
        for t in triangles {
            let [a, b, c] = t.map(|i| self.cam_vertices[i as usize]);
            let n = (b - a).cross(&(c - a));
            let plane = n.dot(&a.coords);
            if plane.abs() < 1e-12 {
                // Degenerate, or seen exactly edge-on: no ray hits its interior.
                continue;
            }
            let project = |p: &Point3<f32>| (fx * p.x / p.z + cx, fy * p.y / p.z + cy);
            let (pa, pb, pc) = (project(&a), project(&b), project(&c));
            let area = (pb.0 - pa.0) * (pc.1 - pa.1) - (pb.1 - pa.1) * (pc.0 - pa.0);
            if area.abs() < 1e-12 {
                continue;
            }
            let min_u = (pa.0.min(pb.0).min(pc.0) - 0.5).floor().max(0.0) as i32;
            let max_u = ((pa.0.max(pb.0).max(pc.0) - 0.5).ceil() as i32).min(w - 1);
            let min_v = (pa.1.min(pb.1).min(pc.1) - 0.5).floor().max(0.0) as i32;
            let max_v = ((pa.1.max(pb.1).max(pc.1) - 0.5).ceil() as i32).min(h - 1);
            if min_u > max_u || min_v > max_v {
                continue;
            }
            let s = area.signum();
            // Edge functions, made non-negative inside whatever the winding;
            // a small tolerance keeps shared edges watertight (the depth test
            // resolves the overlap).
            let edge = |p: (f32, f32), q: (f32, f32), x: f32, y: f32| {
                s * ((q.0 - p.0) * (y - p.1) - (q.1 - p.1) * (x - p.0))
            };
            let tol = -1e-4 * area.abs();
            let verts = [pa, pb, pc];
            for v in min_v..=max_v {
                let y = v as f32 + 0.5;
                // The row's span inside the triangle, from the edges that cross
                // it: thin, long triangles (a cylinder's sides) then cost their
                // area, not their bounding box.
                let (mut lo, mut hi) = (f32::MAX, f32::MIN);
                for k in 0..3 {
                    let (p, q) = (verts[k], verts[(k + 1) % 3]);
                    if (p.1 - y) * (q.1 - y) <= 0.0 {
                        let x = if (q.1 - p.1).abs() < 1e-12 {
                            lo = lo.min(p.0.min(q.0));
                            p.0.max(q.0)
                        } else {
                            p.0 + (y - p.1) / (q.1 - p.1) * (q.0 - p.0)
                        };
                        lo = lo.min(x);
                        hi = hi.max(x);
                    }
                }
                if lo > hi {
                    continue;
                }
                // One pixel of margin either side; the edge test decides.
                let u0 = ((lo - 0.5).floor() as i32 - 1).max(min_u);
                let u1 = ((hi - 0.5).ceil() as i32 + 1).min(max_u);
                let row = (v * w) as usize;
                for u in u0..=u1 {
                    let x = u as f32 + 0.5;
                    if edge(pa, pb, x, y) < tol
                        || edge(pb, pc, x, y) < tol
                        || edge(pc, pa, x, y) < tol
                    {
                        continue;
                    }
                    let i = row + u as usize;
                    let dn = n.dot(&self.rays[i]);
                    if dn.abs() < 1e-12 {
                        continue;
                    }
                    let z = plane / dn;
                    if z > 0.0 && z < depth[i] {
                        depth[i] = z;
                    }
                }
            }
        }
    }

    fn table(&self, table: &Table, cam: &Isometry3<f32>, depth: &mut [f32]) {
        // In the camera frame the ray of pixel i is s * d_i; its world height
        // is s * (R d_i).z + t.z, zero at the table top.
        let r = cam.rotation.to_rotation_matrix();
        let up = r.matrix().row(2).transpose(); // (R d).z = up . d
        let rx = r.matrix().row(0).transpose();
        let ry = r.matrix().row(1).transpose();
        let t = cam.translation.vector;
        let height = t.z - table.top_z_m;
        for (i, d) in self.rays.iter().enumerate() {
            let dz = up.dot(d);
            if dz >= -1e-9 {
                continue; // looking level or up: never meets the table top
            }
            let s = -height / dz;
            if s <= 0.0 || s >= depth[i] {
                continue;
            }
            let x = s * rx.dot(d) + t.x;
            let y = s * ry.dot(d) + t.y;
            if x.abs() <= table.half_x_m && y.abs() <= table.half_y_m {
                depth[i] = s;
            }
        }
    }

    fn finish(
        &self,
        mut depth: Vec<f32>,
        camera_pose: &Isometry3<f64>,
        noise: &mut Rng,
    ) -> Result<DepthFrame, SceneError> {
        let (lo, hi) = (self.config.min_range_m, self.config.max_range_m);
        let model = self.config.noise;
        for z in depth.iter_mut() {
            if !(*z >= lo && *z <= hi) {
                *z = 0.0;
                continue;
            }
            if model.enabled {
                let sigma = model.a_m + model.b_per_m * (*z - model.z0_m).powi(2);
                *z = (*z + sigma * noise.normal() as f32).max(lo);
            }
        }
        Ok(DepthFrame {
            width: self.config.width,
            height: self.config.height,
            depth_m: depth,
            camera_pose: *camera_pose,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::viewsphere::{View, Viewsphere, ViewsphereConfig};

    fn cube_scene(half: f32, centre: Vector3<f32>) -> Scene {
        let mesh = Mesh::cuboid(Vector3::new(half, half, half))
            .transformed(&Isometry3::translation(centre.x, centre.y, centre.z));
        Scene::new(Table::default(), mesh).unwrap()
    }

    #[test]
    fn a_box_straight_below_gives_the_analytic_depths() {
        // Camera 0.6 m above the table looking straight down at a 10 cm cube:
        // its top face is 0.5 m away, the table 0.6 m.
        let mut scene = cube_scene(0.05, Vector3::new(0.0, 0.0, 0.05));
        let pose = Isometry3::face_towards(
            &Point3::new(0.0, 0.0, 0.6),
            &Point3::origin(),
            &Vector3::y(),
        );
        let mut r = Renderer::new(CameraConfig::default()).unwrap();
        let frame = r.render(&mut scene, &pose, &mut Rng::new(0)).unwrap();
        let intr = r.intrinsics();
        let (w, h) = (frame.width as usize, frame.height as usize);
        let centre = frame.depth_m[h / 2 * w + w / 2];
        assert!((centre - 0.5).abs() < 1e-3, "{centre}");
        let corner = frame.depth_m[5 * w + 5];
        assert!((corner - 0.6).abs() < 1e-3, "{corner}");
        // Every pixel is either the cube top (0.5) or the table (0.6), and
        // back-projected points lie on those surfaces.
        for (i, p) in frame.points(&intr).iter().enumerate() {
            let z = frame.depth_m[i];
            assert!(
                (z - 0.5).abs() < 1e-3 || (z - 0.6).abs() < 1e-3,
                "pixel {i}: {z}"
            );
            let world = pose.cast::<f32>() * Point3::new(p.x, p.y, p.z);
            if (z - 0.5).abs() < 1e-3 {
                assert!(
                    (world.z - 0.1).abs() < 1e-3
                        && world.x.abs() <= 0.0501
                        && world.y.abs() <= 0.0501
                );
            } else {
                assert!(world.z.abs() < 1e-3);
                assert!(
                    world.x.abs() >= 0.049 || world.y.abs() >= 0.049,
                    "table seen through the cube at {world:?}"
                );
            }
        }
    }

    #[test]
    fn an_oblique_view_matches_parrys_ray_cast_and_lies_on_the_surface() {
        let centre = Vector3::new(0.02, -0.01, 0.04);
        let mut scene = cube_scene(0.04, centre);
        let vs = Viewsphere::new(Point3::new(0.02, -0.01, 0.04), ViewsphereConfig::default());
        let mut r = Renderer::new(CameraConfig::default()).unwrap();
        let intr = r.intrinsics();
        for (theta, phi) in [(0.3, 40.0f64), (2.0, 70.0), (-1.2, 15.0)] {
            let pose = vs.camera_pose(&View {
                theta_rad: theta,
                phi_rad: phi.to_radians(),
            });
            let fast = r.render(&mut scene, &pose, &mut Rng::new(0)).unwrap();
            let slow = r.render_reference(&mut scene, &pose).unwrap();
            let mut differ = 0;
            for (a, b) in fast.depth_m.iter().zip(&slow.depth_m) {
                if (a - b).abs() > 1e-3 {
                    differ += 1;
                }
            }
            // Only pixels whose centre lies exactly on a silhouette edge may differ.
            assert!(
                differ <= 20,
                "{differ} pixels differ at theta {theta}, phi {phi}"
            );
            let world = fast.world_points(&intr);
            assert!(world.len() > 100_000);
            for p in world {
                let local = p.coords - centre;
                let on_box = local.abs().max() - 0.04;
                let on_table = p.z.abs();
                assert!(
                    on_box.abs() < 1e-3 || on_table < 1e-3,
                    "{p:?} is on no surface"
                );
            }
        }
    }

    #[test]
    fn range_limits_and_noise() {
        let mut scene = cube_scene(0.05, Vector3::new(0.0, 0.0, 0.05));
        // Closer than the minimum range: the cube top vanishes (no return).
        let pose = Isometry3::face_towards(
            &Point3::new(0.0, 0.0, 0.25),
            &Point3::origin(),
            &Vector3::y(),
        );
        let mut r = Renderer::new(CameraConfig::default()).unwrap();
        let f = r.render(&mut scene, &pose, &mut Rng::new(0)).unwrap();
        let (w, h) = (f.width as usize, f.height as usize);
        assert_eq!(f.depth_m[h / 2 * w + w / 2], 0.0);
        let mut cfg = CameraConfig::default();
        cfg.noise.enabled = true;
        let mut r = Renderer::new(cfg).unwrap();
        let pose = Isometry3::face_towards(
            &Point3::new(0.0, 0.0, 1.0),
            &Point3::origin(),
            &Vector3::y(),
        );
        let f = r.render(&mut scene, &pose, &mut Rng::new(4)).unwrap();
        let table: Vec<f32> = f.depth_m[..w * 20].to_vec();
        let mean = table.iter().sum::<f32>() / table.len() as f32;
        let sd =
            (table.iter().map(|z| (z - mean).powi(2)).sum::<f32>() / table.len() as f32).sqrt();
        // The table is 1 m away: sigma = 0.0012 + 0.0019 * 0.6^2 = 1.88 mm.
        assert!((mean - 1.0).abs() < 2e-4, "{mean}");
        assert!((sd - 0.00188).abs() < 0.0002, "{sd}");
        assert!(CameraConfig {
            width: 0,
            ..Default::default()
        }
        .validate()
        .is_err());
    }
}
