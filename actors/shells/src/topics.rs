//! The closed loop's topics and their queue sizes, shared by the shells and
//! the supervisor (every end of a topic must agree on its options).
//!
//! Data path: motion -> `camera` -> sensor -> `frame` (a depth image of
//! width x height pixels, written in place into a loaned sample) -> fusion,
//! which reads the depths where they lie -> `fused` -> grasp (-> `grasp`,
//! to the supervisor) and encoder (-> `state`) -> policy (-> `direction`, to
//! the supervisor). Fusion also sends `notice`s; motion answers a request to
//! execute a grasp on `executed`.

use vantage_runtime::port::TopicOptions;

/// Supervisor to motion: start or step an episode.
pub const REQUEST: &str = "request";
/// Motion to sensor: where camera and object are.
pub const CAMERA: &str = "camera";
/// Sensor to fusion: the depth image.
pub const FRAME: &str = "frame";
/// Fusion to grasp and encoder: the fused episode.
pub const FUSED: &str = "fused";
/// Grasp to supervisor: the planner's answer.
pub const GRASP: &str = "grasp";
/// Encoder to policy: the HAF state.
pub const STATE: &str = "state";
/// Policy to supervisor: the next direction.
pub const DIRECTION: &str = "direction";
/// Fusion to supervisor: a cloud it could not fuse, and why.
pub const NOTICE: &str = "notice";
/// Motion to supervisor: what an executed grasp did.
pub const EXECUTED: &str = "executed";
/// Motion to supervisor: the arm's joint angles during driven moves.
pub const ARM: &str = "arm";
/// Supervisor to every shell: a probe for the actor of one stage.
pub const PROBE: &str = "probe";
/// Every shell to supervisor: a probe, answered.
pub const PROBED: &str = "probed";

/// Largest fused payload: object points and their normals, table, unexplored.
pub const FUSED_CAPACITY: usize = 400_000;

/// Queue sizes for the small messages of the loop.
pub fn small_topic() -> TopicOptions {
    TopicOptions {
        subscriber_buffer: 16,
        history: 0,
        max_subscribers: 6,
        max_publishers: 6,
    }
}

/// Queue sizes for the clouds: a newer cloud supersedes an unread older one.
pub fn cloud_topic() -> TopicOptions {
    TopicOptions {
        subscriber_buffer: 2,
        history: 0,
        max_subscribers: 6,
        max_publishers: 6,
    }
}

/// Queue sizes of the probe topics: every shell is an end of both, and a
/// restarted process's ports join before its dead predecessor's are cleaned.
pub fn probe_topic() -> TopicOptions {
    TopicOptions {
        subscriber_buffer: 4,
        history: 0,
        max_subscribers: 16,
        max_publishers: 16,
    }
}
