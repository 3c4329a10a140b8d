//! What can go wrong while setting up an episode.

/// Setting up a trial failed.
#[derive(Debug, thiserror::Error)]
pub enum EpisodeError {
    /// The object's pose could not be drawn (no reachable rest).
    // The sampler's own message names the object.
    #[error("{source}")]
    Pose {
        /// The object's name.
        object: String,
        /// Why no pose could be drawn.
        source: vantage_scene::SceneError,
    },
    /// The physics world could not be built or the object not settled.
    #[error("object `{object}`: physics: {source}")]
    Physics {
        /// The object's name.
        object: String,
        /// What the physics world reported.
        source: vantage_physics::PhysicsError,
    },
    /// The renderer's scene could not be built from the object's mesh.
    #[error("object `{object}`: scene: {source}")]
    Scene {
        /// The object's name.
        object: String,
        /// What the scene reported.
        source: vantage_scene::SceneError,
    },
}
