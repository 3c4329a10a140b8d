//! What can go wrong in an experiment: setting up a trial, a move, a
//! dataset, fitting a policy.

/// An experiment error, naming the object, file or sample it concerns.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// The trial could not be set up.
    #[error(transparent)]
    Episode(#[from] vantage_episode::EpisodeError),
    /// The camera or scene refused.
    #[error(transparent)]
    Scene(#[from] vantage_scene::SceneError),
    /// The physics world refused.
    #[error(transparent)]
    Physics(#[from] vantage_physics::PhysicsError),
    /// A policy file could not be loaded.
    #[error(transparent)]
    Policy(#[from] vantage_episode::PolicyError),
    /// Fusion refused a frame.
    #[error(transparent)]
    Fusion(#[from] vantage_perception::FusionError),
    /// A dataset could not be written or read.
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    /// Every direction from the view is refused.
    #[error("no valid move from theta {theta_rad:.2} phi {phi_rad:.2}")]
    NoMove {
        /// The view's polar angle.
        theta_rad: f64,
        /// The view's azimuth.
        phi_rad: f64,
    },
    /// One trial of an evaluation failed.
    #[error("object `{object}`, seed {seed}: {source}")]
    Trial {
        /// The object.
        object: String,
        /// The trial's seed.
        seed: u64,
        /// What failed.
        source: Box<ExperimentError>,
    },
    /// One sample of a labelling run failed.
    #[error("sample {index} of `{object}`: {source}")]
    Sample {
        /// The sample's index within its object.
        index: usize,
        /// The object.
        object: String,
        /// What failed.
        source: Box<ExperimentError>,
    },
    /// Results could not be written as they came.
    #[error("writing results: {0}")]
    Output(#[source] std::io::Error),
    /// A worker thread of an evaluation panicked.
    #[error("an evaluation worker panicked")]
    WorkerPanicked,
    /// A method name that is not one of the methods.
    #[error("unknown method `{name}`: use one of {known}")]
    UnknownMethod {
        /// What was asked for.
        name: String,
        /// The methods, comma-separated.
        known: String,
    },
    /// A method asked for twice: its rows would be printed twice and its
    /// figures kept once.
    #[error("method `{name}` is given twice")]
    RepeatedMethod {
        /// The method.
        name: String,
    },
    /// Labelling found only draws that already had a good grasp.
    #[error("object `{object}`: {attempts} draws in a row already had a good grasp; no hard sample found")]
    NoHardSample {
        /// The object.
        object: String,
        /// How many draws were tried.
        attempts: usize,
    },
    /// The training data cannot be fitted.
    #[error("training: {0}")]
    Training(String),
}

/// A dataset file that cannot be written or read.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// The file system refused.
    #[error("{path}: {source}")]
    Io {
        /// The dataset file.
        path: String,
        /// What the system reported.
        source: std::io::Error,
    },
    /// A record could not be encoded.
    #[error("{path}: encoding a record: {source}")]
    Encode {
        /// The dataset file.
        path: String,
        /// serde_json's report.
        source: serde_json::Error,
    },
    /// The file is not a dataset this build reads, or is damaged.
    #[error("{path}: {reason}")]
    Corrupt {
        /// The dataset file.
        path: String,
        /// Where and what (byte offset, sample, field).
        reason: String,
    },
    /// Datasets to be fitted together do not go together.
    #[error("{path}: {reason}")]
    Mismatch {
        /// The dataset that does not go with the first.
        path: String,
        /// Which field differs, its two values, and the first file.
        reason: String,
    },
}
