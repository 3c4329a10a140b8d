//! Checked views of slice messages: a header and the elements that follow it.
//!
//! A receiver never reads a cloud's points (or a frame's depths) through its
//! raw header: it asks [`Cloud::check`] for a view, which exists only once
//! the header's own fields are valid and the payload holds exactly the
//! elements the header declares, all finite. The view's accessors (the fused
//! cloud's object, table and unexplored slices, for example) therefore cannot
//! index out of bounds.

use crate::cycle::{FrameHeader, FusedHeader};
use crate::geometry::{CloudHeader, Point};
use crate::validate::{finite, in_range, Validate, ValidationError};
use iceoryx2::prelude::ZeroCopySend;
use std::fmt::Debug;

/// The smallest and largest focal length of a frame, pixels: a 1-pixel
/// image across 170 degrees has 0.044, an 8192-pixel one across 1 degree
/// 469 000.
pub const MIN_FOCAL_PX: f64 = 0.01;
/// See [`MIN_FOCAL_PX`].
pub const MAX_FOCAL_PX: f64 = 1.0e6;

/// One element of a slice message's payload.
pub trait Element: Copy + Debug + ZeroCopySend + 'static {
    /// Whether every number in it is finite (no NaN, no infinity).
    fn is_finite(&self) -> bool;
}

impl Element for Point {
    fn is_finite(&self) -> bool {
        Point::is_finite(self)
    }
}

impl Element for f32 {
    fn is_finite(&self) -> bool {
        f32::is_finite(*self)
    }
}

/// A header whose message carries a slice of elements.
pub trait CloudMessage: Copy {
    /// What the payload is a slice of: points, or a frame's depths.
    type Element: Element;

    /// The payload's name in a refusal.
    const PAYLOAD: &'static str = "points";

    /// Checks the header's own fields and returns how many elements its
    /// payload must hold.
    fn declared_points(&self) -> Result<usize, ValidationError>;

    /// Checks what the payload's elements mean, once they are known to be
    /// as many as declared and finite (none to check by default).
    fn check_payload(&self, _payload: &[Self::Element]) -> Result<(), ValidationError> {
        Ok(())
    }
}

/// A received cloud whose header and payload agree and whose elements are
/// all finite. Built only by [`Cloud::check`].
#[derive(Debug, Clone, Copy)]
pub struct Cloud<'a, H: CloudMessage> {
    header: H,
    payload: &'a [H::Element],
}

impl<'a, H: CloudMessage> Cloud<'a, H> {
    /// The view of `payload` under `header`, or why they do not form one.
    pub fn check(header: H, payload: &'a [H::Element]) -> Result<Self, ValidationError> {
        let declared = header.declared_points()?;
        if payload.len() != declared {
            return Err(ValidationError::LengthMismatch {
                field: H::PAYLOAD,
                declared,
                actual: payload.len(),
            });
        }
        if let Some(index) = payload.iter().position(|p| !p.is_finite()) {
            return Err(ValidationError::NotFinite {
                field: H::PAYLOAD,
                index,
            });
        }
        header.check_payload(payload)?;
        Ok(Self { header, payload })
    }

    /// The checked header.
    pub fn header(&self) -> &H {
        &self.header
    }

    /// Every element of the payload.
    pub fn payload(&self) -> &'a [H::Element] {
        self.payload
    }
}

impl<'a, H: CloudMessage<Element = Point>> Cloud<'a, H> {
    /// Every point of the payload.
    pub fn points(&self) -> &'a [Point] {
        self.payload
    }
}

impl<'a> Cloud<'a, FrameHeader> {
    /// Each pixel's depth, metres, row by row (0: no return).
    pub fn depth_m(&self) -> &'a [f32] {
        self.payload
    }

    /// The frame as camera-frame points, one a pixel in row order
    /// ((0, 0, 0) where there is no return): the sensor's pinhole model
    /// in the same f32 arithmetic as its renderer's rays.
    pub fn camera_points(&self) -> impl Iterator<Item = Point> + 'a {
        let h = self.header;
        let w = h.width.max(1) as usize;
        self.payload.iter().enumerate().map(move |(i, &d)| {
            let (u, v) = ((i % w) as f32, (i / w) as f32);
            Point::new((u + 0.5 - h.cx) / h.fx * d, (v + 0.5 - h.cy) / h.fy * d, d)
        })
    }
}

impl Cloud<'_, FusedHeader> {
    fn counts(&self) -> (usize, usize) {
        (self.header.object as usize, self.header.table as usize)
    }

    /// The object's points, world frame.
    pub fn object(&self) -> &[Point] {
        &self.payload[..self.counts().0]
    }

    /// For each object point, its unit surface normal.
    pub fn object_normals(&self) -> &[Point] {
        let (o, _) = self.counts();
        &self.payload[o..2 * o]
    }

    /// The table's points.
    pub fn table(&self) -> &[Point] {
        let (o, t) = self.counts();
        &self.payload[2 * o..2 * o + t]
    }

    /// The unexplored region's points.
    pub fn unexplored(&self) -> &[Point] {
        let (o, t) = self.counts();
        &self.payload[2 * o + t..]
    }
}

impl CloudMessage for CloudHeader {
    type Element = Point;

    fn declared_points(&self) -> Result<usize, ValidationError> {
        self.validate()?;
        Ok(self.point_count as usize)
    }
}

impl CloudMessage for FrameHeader {
    type Element = f32;
    const PAYLOAD: &'static str = "depth_m";

    fn declared_points(&self) -> Result<usize, ValidationError> {
        self.camera.validate()?;
        let intrinsics = [self.fx, self.fy, self.cx, self.cy];
        finite("intrinsics", &intrinsics.map(f64::from))?;
        // A focal length near zero puts every pixel near infinity. The
        // bounds hold every camera the sensor's configuration allows (1 to
        // 8192 pixels across a field of view of 1 to 170 degrees).
        for (field, f) in [("fx", self.fx), ("fy", self.fy)] {
            in_range(field, f as f64, MIN_FOCAL_PX, MAX_FOCAL_PX)?;
        }
        // The nearest return is in front of the camera: a depth of 0 (no
        // return) must never read as a point at the lens.
        let (near, far) = (self.min_range_m as f64, self.max_range_m as f64);
        in_range(
            "min_range_m",
            near,
            f64::from(f32::EPSILON),
            f64::from(f32::MAX),
        )?;
        if !(far.is_finite() && far > near) {
            return Err(ValidationError::OutOfRange {
                field: "max_range_m",
                value: far,
                min: near,
                max: f64::from(f32::MAX),
            });
        }
        let pixels = self.width as usize * self.height as usize;
        if self.pixel_count as usize != pixels {
            return Err(ValidationError::LengthMismatch {
                field: "pixel_count",
                declared: self.pixel_count as usize,
                actual: pixels,
            });
        }
        Ok(pixels)
    }

    /// A depth is a distance in front of the camera, or 0 for no return.
    fn check_payload(&self, depth_m: &[f32]) -> Result<(), ValidationError> {
        match depth_m.iter().position(|&d| d < 0.0) {
            Some(index) => Err(ValidationError::Negative {
                field: "depth_m",
                index,
                value: depth_m[index] as f64,
            }),
            None => Ok(()),
        }
    }
}

impl CloudMessage for FusedHeader {
    type Element = Point;

    fn declared_points(&self) -> Result<usize, ValidationError> {
        self.camera.validate()?;
        finite("plane", &self.plane.map(f64::from))?;
        finite("first_centroid", &self.first_centroid.map(f64::from))?;
        // Fusion's own range for the setting, compared in f32 as it was set.
        if !(0.0005f32..=0.1).contains(&self.voxel_size_m) {
            return Err(ValidationError::OutOfRange {
                field: "voxel_size_m",
                value: self.voxel_size_m as f64,
                min: 0.0005,
                max: 0.1,
            });
        }
        let (o, t, u) = (self.object, self.table, self.unexplored);
        Ok(2 * o as usize + t as usize + u as usize)
    }

    /// The normals are unit vectors: grasp synthesis orients by them and
    /// splits a thin wall's faces by their angles.
    fn check_payload(&self, points: &[Point]) -> Result<(), ValidationError> {
        let o = self.object as usize;
        let normals = &points[o..2 * o];
        let length = |p: &Point| ((p.x * p.x + p.y * p.y + p.z * p.z) as f64).sqrt();
        match normals.iter().position(|n| (length(n) - 1.0).abs() > 1e-3) {
            Some(index) => Err(ValidationError::NotUnit {
                field: "object_normals",
                index,
                length: length(&normals[index]),
            }),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn truncated_cloud_is_rejected_with_both_lengths() {
        let header = CloudHeader {
            point_count: 10,
            ..Default::default()
        };
        let points = vec![Point::default(); 7];
        let err = Cloud::check(header, &points).unwrap_err();
        assert_eq!(
            err,
            ValidationError::LengthMismatch {
                field: "points",
                declared: 10,
                actual: 7
            }
        );
    }

    #[test]
    fn nan_point_is_rejected_with_its_index() {
        let mut points = vec![Point::new(1.0, 2.0, 3.0); 5];
        points[3].y = f32::NAN;
        let header = CloudHeader {
            point_count: 5,
            ..Default::default()
        };
        let err = Cloud::check(header, &points).unwrap_err();
        assert_eq!(
            err,
            ValidationError::NotFinite {
                field: "points",
                index: 3
            }
        );
        assert!(err.to_string().contains("element 3"));
    }

    #[test]
    fn fused_view_splits_the_payload_by_its_counts() {
        let mut header = FusedHeader {
            object: 2,
            table: 1,
            unexplored: 3,
            ..Default::default()
        };
        // A voxel size outside fusion's range is refused before the points.
        let zero = Cloud::check(header, &[]).unwrap_err();
        assert!(zero.to_string().contains("voxel_size_m"), "{zero}");
        header.voxel_size_m = 0.0075;
        let mut points: Vec<Point> = (0..8).map(|i| Point::new(i as f32, 0.0, 0.0)).collect();
        // Slots 2 and 3 are the object's normals: they must be unit vectors.
        let bad = Cloud::check(header, &points).unwrap_err();
        assert_eq!(
            bad.to_string(),
            "field `object_normals` element 0 has length 2, not 1 (a unit vector)"
        );
        points[2] = Point::new(0.0, 0.0, 1.0);
        points[3] = Point::new(0.0, -1.0, 0.0);
        let fused = Cloud::check(header, &points).unwrap();
        let xs = |s: &[Point]| s.iter().map(|p| p.x).collect::<Vec<_>>();
        assert_eq!(xs(fused.object()), [0.0, 1.0]);
        assert_eq!(xs(fused.object_normals()), [0.0, 0.0]);
        assert_eq!(xs(fused.table()), [4.0]);
        assert_eq!(xs(fused.unexplored()), [5.0, 6.0, 7.0]);
        // A header that claims more than the payload holds has no view.
        let short = Cloud::check(header, &points[..7]);
        assert!(matches!(
            short,
            Err(ValidationError::LengthMismatch { declared: 8, .. })
        ));
    }

    fn frame(width: u32, height: u32, pixels: u32) -> FrameHeader {
        FrameHeader {
            width,
            height,
            pixel_count: pixels,
            fx: 2.0,
            fy: 4.0,
            cx: 1.0,
            cy: 0.5,
            min_range_m: 0.2,
            max_range_m: 5.0,
            ..Default::default()
        }
    }

    #[test]
    fn frame_must_declare_every_pixel() {
        let err = Cloud::check(frame(4, 2, 7), &[0.0; 7]).unwrap_err();
        assert!(matches!(
            err,
            ValidationError::LengthMismatch {
                field: "pixel_count",
                ..
            }
        ));
    }

    #[test]
    fn a_negative_depth_or_a_zero_focal_length_is_refused_by_name() {
        let mut depth = [0.0, 1.0, 2.0, 0.5];
        depth[2] = -0.25;
        let err = Cloud::check(frame(2, 2, 4), &depth).unwrap_err();
        assert_eq!(
            err.to_string(),
            "field `depth_m` element 2 is -0.25, a negative number"
        );
        let mut flat = frame(2, 2, 4);
        flat.fy = 0.0;
        let err = Cloud::check(flat, &[0.0; 4]).unwrap_err();
        assert!(err.to_string().contains("field `fy` = 0"), "{err}");
        flat.fy = 1e-37;
        let err = Cloud::check(flat, &[0.0; 4]).unwrap_err();
        assert!(err.to_string().contains("field `fy` = "), "{err}");
    }

    #[test]
    fn a_frame_whose_nearest_return_is_not_in_front_of_its_farthest_is_refused() {
        let mut at_lens = frame(2, 2, 4);
        at_lens.min_range_m = 0.0;
        let err = Cloud::check(at_lens, &[0.0; 4]).unwrap_err();
        assert!(err.to_string().contains("field `min_range_m` = 0"), "{err}");
        let mut inverted = frame(2, 2, 4);
        inverted.max_range_m = 0.1;
        let err = Cloud::check(inverted, &[0.0; 4]).unwrap_err();
        assert!(
            err.to_string().contains("field `max_range_m` = 0.1"),
            "{err}"
        );
    }

    #[test]
    fn a_frame_becomes_the_points_its_depths_stand_for() {
        // Pixel (u, v) at depth d: ((u + 0.5 - cx) / fx * d, (v + 0.5 - cy) / fy * d, d).
        let depth = [2.0, 0.0, 1.0, 4.0];
        let view = Cloud::check(frame(2, 2, 4), &depth).unwrap();
        let points: Vec<Point> = view.camera_points().collect();
        assert_eq!(view.depth_m(), &depth);
        assert_eq!(
            points,
            [
                Point::new(-0.5, 0.0, 2.0),
                Point::new(0.0, 0.0, 0.0),
                Point::new(-0.25, 0.25, 1.0),
                Point::new(1.0, 1.0, 4.0),
            ]
        );
    }
}
