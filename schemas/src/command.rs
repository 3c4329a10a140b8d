//! The viewsphere directions and the grasp planner's failure codes.
//!
//! Enumerations travel as raw integers and are decoded with a checked
//! conversion: a corrupted or foreign byte in shared memory must become an
//! error, never an invalid Rust enum value.

use crate::validate::ValidationError;

/// One of the eight viewsphere moves (docs/method.md section 3), N = 0 clockwise to NW = 7.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum Direction {
    N = 0,
    NE = 1,
    E = 2,
    SE = 3,
    S = 4,
    SW = 5,
    W = 6,
    NW = 7,
}

impl Direction {
    pub const ALL: [Direction; 8] = [
        Direction::N,
        Direction::NE,
        Direction::E,
        Direction::SE,
        Direction::S,
        Direction::SW,
        Direction::W,
        Direction::NW,
    ];

    pub fn index(self) -> usize {
        self as usize
    }

    pub fn from_index(index: u32) -> Result<Self, ValidationError> {
        Self::ALL
            .get(index as usize)
            .copied()
            .ok_or(ValidationError::OutOfRange {
                field: "direction",
                value: index as f64,
                min: 0.0,
                max: 7.0,
            })
    }

    pub fn name(self) -> &'static str {
        ["N", "NE", "E", "SE", "S", "SW", "W", "NW"][self.index()]
    }
}

impl std::fmt::Display for Direction {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Direction {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .iter()
            .copied()
            .find(|d| d.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| format!("unknown direction `{s}`, expected one of N NE E SE S SW W NW"))
    }
}

/// Why grasp synthesis found no good grasp.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum GraspFailure {
    None = 0,
    TooFewPoints = 1,
    NoPairAboveThreshold = 2,
    AllCollided = 3,
}

impl GraspFailure {
    pub fn from_code(code: u32) -> Result<Self, ValidationError> {
        match code {
            0 => Ok(Self::None),
            1 => Ok(Self::TooFewPoints),
            2 => Ok(Self::NoPairAboveThreshold),
            3 => Ok(Self::AllCollided),
            other => Err(ValidationError::OutOfRange {
                field: "failure",
                value: other as f64,
                min: 0.0,
                max: 3.0,
            }),
        }
    }
}
