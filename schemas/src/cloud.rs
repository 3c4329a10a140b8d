//! Checked views of slice messages: a header and the points that follow it.
//!
//! A receiver never reads a cloud's points through its raw header: it asks
//! [`Cloud::check`] for a view, which exists only once the header's own fields
//! are valid and the payload holds exactly the points the header declares,
//! all finite. The view's accessors (the fused cloud's object, table and
//! unexplored slices, for example) therefore cannot index out of bounds.

use crate::cycle::{FrameHeader, FusedHeader};
use crate::geometry::{CloudHeader, Point};
use crate::validate::{finite, Validate, ValidationError};

/// A header whose message carries a slice of points.
pub trait CloudMessage: Copy {
    /// Checks the header's own fields and returns how many points its
    /// payload must hold.
    fn declared_points(&self) -> Result<usize, ValidationError>;

    /// Checks what the payload's points mean, once they are known to be
    /// as many as declared and finite (none to check by default).
    fn check_payload(&self, _points: &[Point]) -> Result<(), ValidationError> {
        Ok(())
    }
}

/// A received cloud whose header and payload agree and whose points are all
/// finite. Built only by [`Cloud::check`].
#[derive(Debug, Clone, Copy)]
pub struct Cloud<'a, H> {
    header: H,
    points: &'a [Point],
}

impl<'a, H: CloudMessage> Cloud<'a, H> {
    /// The view of `points` under `header`, or why they do not form one.
    pub fn check(header: H, points: &'a [Point]) -> Result<Self, ValidationError> {
        let declared = header.declared_points()?;
        if points.len() != declared {
            return Err(ValidationError::LengthMismatch {
                field: "points",
                declared,
                actual: points.len(),
            });
        }
        if let Some(index) = points.iter().position(|p| !p.is_finite()) {
            return Err(ValidationError::NotFinite {
                field: "points",
                index,
            });
        }
        header.check_payload(points)?;
        Ok(Self { header, points })
    }

    /// The checked header.
    pub fn header(&self) -> &H {
        &self.header
    }

    /// Every point of the payload.
    pub fn points(&self) -> &'a [Point] {
        self.points
    }
}

impl Cloud<'_, FusedHeader> {
    fn counts(&self) -> (usize, usize) {
        (self.header.object as usize, self.header.table as usize)
    }

    /// The object's points, world frame.
    pub fn object(&self) -> &[Point] {
        &self.points[..self.counts().0]
    }

    /// For each object point, its unit surface normal.
    pub fn object_normals(&self) -> &[Point] {
        let (o, _) = self.counts();
        &self.points[o..2 * o]
    }

    /// The table's points.
    pub fn table(&self) -> &[Point] {
        let (o, t) = self.counts();
        &self.points[2 * o..2 * o + t]
    }

    /// The unexplored region's points.
    pub fn unexplored(&self) -> &[Point] {
        let (o, t) = self.counts();
        &self.points[2 * o + t..]
    }
}

impl CloudMessage for CloudHeader {
    fn declared_points(&self) -> Result<usize, ValidationError> {
        self.validate()?;
        Ok(self.point_count as usize)
    }
}

impl CloudMessage for FrameHeader {
    fn declared_points(&self) -> Result<usize, ValidationError> {
        self.camera.validate()?;
        let intrinsics = [self.fx, self.fy, self.cx, self.cy];
        finite("intrinsics", &intrinsics.map(f64::from))?;
        let range = [self.min_range_m, self.max_range_m];
        finite("range", &range.map(f64::from))?;
        let pixels = self.width as usize * self.height as usize;
        if self.point_count as usize != pixels {
            return Err(ValidationError::LengthMismatch {
                field: "point_count",
                declared: self.point_count as usize,
                actual: pixels,
            });
        }
        Ok(pixels)
    }
}

impl CloudMessage for FusedHeader {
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

    #[test]
    fn frame_must_declare_every_pixel() {
        let header = FrameHeader {
            width: 4,
            height: 2,
            point_count: 7,
            ..Default::default()
        };
        let err = Cloud::check(header, &[Point::default(); 7]).unwrap_err();
        assert!(matches!(
            err,
            ValidationError::LengthMismatch {
                field: "point_count",
                ..
            }
        ));
    }
}
