//! The messages of grasp execution: the grasps the grasp actor plans for
//! it (inside its `GraspReport`), and motion's report of one executed grasp.

use crate::cycle::Tag;
use crate::geometry::Pose;
use crate::validate::{finite, in_range, Validate, ValidationError};
use iceoryx2::prelude::ZeroCopySend;

/// Planned grasps a `GraspReport` carries at most.
pub const MAX_PLANS: usize = 8;

/// Bytes of a [`Text`].
pub const TEXT_BYTES: usize = 124;

/// One grasp planned for execution.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("vantage.GraspPlan.v1")]
#[repr(C)]
pub struct GraspPlan {
    /// Gripper frame into world (x closing axis, z approach).
    pub gripper_pose: Pose,
    /// The two contacts, world frame, metres.
    pub contacts_m: [[f64; 3]; 2],
    /// Distance between the contacts, metres.
    pub width_m: f64,
    /// The planner's grip margin, the smaller of lift and torque margins
    /// (1 or more: it expects a hold); 0 for an unchecked grasp.
    pub margin: f64,
    /// The pair's quality, degrees.
    pub quality_deg: f64,
    /// 1 when the approach was checked; 0 for the found grasp offered
    /// because no grasp had a clear approach (tried only first).
    pub checked: u32,
    /// Explicit padding to a multiple of 8 bytes; senders write 0.
    pub _pad: u32,
}

impl Validate for GraspPlan {
    fn validate(&self) -> Result<(), ValidationError> {
        self.gripper_pose.validate()?;
        finite("plans.contacts_m", &self.contacts_m.concat())?;
        in_range("plans.width_m", self.width_m, 0.0, 0.2)?;
        in_range("plans.margin", self.margin, 0.0, f64::MAX)?;
        in_range("plans.quality_deg", self.quality_deg, 0.0, 180.0)?;
        in_range("plans.checked", self.checked as f64, 0.0, 1.0)
    }
}

/// Why an executed grasp did not hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum ExecutionFailure {
    /// It held (code 0).
    None = 0,
    /// The arm has no joint solution for the pre-grasp, grasp or lift pose (code 1).
    Unreachable = 1,
    /// The hand was stopped short of the grasp (code 2).
    Blocked = 2,
    /// The fingers closed without meeting the object (code 3).
    Missed = 3,
    /// The object left the fingers during the lift or the hold (code 4).
    Slipped = 4,
    /// The object stayed between the fingers but did not rise with them (code 5).
    Dropped = 5,
}

impl ExecutionFailure {
    /// Every failure, by code.
    const BY_CODE: [ExecutionFailure; 6] = [
        ExecutionFailure::None,
        ExecutionFailure::Unreachable,
        ExecutionFailure::Blocked,
        ExecutionFailure::Missed,
        ExecutionFailure::Slipped,
        ExecutionFailure::Dropped,
    ];

    /// Decodes a received code, 0 to 5.
    pub fn from_code(code: u32) -> Result<Self, ValidationError> {
        Self::BY_CODE
            .get(code as usize)
            .copied()
            .ok_or(ValidationError::OutOfRange {
                field: "failure",
                value: code as f64,
                min: 0.0,
                max: 5.0,
            })
    }

    /// The name reports use (as `vantage eval --execute` names failures).
    pub fn name(self) -> &'static str {
        match self {
            ExecutionFailure::None => "none",
            ExecutionFailure::Unreachable => "unreachable",
            ExecutionFailure::Blocked => "blocked",
            ExecutionFailure::Missed => "missed",
            ExecutionFailure::Slipped => "slipped",
            ExecutionFailure::Dropped => "dropped",
        }
    }
}

/// A short UTF-8 text in a fixed-size field.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("vantage.Text.v1")]
#[repr(C)]
pub struct Text {
    /// Bytes of `bytes` in use.
    pub len: u32,
    /// The text (UTF-8, cut at a character boundary), then zeros.
    pub bytes: [u8; TEXT_BYTES],
}

impl Default for Text {
    fn default() -> Self {
        Self {
            len: 0,
            bytes: [0; TEXT_BYTES],
        }
    }
}

impl Text {
    /// `text`, cut to fit at a character boundary.
    pub fn new(text: &str) -> Self {
        let mut end = text.len().min(TEXT_BYTES);
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        let mut t = Text::default();
        t.bytes[..end].copy_from_slice(&text.as_bytes()[..end]);
        t.len = end as u32;
        t
    }

    /// The text (empty when it is not valid UTF-8: validation refuses that).
    pub fn as_str(&self) -> &str {
        let len = (self.len as usize).min(TEXT_BYTES);
        std::str::from_utf8(&self.bytes[..len]).unwrap_or("")
    }

    fn validate(&self, field: &'static str) -> Result<(), ValidationError> {
        in_range(field, self.len as f64, 0.0, TEXT_BYTES as f64)?;
        match std::str::from_utf8(&self.bytes[..self.len as usize]) {
            Ok(_) => Ok(()),
            Err(e) => Err(ValidationError::OutOfRange {
                field,
                value: e.valid_up_to() as f64,
                min: self.len as f64,
                max: self.len as f64,
            }),
        }
    }
}

/// Motion to supervisor: what one executed grasp did.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("vantage.ExecutionReport.v1")]
#[repr(C)]
pub struct ExecutionReport {
    /// The Execute request's tag, with the Motion stamp added.
    pub tag: Tag,
    /// The request's execution number (1 for the first grasp tried).
    pub execution: u32,
    /// 1 when the grasp held (then `failure` is 0).
    pub held: u32,
    /// `ExecutionFailure` code.
    pub failure: u32,
    /// 1 when the failed attempt moved the object (more than 5 mm or 3
    /// degrees): the cloud is stale and the view must be looked at again.
    pub moved: u32,
    /// 1 when no further attempt can be made (the view cannot be reached
    /// again, or the object did not come to rest): `stopped_why` says why.
    pub stopped: u32,
    /// Explicit padding before the 8-byte lift; senders write 0.
    pub _pad: u32,
    /// How far the object's centre of mass rose, metres.
    pub lift_m: f64,
    /// What happened to the grasp, in words.
    pub reason: Text,
    /// Why no further attempt can be made (when `stopped` is 1).
    pub stopped_why: Text,
}

impl ExecutionReport {
    /// The decoded failure.
    pub fn failure(&self) -> Result<ExecutionFailure, ValidationError> {
        ExecutionFailure::from_code(self.failure)
    }
}

impl Validate for ExecutionReport {
    fn validate(&self) -> Result<(), ValidationError> {
        in_range("execution", self.execution as f64, 1.0, u32::MAX as f64)?;
        in_range("held", self.held as f64, 0.0, 1.0)?;
        in_range("moved", self.moved as f64, 0.0, 1.0)?;
        in_range("stopped", self.stopped as f64, 0.0, 1.0)?;
        let failed = self.failure()? != ExecutionFailure::None;
        if failed == (self.held == 1) {
            // A grasp either held or failed in one named way.
            let (min, max) = if self.held == 1 {
                (0.0, 0.0)
            } else {
                (1.0, 5.0)
            };
            return Err(ValidationError::OutOfRange {
                field: "failure",
                value: self.failure as f64,
                min,
                max,
            });
        }
        self.reason.validate("reason")?;
        self.stopped_why.validate("stopped_why")?;
        in_range("lift_m", self.lift_m, -10.0, 10.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_cut_at_a_character_boundary() {
        let long = "é".repeat(100); // 200 bytes
        let t = Text::new(&long);
        assert_eq!(t.len, 124);
        assert_eq!(t.as_str(), "é".repeat(62));
        assert_eq!(Text::new("palm on the rim").as_str(), "palm on the rim");
    }

    #[test]
    fn a_report_holds_or_names_its_failure() {
        let mut r = ExecutionReport {
            execution: 1,
            held: 1,
            ..Default::default()
        };
        assert!(r.validate().is_ok());
        r.failure = ExecutionFailure::Slipped as u32;
        assert!(r.validate().is_err(), "held with a failure");
        r.held = 0;
        assert!(r.validate().is_ok());
        r.failure = 0;
        assert!(r.validate().is_err(), "not held without a failure");
        r.failure = 9;
        assert!(r.validate().is_err());
        r.failure = 2;
        r.execution = 0;
        assert!(r.validate().is_err(), "execution numbers start at 1");
        r.execution = 1;
        r.reason.len = 3;
        r.reason.bytes[..3].copy_from_slice(&[0xff, 0xfe, 0xfd]);
        assert!(r.validate().is_err(), "a reason that is not UTF-8");
    }
}
