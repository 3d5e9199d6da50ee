//! Why a deck was refused: one error type for parsing, overrides and validation, each
//! naming the key, the value and what is allowed.

use crate::physics::math::Real;

/// Most material particles a deck may ask for (`sample.n_particles`, at least 1).
pub const MAX_PARTICLES: usize = 50_000_000;

/// What an integer key allows, in the words of both its refusals (a value of the wrong
/// type or sign, refused when the deck is read, and one out of range, refused when it is
/// validated): `sample.n_particles` "an integer from 1 to 50,000,000". None for a key
/// that takes any non-negative integer.
pub fn integer_allowed(key: &str) -> Option<String> {
    match key {
        "sample.n_particles" => Some(format!("an integer from 1 to {}", thousands(MAX_PARTICLES))),
        _ => None,
    }
}

/// `n` with its digits in groups of three, as a reader writes a large count: 50,000,000.
fn thousands(n: usize) -> String {
    let digits = n.to_string();
    let mut out = String::with_capacity(digits.len() + digits.len() / 3);
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// Why a deck was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DeckError {
    /// Not valid TOML.
    #[error("deck is not valid TOML: {0}")]
    Syntax(String),
    /// Valid TOML with an unknown key or a value of the wrong type.
    #[error("deck key `{key}`: {message}")]
    Schema {
        /// Dotted path of the offending key (may be the enclosing section for an unknown key).
        key: String,
        /// What is wrong.
        message: String,
    },
    /// A required key is missing (today only `version`).
    #[error("the deck has no `{key}` key{hint}")]
    MissingKey {
        /// Dotted key.
        key: String,
        /// What to write, where there is one obvious value (with its leading space), else
        /// empty.
        hint: String,
    },
    /// Valid TOML whose top level does not fit the schema (an unknown section or key).
    #[error("deck: {message}")]
    TopLevel {
        /// What is wrong.
        message: String,
    },
    /// A value out of its range.
    #[error("deck key `{key}` = {value} is out of range: allowed {allowed}")]
    Range {
        /// Dotted key.
        key: String,
        /// The value as given.
        value: String,
        /// The allowed range.
        allowed: String,
    },
    /// A malformed `--set`.
    #[error("--set {spec}: {message}")]
    Override {
        /// The override as given.
        spec: String,
        /// What is wrong.
        message: String,
    },
    /// The configured time step exceeds the bound of docs/model.md §4.
    #[error(
        "deck key `{key}` gives a time step tau = {dt:.4e} s above the stability bound {bound:.4e} s; {explain}. \
         Lower it, or pass --allow-unstable-dt to run anyway"
    )]
    UnstableTimeStep {
        /// `time.dt_s` or `time.fraction_of_bound`.
        key: String,
        /// The time step (s).
        dt: Real,
        /// The bound (s).
        bound: Real,
        /// How the bound was computed.
        explain: String,
    },
    /// Several problems at once.
    #[error("{}", .0.iter().map(|e| e.to_string()).collect::<Vec<_>>().join("\n"))]
    Many(Vec<DeckError>),
}

/// Deserializes `value` into `T` (a deck, a study file, a calibration file, a validation
/// case: every TOML file bdem reads), and on a refusal gives the dotted path of the key at
/// fault (`.` for the top level) and serde's message without the line toml appends ("in
/// `section`": the key already says where).
pub fn deserialize_keyed<T: serde::de::DeserializeOwned>(value: toml::Value) -> Result<T, (String, String)> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        let message = e.into_inner().to_string();
        (path, message.split("\nin `").next().unwrap_or_default().trim().to_string())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Counts are grouped by three digits from the right, and only there.
    #[test]
    fn thousands_groups_digits_by_three() {
        let got: Vec<String> = [0, 7, 999, 1000, 12_345, 999_999, 1_000_000, MAX_PARTICLES].map(thousands).into();
        assert_eq!(got, ["0", "7", "999", "1,000", "12,345", "999,999", "1,000,000", "50,000,000"]);
    }
}
