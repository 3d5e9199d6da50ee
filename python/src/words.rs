//! The library's messages in Python's words: the engine's errors name the command line's
//! options (`--backend cuda`, `--subset`, `--allow-unstable-dt`), the words a `bdem`
//! user types; from Python the same refusal names the argument of the function called
//! (`backend="cuda"`, `subset={"mu": 0.7}`, `allow_unstable_dt=True`). Every message the
//! extension raises or hands to a progress callback goes through [`python_words`]; the
//! study options, which the library refuses as a study file's keys (`study key
//! `--subset` = ...`), are put in these words from the error's fields
//! ([`study_option`]).
//!
//! What is rewritten is a fixed list of the library's phrases (python/tests/test_words.py
//! meets each one that can be reached without a GPU or a peer code); text around them,
//! deck keys and values included, is kept as it is.

use bdem::file_error::FileError;

/// Phrases of the library's messages and their Python words, tried in this order before
/// the options with a value (`--backend X`, `--gpus V`, `--set SPEC`).
const PHRASES: &[(&str, &str)] = &[
    // bdem::backend::BackendError, CudaUnsupported.
    (
        "(use --backend cpu, or auto to fall back to the CPU)",
        "(use backend=\"cpu\", or backend=\"auto\" to fall back to the CPU)",
    ),
    ("give --backend cuda (or auto), or leave --gpus out", "give backend=\"cuda\" (or \"auto\"), or leave gpus out"),
    (
        "(--gpus takes `all` or the ordinals of usable devices)",
        "(gpus takes \"all\" or the ordinals of usable devices)",
    ),
    ("use --backend cpu", "use backend=\"cpu\""),
    // bdem::deck::DeckError::UnstableTimeStep.
    ("pass --allow-unstable-dt to run anyway", "pass allow_unstable_dt=True to run anyway"),
    // bdem::study: the plan's line, a folder of another study.
    ("(kept; --retry-failed runs them again)", "(kept; retry_failed=True runs them again)"),
    ("or give another --out", "or give another out="),
    // bdem::validate: the case folder, the peer's binary.
    (
        "(run from the repository root, or name the peer and its folder: bdem validate liggghts|yade --cases-dir DIR)",
        "(run from the repository root or give cases_dir=)",
    ),
    ("give its path with --yade PATH or env BDEM_YADE", "give its path with binary= or env BDEM_YADE"),
    ("give its path with --liggghts PATH or env BDEM_LIGGGHTS", "give its path with binary= or env BDEM_LIGGGHTS"),
];

/// `message` with the command line's options put as the Python arguments that give them
/// ([`PHRASES`], then `--backend X` as `backend="X"`, `--gpus V` as `gpus="V"`, `--set
/// SPEC: ` as `set=["SPEC"]: ` and `` `bdem study run --out DIR` `` as
/// `` `bdem.study(out="DIR")` ``).
pub fn python_words(message: &str) -> String {
    let mut m = message.to_string();
    for (cli, py) in PHRASES {
        m = m.replace(cli, py);
    }
    let m = with_value(&m, "`bdem study run --out ", |dir| dir.find('`'), |dir| format!("`bdem.study(out={dir:?})"));
    let m = with_value(&m, "--backend ", word_end, |v| format!("backend={v:?}"));
    let m = with_value(&m, "--gpus ", |v| v.find([' ', ':', ')']), |v| format!("gpus={v:?}"));
    with_value(&m, "--set ", |v| v.find(": "), |v| format!("set=[{v:?}]"))
}

/// The end of the word that starts `s` (letters only: `cpu`, `cuda`, `auto`).
fn word_end(s: &str) -> Option<usize> {
    Some(s.find(|c: char| !c.is_ascii_alphabetic()).unwrap_or(s.len()))
}

/// `text` with each `option` followed by a value (up to `end` of what follows, or the end
/// of the text) replaced by `py(value)`.
fn with_value(text: &str, option: &str, end: impl Fn(&str) -> Option<usize>, py: impl Fn(&str) -> String) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(at) = rest.find(option) {
        out.push_str(&rest[..at]);
        let after = &rest[at + option.len()..];
        let n = end(after).unwrap_or(after.len());
        if n == 0 {
            out.push_str(option);
        } else {
            out.push_str(&py(&after[..n]));
        }
        rest = &after[n..];
    }
    out.push_str(rest);
    out
}

/// A study option refused as a study key (`FileError::Value` of kind "study" whose key is
/// an option of `bdem study run`: `--subset`, `--subset AXIS`, `--realizations`,
/// `--particles`, `--set`, `--shard`, `STUDY`), as the argument of `bdem.study` that gave
/// it, with its value in Python: `` `subset={"mu": 0.7}` is not allowed: one of 0, 0.1,
/// 0.3, 0.5 ``. None for any other error (a key of a study file keeps its words).
pub fn study_option(e: &FileError) -> Option<String> {
    let FileError::Value { kind: "study", key, value, allowed } = e else { return None };
    let quoted = format!("{value:?}");
    let number = if value.parse::<f64>().is_ok() { value.clone() } else { quoted.clone() };
    let argument = match key.as_str() {
        "--subset" => format!("subset=[{quoted}]"),
        "--realizations" => format!("realizations={number}"),
        "--particles" => format!("particles={number}"),
        "--set" => format!("set=[{quoted}]"),
        "--shard" => format!("shard={quoted}"),
        "STUDY" => format!("spec_or_name={quoted}"),
        k => match k.strip_prefix("--subset ") {
            Some(axis) => format!("subset={{{axis:?}: {number}}}"),
            None => return None,
        },
    };
    Some(format!("`{argument}` is not allowed: {}", python_words(allowed)))
}
