//! Errors of the recording and read-back functions.

use std::path::PathBuf;

/// What went wrong while recording or reading a recording.
#[derive(Debug, thiserror::Error)]
pub enum VizError {
    /// The recording stream could not be created (file, viewer spawn, connection).
    #[error("cannot open the Rerun {sink}: {source}")]
    Open {
        /// Which sink (`file out.rrd`, `viewer`, `connection to URL`).
        sink: String,
        /// Cause.
        #[source]
        source: rerun::RecordingStreamError,
    },
    /// Logging one entity failed.
    #[error("cannot log {entity}: {source}")]
    Log {
        /// Entity path.
        entity: String,
        /// Cause.
        #[source]
        source: rerun::RecordingStreamError,
    },
    /// Flushing the stream at the end failed.
    #[error("cannot flush the Rerun recording: {0}")]
    Flush(String),
    /// Bad input data (a shape mismatch between layers and values, an image of the wrong size).
    #[error("{0}")]
    Data(String),
    /// Reading a recording back failed.
    #[error("cannot read {path}: {reason}")]
    Read {
        /// File.
        path: PathBuf,
        /// Cause.
        reason: String,
    },
}
