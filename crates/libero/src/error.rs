//! Typed import errors: every one names the file, the 1-based line and the element.

use std::path::PathBuf;

/// Something in LIBERO's source files could not be imported.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// A file could not be read.
    #[error("{}: cannot read: {message}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// OS error text.
        message: String,
    },
    /// Malformed syntax (XML or S-expression).
    #[error("{}:{line}: syntax error in {element}: {reason}", path.display())]
    Syntax {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// The element or form being read.
        element: String,
        /// What is wrong.
        reason: String,
    },
    /// Well-formed input that this importer does not accept (an unknown object class, an
    /// unsupported MJCF construct, a dangling name, a bad number).
    #[error("{}:{line}: {element}: {reason}", path.display())]
    Unsupported {
        /// The file.
        path: PathBuf,
        /// 1-based line (0 when the problem is not tied to one line).
        line: usize,
        /// The element, attribute or name concerned.
        element: String,
        /// What is wrong.
        reason: String,
    },
}

impl ImportError {
    pub(crate) fn unsupported(
        path: &std::path::Path,
        line: usize,
        element: impl Into<String>,
        reason: impl Into<String>,
    ) -> Self {
        Self::Unsupported {
            path: path.to_owned(),
            line,
            element: element.into(),
            reason: reason.into(),
        }
    }
}

/// Reads a file to a string with a located error.
pub(crate) fn read(path: &std::path::Path) -> Result<String, ImportError> {
    std::fs::read_to_string(path).map_err(|e| ImportError::Io {
        path: path.to_owned(),
        message: e.to_string(),
    })
}
