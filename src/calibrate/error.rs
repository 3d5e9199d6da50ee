//! Why a calibration was refused or stopped: one error type for the calibration file,
//! its folder and its runs, each naming the key, the value and what is allowed.

use crate::backend::BackendError;
use crate::deck::DeckError;
use crate::file_error::FileError;
use crate::io_error::IoError;
use crate::study::StudyError;

/// Why a calibration was refused, or could not go on.
#[derive(Debug, thiserror::Error)]
pub enum CalibError {
    /// The file refused at a key: invalid TOML, an unknown or mistyped key, a value out
    /// of its range or a target the model cannot reach by construction (`calibration key
    /// ...`).
    #[error(transparent)]
    File(#[from] FileError),
    /// The base deck, or the deck of one point, was refused.
    #[error("{context}: {source}")]
    Deck {
        /// Which deck.
        context: String,
        /// The deck's refusal.
        source: DeckError,
    },
    /// The base deck's section (`[base]`, as in a study file) was refused.
    #[error("calibration base deck: {0}")]
    Base(#[from] StudyError),
    /// The backend could not run (no usable device for `backend = "cuda"`, ...).
    #[error(transparent)]
    Backend(#[from] BackendError),
    /// A file could not be read or written.
    #[error(transparent)]
    Io(#[from] IoError),
    /// The folder holds another calibration, or a run could not be stored.
    #[error("{0}")]
    Store(String),
}

impl CalibError {
    /// A [`FileError::Value`] of a calibration file.
    pub fn value(key: impl Into<String>, value: impl Into<String>, allowed: impl Into<String>) -> Self {
        CalibError::File(FileError::Value {
            kind: "calibration",
            key: key.into(),
            value: value.into(),
            allowed: allowed.into(),
        })
    }

    /// A [`CalibError::Io`] on `path`.
    pub fn io(path: &std::path::Path, e: impl std::fmt::Display) -> Self {
        CalibError::Io(IoError::at(path, e))
    }
}
