//! What can go wrong while setting up an episode.

/// Setting up a trial failed.
#[derive(Debug, thiserror::Error)]
pub enum EpisodeError {
    /// The object's pose could not be drawn (no reachable rest).
    #[error("object `{object}`: {reason}")]
    Pose {
        /// The object's name.
        object: String,
        /// Why no pose could be drawn.
        reason: String,
    },
    /// The physics world could not be built or the object not settled.
    #[error("object `{object}`: physics: {reason}")]
    Physics {
        /// The object's name.
        object: String,
        /// What the physics world reported.
        reason: String,
    },
    /// The renderer's scene could not be built from the object's mesh.
    #[error("object `{object}`: scene: {reason}")]
    Scene {
        /// The object's name.
        object: String,
        /// What the scene reported.
        reason: String,
    },
}
