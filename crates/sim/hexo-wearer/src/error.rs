//! Errors of the simulated wearer.

use std::path::PathBuf;

/// Errors of building or running the simulated wearer.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WearerError {
    /// The exoskeleton model (hexo-exo) failed.
    #[error(transparent)]
    Exo(#[from] hexo_exo::ExoError),
    /// MuJoCo (hexo-sim) failed: scene compilation, rendering.
    #[error(transparent)]
    Sim(#[from] hexo_sim::SimError),
    /// The shared task description (hexo-tasks).
    #[error(transparent)]
    Task(#[from] hexo_tasks::TaskError),
    /// A recording could not be written.
    #[error(transparent)]
    Record(#[from] hexo_record::RecordError),
    /// A configuration value is out of its range.
    #[error("invalid wearer configuration: {0}")]
    Config(String),
    /// A configuration file could not be parsed.
    #[error("{origin}: {source}")]
    Toml {
        /// The file or text.
        origin: String,
        /// The parser's message.
        #[source]
        source: Box<toml::de::Error>,
    },
    /// A scripted target is out of the arm's reach (a scene layout the body cannot perform).
    #[error(
        "episode {episode}: the {side} wrist target {what} is {distance:.3} m from the shoulder, \
         beyond the arm's reach of {reach:.3} m"
    )]
    Unreachable {
        /// Episode index.
        episode: u32,
        /// `left` / `right`.
        side: &'static str,
        /// Which key pose.
        what: &'static str,
        /// Shoulder-to-wrist distance asked for, m.
        distance: f64,
        /// Longest reach, m.
        reach: f64,
    },
    /// File I/O.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A ground-truth file could not be read.
    #[error("{}: line {line}: {what}", path.display())]
    Truth {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        what: String,
    },
    /// A recorded human motion could not be used.
    #[error(transparent)]
    Motion(#[from] hexo_exo::MotionError),
}
