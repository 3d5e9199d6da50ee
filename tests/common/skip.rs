//! Tests that pass without checking anything (no CUDA device, no NVRTC, no peer code)
//! say so in one machine-readable line, so that a passed test is not read as a check made.
//!
//! [`skip`] prints `SKIPPED <test binary>::<test>: <reason>` to stderr (cargo shows it
//! with `--nocapture`; it captures the output of passing tests otherwise) and appends the
//! same line to the file named by `BDEM_SKIP_LOG`, when set. scripts/test.sh sets it and
//! ends with a count of the passed tests that only skipped, grouped by reason; keep the
//! reason short and the same for the same cause ("no CUDA device"), and print details on
//! a line of their own.
//!
//! Included with `#[path = "common/skip.rs"] mod skip;` (or through `mod common;`).
#![allow(dead_code)]

use std::io::Write;

/// The environment variable naming the file that collects the skip lines.
pub const SKIP_LOG_ENV: &str = "BDEM_SKIP_LOG";

/// The running test's name, `binary::test` (libtest runs each test on a thread named
/// after it).
pub fn test_name() -> String {
    let crate_name = env!("CARGO_CRATE_NAME");
    match std::thread::current().name() {
        Some(n) if n != "main" => format!("{crate_name}::{n}"),
        _ => format!("{crate_name}::(unnamed test)"),
    }
}

/// Records that the running test checked nothing, for `reason` (one line; a newline ends
/// it). Call it right before the early `return`: `return skip::skip("no CUDA device");`.
pub fn skip(reason: &str) {
    let reason = reason.lines().next().unwrap_or("").trim();
    let line = format!("SKIPPED {}: {reason}", test_name());
    eprintln!("{line}");
    if let Some(path) = std::env::var_os(SKIP_LOG_ENV).filter(|p| !p.is_empty()) {
        // One write of one line in append mode: lines of tests running at once do not mix.
        let written = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .and_then(|mut f| f.write_all(format!("{line}\n").as_bytes()));
        if let Err(e) = written {
            panic!("cannot append to {SKIP_LOG_ENV}={}: {e}", std::path::Path::new(&path).display());
        }
    }
}

/// `Some(value)`, or `None` after recording a skip for the error's reason:
/// `let Some(k) = skip::or_skip(kernels()) else { return };`.
pub fn or_skip<T>(r: Result<T, String>) -> Option<T> {
    match r {
        Ok(v) => Some(v),
        Err(reason) => {
            skip(&reason);
            None
        }
    }
}
