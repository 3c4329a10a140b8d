//! Checks applied to every received message before it is used.
//!
//! Shared memory can be written by a buggy, foreign or dying process, and fault
//! injection corrupts messages on purpose: a receiver validates lengths, ranges
//! and finiteness first and rejects the message with a reason it can log.

use crate::geometry::{CloudHeader, Pose};
use std::fmt;

/// Why a received message was rejected.
#[derive(Debug, Clone, PartialEq)]
pub enum ValidationError {
    /// A value is NaN or infinite.
    NotFinite {
        /// Name of the offending field.
        field: &'static str,
        /// Index of the first non-finite element in the field.
        index: usize,
    },
    /// A value lies outside its allowed range, or is not finite.
    OutOfRange {
        /// Name of the offending field.
        field: &'static str,
        /// The value received.
        value: f64,
        /// Smallest allowed value, inclusive.
        min: f64,
        /// Largest allowed value, inclusive.
        max: f64,
    },
    /// A vector that must be of unit length is not.
    NotUnit {
        /// Name of the offending field.
        field: &'static str,
        /// Index of the first such vector in the field.
        index: usize,
        /// Its length.
        length: f64,
    },
    /// An element that must not be negative is.
    Negative {
        /// Name of the offending field.
        field: &'static str,
        /// Index of the first such element in the field.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// A count that a header declares disagrees with what was received.
    LengthMismatch {
        /// Name of the declaring field (`points`, `pixel_count`, `point_count`, `width * height`).
        field: &'static str,
        /// The count the field declares.
        declared: usize,
        /// The count checked against it: the payload's length; for `pixel_count`, width x height;
        /// for `width * height`, the point count.
        actual: usize,
    },
    /// A value that must be one of a few is none of them.
    NotOneOf {
        /// Name of the offending field.
        field: &'static str,
        /// The value received.
        value: u64,
        /// What it may be.
        allowed: &'static str,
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
            ValidationError::NotUnit {
                field,
                index,
                length,
            } => write!(
                f,
                "field `{field}` element {index} has length {length}, not 1 (a unit vector)"
            ),
            ValidationError::Negative {
                field,
                index,
                value,
            } => write!(
                f,
                "field `{field}` element {index} is {value}, a negative number"
            ),
            ValidationError::LengthMismatch {
                field,
                declared,
                actual,
            } => write!(
                f,
                "field `{field}` declares {declared} elements but the payload holds {actual}"
            ),
            ValidationError::NotOneOf {
                field,
                value,
                allowed,
            } => write!(f, "field `{field}` = {value}: expected {allowed}"),
        }
    }
}

impl std::error::Error for ValidationError {}

/// A message that can check itself after it was received.
pub trait Validate {
    /// Checks ranges, finiteness and lengths; `Err` names the first field that failed.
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

#[cfg(test)]
mod tests {
    use super::*;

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
