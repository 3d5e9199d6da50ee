//! [`IoError`]: a file or folder that could not be read or written, as the study, the
//! calibration and the validation report it (`PATH: MESSAGE`). The run folder's writers
//! keep the `std::io::Error` itself ([`crate::output::run_dir::OutputError`]).

use std::path::Path;

/// A file or folder that could not be read or written: `PATH: MESSAGE`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{path}: {message}")]
pub struct IoError {
    /// The file or folder, as given.
    pub path: String,
    /// What happened (the system's words, with a hint where bdem has one).
    pub message: String,
}

impl IoError {
    /// The error of `path` with the message of `e`.
    pub fn at(path: &Path, e: impl std::fmt::Display) -> Self {
        IoError { path: path.display().to_string(), message: e.to_string() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The message is `PATH: MESSAGE`, the words the three error types gave before.
    #[test]
    fn reads_path_then_message() {
        let e = IoError::at(Path::new("/x/y.toml"), "No such file or directory (os error 2)");
        assert_eq!(e.to_string(), "/x/y.toml: No such file or directory (os error 2)");
    }
}
