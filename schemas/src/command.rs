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
    /// North: toward the pole (phi decreases), image up.
    N = 0,
    /// North-east: halfway between N and E.
    NE = 1,
    /// East: toward camera-right.
    E = 2,
    /// South-east: halfway between S and E.
    SE = 3,
    /// South: away from the pole (phi increases), image down.
    S = 4,
    /// South-west: halfway between S and W.
    SW = 5,
    /// West: toward camera-left.
    W = 6,
    /// North-west: halfway between N and W.
    NW = 7,
}

impl Direction {
    /// Every direction in index order, N = 0 to NW = 7.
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

    /// The direction's index, 0 (N) to 7 (NW), as messages carry it.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The direction of index `index`; above 7 is an `OutOfRange` error (a corrupt message).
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

    /// The compass name (`N`, `NE`, ..., `NW`), as journals and the command line write it.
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
    /// No failure: a good grasp was found (code 0).
    None = 0,
    /// The fused object cloud has fewer points than synthesis needs (code 1).
    TooFewPoints = 1,
    /// No contact pair reached the quality threshold (code 2).
    NoPairAboveThreshold = 2,
    /// Every good pair's gripper poses collided (code 3).
    AllCollided = 3,
}

impl GraspFailure {
    /// Decodes a received failure code, 0 to 3; any other is an `OutOfRange` error.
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
