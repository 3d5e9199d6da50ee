//! The refusals of bdem's versioned TOML files beside the deck (a study file, a
//! calibration file): one shape for both, each naming the file's kind, the key, the value
//! and what is allowed. The deck has its own ([`crate::deck::DeckError`]: "deck key ...
//! is out of range: allowed ...", the words of its stored references).

use serde::de::DeserializeOwned;

/// Why a study or calibration file was refused at one of its keys.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// Not valid TOML.
    #[error("{kind} {origin} is not valid TOML: {message}")]
    Syntax {
        /// The file's kind ("study", "calibration").
        kind: &'static str,
        /// Where the file came from (its path, or an embedded name).
        origin: String,
        /// The parser's message.
        message: String,
    },
    /// Valid TOML with an unknown key or a value of the wrong type.
    #[error("{kind} key `{key}`: {message}")]
    Schema {
        /// The file's kind.
        kind: &'static str,
        /// Dotted path of the offending key (`(top level)` for the file itself).
        key: String,
        /// What is wrong.
        message: String,
    },
    /// A value out of its range or inconsistent with the rest of the file.
    #[error("{kind} key `{key}` = {value} is not allowed: {allowed}")]
    Value {
        /// The file's kind.
        kind: &'static str,
        /// Dotted key (`target[1].value`) or the command-line option.
        key: String,
        /// The value as given.
        value: String,
        /// What is allowed, in plain words.
        allowed: String,
    },
}

/// Parses `text` (a file of kind `kind` from `origin`) into `T`, refusing invalid TOML and
/// unknown or mistyped keys with the key's dotted path ([`crate::deck::deserialize_keyed`]).
pub fn parse_keyed<T: DeserializeOwned>(text: &str, origin: &str, kind: &'static str) -> Result<T, FileError> {
    let value: toml::Value = toml::from_str(text).map_err(|e| FileError::Syntax {
        kind,
        origin: origin.to_string(),
        message: e.to_string(),
    })?;
    crate::deck::deserialize_keyed(value).map_err(|(path, message)| {
        let key = if path == "." { "(top level)".to_string() } else { path };
        FileError::Schema { kind, key, message }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct F {
        n: u32,
    }

    /// Each refusal names the kind and the key, in the words the two files' messages had.
    #[test]
    fn refusals_name_the_kind_and_the_key() {
        let e = parse_keyed::<F>("n = ", "a.toml", "study").unwrap_err().to_string();
        assert!(e.starts_with("study a.toml is not valid TOML: "), "{e}");
        let e = parse_keyed::<F>("n = 1\nm = 2", "a.toml", "calibration").unwrap_err().to_string();
        assert_eq!(e, "calibration key `m`: unknown field `m`, expected `n`");
        let e = parse_keyed::<F>("n = -1", "a.toml", "study").unwrap_err().to_string();
        assert!(e.starts_with("study key `n`: "), "{e}");
        let v = FileError::Value { kind: "calibration", key: "k".into(), value: "2".into(), allowed: "1".into() };
        assert_eq!(v.to_string(), "calibration key `k` = 2 is not allowed: 1");
        assert_eq!(parse_keyed::<F>("n = 3", "a.toml", "study").unwrap().n, 3);
    }
}
