//! A depth frame as rays and surface normals in the camera frame.

use super::DepthView;
use nalgebra::Vector3;

/// Neighbouring pixels further apart in depth than this share of the depth
/// lie on two surfaces (an edge, a silhouette), not one: 1 cm at 0.5 m,
/// which still passes a surface seen at 85 degrees to its normal.
const JUMP_PER_M: f32 = 0.02;

/// An organised depth image with each column's and row's ray slope.
pub(crate) struct Image<'a> {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// (u + 0.5 - cx) / fx of each column.
    pub rx: Vec<f32>,
    /// (v + 0.5 - cy) / fy of each row.
    pub ry: Vec<f32>,
    depth: &'a [f32],
}

impl<'a> Image<'a> {
    /// The rays of a frame whose sizes [`super::Fusion::check`] has checked.
    pub fn new(view: &DepthView<'a>) -> Self {
        let (width, height) = (view.width as usize, view.height as usize);
        Self {
            width,
            height,
            rx: (0..width)
                .map(|u| (u as f32 + 0.5 - view.cx) / view.fx)
                .collect(),
            ry: (0..height)
                .map(|v| (v as f32 + 0.5 - view.cy) / view.fy)
                .collect(),
            depth: view.depth,
        }
    }

    /// Depths of row `v`.
    pub fn row(&self, v: usize) -> &'a [f32] {
        &self.depth[v * self.width..(v + 1) * self.width]
    }

    /// Camera-frame point of pixel (u, v) at depth `z`.
    fn point(&self, u: usize, v: usize, z: f32) -> Vector3<f32> {
        Vector3::new(self.rx[u] * z, self.ry[v] * z, z)
    }

    /// The neighbour (u, v) of a pixel at depth `z`, if it lies on the same surface.
    fn neighbour(&self, u: Option<usize>, v: Option<usize>, z: f32) -> Option<Vector3<f32>> {
        let (u, v) = (u?, v?);
        if u >= self.width || v >= self.height {
            return None;
        }
        let d = self.depth[v * self.width + u];
        (d > 0.0 && (d - z).abs() <= JUMP_PER_M * z).then(|| self.point(u, v, d))
    }

    /// Unit surface normal at pixel (u, v), camera frame, facing the camera:
    /// the cross product of the central differences to the pixel's four
    /// neighbours (one-sided where a neighbour lies across an edge). Where
    /// neither side of an axis is on the surface (a one-pixel sliver), the
    /// ray back to the camera stands in.
    pub fn normal(&self, u: usize, v: usize) -> Vector3<f32> {
        let z = self.depth[v * self.width + u];
        let p = self.point(u, v, z);
        let toward_camera = -p.normalize();
        let difference =
            |before: Option<Vector3<f32>>, after: Option<Vector3<f32>>| match (before, after) {
                (Some(a), Some(b)) => Some(b - a),
                (None, Some(b)) => Some(b - p),
                (Some(a), None) => Some(p - a),
                (None, None) => None,
            };
        let along_u = difference(
            self.neighbour(u.checked_sub(1), Some(v), z),
            self.neighbour(Some(u + 1), Some(v), z),
        );
        let along_v = difference(
            self.neighbour(Some(u), v.checked_sub(1), z),
            self.neighbour(Some(u), Some(v + 1), z),
        );
        let (Some(du), Some(dv)) = (along_u, along_v) else {
            return toward_camera;
        };
        match du.cross(&dv).try_normalize(1e-12) {
            Some(n) if n.dot(&toward_camera) < 0.0 => -n,
            Some(n) => n,
            None => toward_camera,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Isometry3;

    fn view(depth: &[f32], width: u32, height: u32) -> DepthView<'_> {
        DepthView {
            width,
            height,
            fx: 500.0,
            fy: 500.0,
            cx: width as f32 / 2.0,
            cy: height as f32 / 2.0,
            depth,
            camera_pose: Isometry3::identity(),
            min_range_m: 0.1,
            max_range_m: 2.0,
        }
    }

    #[test]
    fn a_plane_facing_the_camera_has_the_normal_back_along_the_axis() {
        let depth = vec![0.5; 16 * 12];
        let image = Image::new(&view(&depth, 16, 12));
        for (u, v) in [(0, 0), (7, 5), (15, 11)] {
            let n = image.normal(u, v);
            assert!(n.z < -0.999, "pixel ({u}, {v}): {n:?}");
        }
    }

    #[test]
    fn a_tilted_plane_gives_its_normal_and_an_edge_does_not_bend_it() {
        // The plane z = 0.5 + 0.5 x (45 degrees about y), and on its right a
        // step 10 cm nearer: pixels beside the step keep the plane's normal.
        let (w, h) = (20u32, 10u32);
        let mut depth = vec![0.0; (w * h) as usize];
        for v in 0..h as usize {
            for u in 0..w as usize {
                let rx = (u as f32 + 0.5 - 10.0) / 500.0;
                // z = 0.5 + 0.5 * rx * z  =>  z = 0.5 / (1 - 0.5 rx)
                let z = 0.5 / (1.0 - 0.5 * rx);
                depth[v * w as usize + u] = if u >= 15 { z - 0.1 } else { z };
            }
        }
        let image = Image::new(&view(&depth, w, h));
        let expected = Vector3::new(0.5, 0.0, -1.0).normalize();
        for u in [3, 14] {
            let n = image.normal(u, 5);
            assert!(n.dot(&expected) > 0.999, "pixel {u}: {n:?}");
        }
    }

    #[test]
    fn a_lone_pixel_faces_back_along_its_ray() {
        let mut depth = vec![0.0; 9];
        depth[4] = 0.7;
        let image = Image::new(&view(&depth, 3, 3));
        let n = image.normal(1, 1);
        let ray = image.point(1, 1, 0.7).normalize();
        assert!(n.dot(&ray) < -0.999, "{n:?}");
    }
}
