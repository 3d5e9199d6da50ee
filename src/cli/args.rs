//! Parsers of command-line values (clap's `value_parser`) whose refusals speak of "an
//! integer" and "a number", the words of the deck's errors, not of Rust's types: `--threads
//! abc` says `"abc" is not an integer (a whole number such as 4)` where the default parser
//! says "invalid digit found in string".

use std::str::FromStr;

/// An integer option's value (`usize`, `u64`, `u32`: non-negative): surrounding spaces
/// allowed.
pub fn integer<T: FromStr>(s: &str) -> Result<T, String> {
    s.trim().parse().map_err(|_| {
        if s.trim().starts_with('-') {
            format!("{s:?} is not allowed: a whole number >= 0")
        } else {
            format!("{s:?} is not an integer (a whole number such as 4)")
        }
    })
}

/// A real option's value (`f64`): a number such as 0.05, -1e-4 or 2. `nan` and `inf` parse
/// (as Rust reads them): whether a value is in range is the command's to say, with the
/// option's own range ("--strain NaN is out of range: allowed a finite number").
pub fn number(s: &str) -> Result<f64, String> {
    s.trim().parse::<f64>().map_err(|_| format!("{s:?} is not a number (such as 0.05, -1e-4 or 2)"))
}

/// Refuses, before any work, an output folder option (`--out`) whose path is a file or
/// lies under one: a run would otherwise compute to its end and only then fail to write.
/// Allowed: an existing folder, or a path that does not exist (it is created); the message
/// names the option, the path and the file in the way.
pub fn out_folder(option: &str, path: &std::path::Path) -> Result<(), String> {
    let Some(blocking) = path.ancestors().filter(|a| !a.as_os_str().is_empty()).find(|a| a.exists()) else {
        return Ok(());
    };
    if blocking.is_dir() {
        return Ok(());
    }
    let what =
        if blocking == path { "is a file".to_string() } else { format!("lies under {}, a file", blocking.display()) };
    Err(format!("{option} {} {what}: allowed a folder, or a path that does not exist", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The refusals name the value and say what is allowed in words.
    #[test]
    fn refusals_speak_of_integers_and_numbers() {
        assert_eq!(integer::<usize>(" 4 "), Ok(4));
        assert_eq!(integer::<usize>("abc").unwrap_err(), "\"abc\" is not an integer (a whole number such as 4)");
        assert_eq!(integer::<u64>("-3").unwrap_err(), "\"-3\" is not allowed: a whole number >= 0");
        assert_eq!(integer::<u32>("1.5").unwrap_err(), "\"1.5\" is not an integer (a whole number such as 4)");
        assert_eq!(number("-1e-4"), Ok(-1e-4));
        assert_eq!(number("x").unwrap_err(), "\"x\" is not a number (such as 0.05, -1e-4 or 2)");
        assert!(number("nan").unwrap().is_nan(), "the range is the command's to check");
    }
}
