//! What can go wrong building or running the physics world (a move that does
//! not happen is a [`crate::MoveError`], its own operation's error).

/// A physics error, naming the object or parameter it concerns.
#[derive(Debug, thiserror::Error)]
pub enum PhysicsError {
    /// A configuration value outside its allowed range.
    #[error("motion: {field} = {value} must be in {range}")]
    Config {
        /// The parameter's name.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The allowed range, written out.
        range: &'static str,
    },
    /// rapier refused a part of the arm (a bug, not an input error).
    #[error("building the arm: {0}")]
    Arm(&'static str),
    /// An operation on the object before one was placed.
    #[error("no object in the world")]
    NoObject,
    /// The object's shape could not be built.
    #[error("object `{object}`: {reason}")]
    Shape {
        /// The object's name.
        object: String,
        /// What is wrong with its parts.
        reason: &'static str,
    },
    /// The dropped object left the table.
    #[error("the object fell off or through the table")]
    FellOff,
    /// The dropped object was still moving when settling gave up.
    #[error("the object did not come to rest within {max_s:.1} s (speed {linear_m_s:.4} m/s, {angular_rad_s:.4} rad/s)")]
    Unsettled {
        /// The settle budget.
        max_s: f64,
        /// The object's last linear speed.
        linear_m_s: f64,
        /// Its last angular speed.
        angular_rad_s: f64,
    },
    /// The world's observer stopped it (the request it served was
    /// superseded): what it was doing has no result.
    #[error("stopped by its observer (superseded)")]
    Halted,
    /// Serialising or restoring a snapshot failed.
    #[error("{what} a snapshot: {source}")]
    Snapshot {
        /// `taking` or `restoring`.
        what: &'static str,
        /// serde_json's report.
        source: serde_json::Error,
    },
}
