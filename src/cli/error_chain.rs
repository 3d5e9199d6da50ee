//! An error and its causes as one line for the user.
//!
//! The crate's errors often say their cause in their own message ("cannot write PATH:
//! {source}") and also hand it on as their `source()`, so printing the whole chain
//! (anyhow's `{:#}`) says each cause twice ("cannot write out: No such file ...: No such
//! file ..."). [`one_line`] keeps a cause only where the text so far does not already
//! contain it.

use std::error::Error;

/// The messages of `chain` (an error first, then its causes) joined by ": ", each cause
/// left out where the line so far already contains its message.
pub fn one_line<'a>(chain: impl IntoIterator<Item = &'a (dyn Error + 'static)>) -> String {
    let mut line = String::new();
    for e in chain {
        let m = e.to_string();
        if line.is_empty() {
            line = m;
        } else if !m.is_empty() && !line.contains(&m) {
            line.push_str(": ");
            line.push_str(&m);
        }
    }
    line
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    enum Outer {
        #[error("cannot write {path}: {source}")]
        Said { path: String, source: std::io::Error },
        #[error("cannot write {path}")]
        Silent { path: String, source: std::io::Error },
    }

    fn io() -> std::io::Error {
        std::io::Error::new(std::io::ErrorKind::NotFound, "no such file")
    }

    /// A cause the message already says is not said again; one it does not say is added.
    #[test]
    fn a_cause_is_said_once() {
        let e = anyhow::Error::from(Outer::Said { path: "out".into(), source: io() });
        assert_eq!(format!("{e:#}"), "cannot write out: no such file: no such file");
        assert_eq!(one_line(e.chain()), "cannot write out: no such file");
        let e = anyhow::Error::from(Outer::Silent { path: "out".into(), source: io() });
        assert_eq!(one_line(e.chain()), "cannot write out: no such file");
        let e = anyhow::Error::from(Outer::Said { path: "out".into(), source: io() }).context("bdem run");
        assert_eq!(one_line(e.chain()), "bdem run: cannot write out: no such file");
    }
}
