//! Checks applied to every received message before it is used.
//!
//! Shared memory can be written by a buggy, foreign or dying process, and fault
//! injection corrupts messages on purpose: a receiver validates lengths, ranges
//! and finiteness first and rejects the message with a reason it can log.

use crate::geometry::{CloudHeader, Point, Pose};
use std::fmt;

/// Why a received message was rejected.
#[derive(Debug, Clone, PartialEq)]
pub enum ValidationError {
    NotFinite {
        field: &'static str,
        index: usize,
    },
    OutOfRange {
        field: &'static str,
        value: f64,
        min: f64,
        max: f64,
    },
    LengthMismatch {
        field: &'static str,
        declared: usize,
        actual: usize,
    },
}

impl fmt::Display for ValidationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ValidationError::NotFinite { field, index } => {
                write!(f, "field `{field}` element {index} is not finite")
            }
            ValidationError::OutOfRange {
                field,
                value,
                min,
                max,
            } => write!(f, "field `{field}` = {value} is outside [{min}, {max}]"),
            ValidationError::LengthMismatch {
                field,
                declared,
                actual,
            } => write!(
                f,
                "field `{field}` declares {declared} elements but the payload holds {actual}"
            ),
        }
    }
}

impl std::error::Error for ValidationError {}

/// A message that can check itself after it was received.
pub trait Validate {
    fn validate(&self) -> Result<(), ValidationError>;
}

pub(crate) fn finite(field: &'static str, values: &[f64]) -> Result<(), ValidationError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(ValidationError::NotFinite { field, index }),
        None => Ok(()),
    }
}

pub(crate) fn in_range(
    field: &'static str,
    value: f64,
    min: f64,
    max: f64,
) -> Result<(), ValidationError> {
    if value.is_finite() && value >= min && value <= max {
        Ok(())
    } else {
        Err(ValidationError::OutOfRange {
            field,
            value,
            min,
            max,
        })
    }
}

impl Validate for Pose {
    fn validate(&self) -> Result<(), ValidationError> {
        finite("position_m", &self.position_m)?;
        finite("orientation_xyzw", &self.orientation_xyzw)?;
        let norm = self
            .orientation_xyzw
            .iter()
            .map(|v| v * v)
            .sum::<f64>()
            .sqrt();
        // A quaternion that went through f64 arithmetic stays unit within ~1e-12;
        // 1e-6 only rejects ones that are not rotations at all.
        in_range("orientation_xyzw norm", norm, 1.0 - 1e-6, 1.0 + 1e-6)
    }
}

impl Validate for CloudHeader {
    fn validate(&self) -> Result<(), ValidationError> {
        self.camera_pose.validate()?;
        if self.organized != 0 {
            let pixels = self.width as usize * self.height as usize;
            if pixels != self.point_count as usize {
                return Err(ValidationError::LengthMismatch {
                    field: "width * height",
                    declared: pixels,
                    actual: self.point_count as usize,
                });
            }
        }
        Ok(())
    }
}

/// Validates a cloud header together with its point payload: the declared count
/// must match the slice (a truncated cloud is rejected) and every point must be
/// finite. Organised clouds mark pixels without a return as all-zero points, never NaN.
pub fn validate_cloud(header: &CloudHeader, points: &[Point]) -> Result<(), ValidationError> {
    header.validate()?;
    if header.point_count as usize != points.len() {
        return Err(ValidationError::LengthMismatch {
            field: "point_count",
            declared: header.point_count as usize,
            actual: points.len(),
        });
    }
    match points.iter().position(|p| !p.is_finite()) {
        Some(index) => Err(ValidationError::NotFinite {
            field: "points",
            index,
        }),
        None => Ok(()),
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
        let err = validate_cloud(&header, &points).unwrap_err();
        assert_eq!(
            err,
            ValidationError::LengthMismatch {
                field: "point_count",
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
        let err = validate_cloud(&header, &points).unwrap_err();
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
    fn non_unit_quaternion_is_rejected() {
        let pose = Pose {
            position_m: [0.0; 3],
            orientation_xyzw: [0.0, 0.0, 0.0, 2.0],
        };
        assert!(pose.validate().is_err());
        assert!(Pose::IDENTITY.validate().is_ok());
    }

    #[test]
    fn directions_round_trip_by_index_and_name() {
        for d in crate::Direction::ALL {
            assert_eq!(crate::Direction::from_index(d.index() as u32).unwrap(), d);
            assert_eq!(d.name().parse::<crate::Direction>().unwrap(), d);
        }
    }
}
