//! The error of a study file ([`StudyError`]): each names the key, the value and what is
//! allowed.

use crate::deck::DeckError;
use crate::file_error::FileError;
use crate::io_error::IoError;

/// Why a study was refused.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// The file refused at a key: invalid TOML, an unknown or mistyped key, a value out
    /// of its range (`study key ...`).
    #[error(transparent)]
    File(#[from] FileError),
    /// The base deck, or the deck of one run, was refused.
    #[error("{context}: {source}")]
    Deck {
        /// Which deck.
        context: String,
        /// The deck's refusal.
        source: DeckError,
    },
    /// A file could not be read or written.
    #[error(transparent)]
    Io(#[from] IoError),
    /// Anything else (a store or a merge that does not fit), with the full message.
    #[error("{0}")]
    Other(String),
}

impl StudyError {
    /// A [`FileError::Value`] of a study file.
    pub(crate) fn value(key: impl Into<String>, value: impl Into<String>, allowed: impl Into<String>) -> Self {
        StudyError::File(FileError::Value {
            kind: "study",
            key: key.into(),
            value: value.into(),
            allowed: allowed.into(),
        })
    }
}
