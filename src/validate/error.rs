//! The errors of a validation run, one type for every module of `validate/`.

use super::case::CaseError;
use super::peer::error::PeerParseError;
use super::setup::SetupError;
use crate::io_error::IoError;
use std::path::Path;

/// Errors of a validation run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ValidateError {
    /// A case file is unreadable or wrong.
    #[error(transparent)]
    Case(#[from] CaseError),
    /// The generated sample of a case could not be built.
    #[error("case {file}: {error}")]
    Setup {
        /// The case file.
        file: String,
        /// Why the sample could not be built (in the message, not a `source`).
        error: SetupError,
    },
    /// A file could not be read or written.
    #[error(transparent)]
    Io(#[from] IoError),
    /// A table bdem wrote (the closed-form checks) could not be parsed.
    #[error("cannot parse {path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// A peer's output file could not be parsed.
    #[error("cannot parse {path}: {error}")]
    PeerOutput {
        /// The file.
        path: String,
        /// What is wrong in it (in the message, so not also a `source`: `{:#}` would
        /// print it twice).
        error: PeerParseError,
    },
    /// The peer's binary is not installed.
    #[error("{peer} binary `{binary}` not found: {hint}")]
    PeerMissing {
        /// The peer.
        peer: String,
        /// The binary looked for.
        binary: String,
        /// How to install it.
        hint: String,
    },
    /// The peer ran and failed.
    #[error("case {case}: {message}")]
    PeerFailed {
        /// The case.
        case: String,
        /// What happened (its ERROR lines).
        message: String,
    },
    /// bdem's side of a case cannot be compared (engine error, a bond broke).
    #[error("case {case}: {message}")]
    Engine {
        /// The case.
        case: String,
        /// What happened.
        message: String,
    },
    /// A reference folder is incomplete, stale or altered.
    #[error("reference outputs: {0}")]
    Reference(String),
}

pub(crate) fn io_err(p: &Path, e: impl std::fmt::Display) -> ValidateError {
    ValidateError::Io(IoError::at(p, e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::validate::case::CaseCheckError;
    use std::error::Error as _;

    /// The inner errors are in the message and are no `source`: the command line prints
    /// the chain (`{:#}`), which would repeat them.
    #[test]
    fn inner_errors_are_in_the_message_once() {
        let e = ValidateError::PeerOutput { path: "p".into(), error: PeerParseError::Unfinished };
        assert_eq!(e.to_string(), "cannot parse p: no `end` line: the script did not finish");
        assert!(e.source().is_none());
        let e = ValidateError::Case(CaseError::Invalid { file: "f".into(), error: CaseCheckError::Rule("r") });
        assert_eq!(e.to_string(), "case f: r");
        assert!(e.source().is_none());
    }
}
