use std::path::PathBuf;

/// Errors of the task crate.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TaskError {
    /// A description file is not valid TOML or has unknown or missing fields.
    #[error("{origin}: {source}")]
    Toml {
        /// The file.
        origin: String,
        /// The parser's error (line and column).
        source: Box<toml::de::Error>,
    },
    /// A description is inconsistent.
    #[error("{0}")]
    Invalid(String),
    /// A name that is not there.
    #[error("unknown {kind} '{name}' (valid: {})", valid.join(", "))]
    UnknownName {
        /// What was looked up.
        kind: &'static str,
        /// The name given.
        name: String,
        /// The valid names.
        valid: Vec<String>,
    },
    /// A task has no objects in the requested set.
    #[error("task {task} has no '{set}' objects")]
    EmptySet {
        /// Task.
        task: String,
        /// Set.
        set: String,
    },
    /// Not available yet.
    #[error("{0}")]
    Unsupported(String),
    /// Reading a file.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// Simulation.
    #[error(transparent)]
    Sim(#[from] hexo_sim::SimError),
    /// Kinematics.
    #[error(transparent)]
    Kin(#[from] hexo_kin::KinError),
}
