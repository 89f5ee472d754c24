//! Typed errors of the policy library.

use std::path::PathBuf;

/// Every fallible operation of this crate returns this error.
///
/// User input (datasets, checkpoints, configs) never panics: each variant names the file,
/// field or tensor that was wrong.
#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    /// An I/O operation on `path` failed.
    #[error("I/O error on {path}: {source}")]
    Io {
        /// File or folder concerned.
        path: PathBuf,
        /// Underlying error.
        source: std::io::Error,
    },
    /// A JSON document could not be parsed or does not match its schema.
    #[error("invalid JSON in {path}: {message}")]
    Json {
        /// File concerned.
        path: PathBuf,
        /// Parser message.
        message: String,
    },
    /// A dataset is malformed.
    #[error("dataset error in {path}: {message}")]
    Dataset {
        /// Episode folder or file concerned.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A checkpoint is corrupt, truncated, or does not match the model.
    #[error("checkpoint error in {path}: tensor `{tensor}`: {message}")]
    Checkpoint {
        /// Checkpoint file.
        path: PathBuf,
        /// Tensor (module path) concerned, or `-` for file-level problems.
        tensor: String,
        /// What is wrong.
        message: String,
    },
    /// A configuration value is invalid.
    #[error("invalid config field `{field}`: {message}")]
    Config {
        /// Field name.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// An observation given to the policy does not match its configuration.
    #[error("invalid observation: {0}")]
    Observation(String),
}

impl PolicyError {
    /// Wraps an I/O error with the path it concerns.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }

    /// A configuration error.
    pub fn config(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Config {
            field: field.into(),
            message: message.into(),
        }
    }

    /// A dataset error.
    pub fn dataset(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Self::Dataset {
            path: path.into(),
            message: message.into(),
        }
    }
}

/// Result alias of this crate.
pub type Result<T, E = PolicyError> = std::result::Result<T, E>;
