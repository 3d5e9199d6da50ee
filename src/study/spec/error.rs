//! The error of a study file ([`StudyError`]): each names the key, the value and what is
//! allowed.

use crate::deck::DeckError;

/// Why a study was refused.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// Not valid TOML.
    #[error("study {origin} is not valid TOML: {message}")]
    Syntax {
        /// Where the study came from.
        origin: String,
        /// The parser's message.
        message: String,
    },
    /// Valid TOML with an unknown key or a value of the wrong type.
    #[error("study key `{key}`: {message}")]
    Schema {
        /// Dotted path of the offending key.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// A value out of its range or inconsistent with the rest of the study.
    #[error("study key `{key}` = {value} is not allowed: {allowed}")]
    Value {
        /// Dotted key (or the command-line option).
        key: String,
        /// The value as given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// The base deck, or the deck of one run, was refused.
    #[error("{context}: {source}")]
    Deck {
        /// Which deck.
        context: String,
        /// The deck's refusal.
        source: DeckError,
    },
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// What happened.
        message: String,
    },
    /// Anything else (a store or a merge that does not fit), with the full message.
    #[error("{0}")]
    Other(String),
}

impl StudyError {
    pub(crate) fn value(key: impl Into<String>, value: impl Into<String>, allowed: impl Into<String>) -> Self {
        StudyError::Value { key: key.into(), value: value.into(), allowed: allowed.into() }
    }
}
