//! Tolerances: one convention per form, so that every test reads "within tol" the same
//! way (issue 32). A tolerance is asserted through `approx` or through this module, with
//! its justification beside it in the test's doc, in one of four forms:
//!
//! * **absolute**, `|a - b| <= tol`: `approx::assert_abs_diff_eq!(a, b, epsilon = tol)`,
//!   or `assert!(approx::abs_diff_eq!(a, b, epsilon = tol), "context")` to keep a message;
//! * **relative to a stated scale**, `|a - b| <= tol * scale` (a series' peak, a sum of
//!   magnitudes, a floor): the absolute form with `epsilon = tol * scale`, the scale named
//!   in the test;
//! * **symmetric relative**, `|a - b| <= tol * max(|a|, |b|)`, for two computed values
//!   neither of which is the reference (CPU and GPU, one particle order and another):
//!   `approx::assert_relative_eq!(a, b, epsilon = 0.0, max_relative = tol)` (approx's
//!   relative form is relative to the larger magnitude of the two); [`rel_to_larger`] is
//!   the same measure, for printing and for the largest over a series;
//! * **relative to the expected value**, `|actual - expected| <= tol * |expected|`, for a
//!   value against a closed form, a known coefficient or a reference measurement:
//!   [`assert_rel`] and [`close_rel`] here (approx's relative form is symmetric, so it
//!   cannot say this; both are its absolute form with `epsilon = tol * |expected|`), and
//!   [`rel_to_expected`] the measure.
//!
//! Every bound is inclusive (as approx's are: a difference equal to the bound passes) and
//! is on the magnitude of one real number; for a vector the test names the component or
//! the norm it compares. A NaN never passes. An error measure computed over a whole series
//! (the largest difference over a run, divided by the series' largest value) is compared
//! with its bound directly, `assert!(worst <= tol)`, and the test's doc says its scale.
//!
//! A check against a closed form that belongs in the verification record (the headline
//! value of an analytic test, not every step of a loop) goes through [`closed_form`]: the
//! same assertion as [`assert_rel`], and with `BDEM_CLOSED_FORMS` set (scripts/test.sh
//! sets it) one line appended to that file for `bdem validate --closed-forms`
//! (src/validate/verification.rs).
//!
//! Included with `mod common;` (as `common::tol`) or `#[path = "common/tol.rs"] mod tol;`.
#![allow(dead_code)]

use std::fmt::Display;

/// `|a - b| / max(|a|, |b|)` (the symmetric relative difference, the measure of approx's
/// `max_relative`): 0 when `a == b` or the bits are equal (a NaN against the same NaN),
/// infinite when they differ and one is not finite (so the largest over a series, folded
/// with `f64::max`, never skips it).
pub fn rel_to_larger(a: f64, b: f64) -> f64 {
    if a == b || a.to_bits() == b.to_bits() {
        0.0
    } else if a.is_finite() && b.is_finite() {
        (a - b).abs() / a.abs().max(b.abs())
    } else {
        f64::INFINITY
    }
}

/// `|actual - expected| / |expected|` (the relative error against a reference value).
pub fn rel_to_expected(actual: f64, expected: f64) -> f64 {
    (actual - expected).abs() / expected.abs()
}

/// Whether `|actual - expected| <= tol * |expected|`.
pub fn close_rel(actual: f64, expected: f64, tol: f64) -> bool {
    approx::abs_diff_eq!(actual, expected, epsilon = tol * expected.abs())
}

/// Asserts `|actual - expected| <= tol * |expected|`; `what` names the quantity (and the
/// step, the case) in the failure message.
#[track_caller]
pub fn assert_rel(actual: f64, expected: f64, tol: f64, what: impl Display) {
    assert!(
        close_rel(actual, expected, tol),
        "{what}: {actual:e} vs expected {expected:e}: |actual - expected| / |expected| = {:e} > {tol:e}",
        rel_to_expected(actual, expected)
    );
}

/// [`assert_rel`] of bdem's `actual` against the closed form's `expected`, recorded: with
/// `BDEM_CLOSED_FORMS` naming a file, appends `test,quantity,bdem,closed_form,error,
/// tolerance` to it (CSV, one line per call, `test` = `<test binary>::<test>`), the table
/// VERIFICATION.md's "Against closed forms" is made of. The line is written before the
/// assertion, so a failing check is recorded too.
#[track_caller]
pub fn closed_form(actual: f64, expected: f64, tol: f64, what: &str) {
    if let Some(path) = std::env::var_os("BDEM_CLOSED_FORMS") {
        use std::io::Write;
        let thread = std::thread::current();
        let test = match thread.name() {
            Some(n) if n != "main" => n.to_string(),
            _ => format!("{}", std::panic::Location::caller()),
        };
        // The record type and CSV writer VERIFICATION.md reads them back with, one line.
        let row = bdem::validate::ClosedForm {
            test: format!("{}::{test}", env!("CARGO_CRATE_NAME")),
            quantity: what.to_string(),
            bdem: actual,
            closed_form: expected,
            error: rel_to_expected(actual, expected),
            tolerance: tol,
        };
        let mut w = csv::WriterBuilder::new().has_headers(false).from_writer(Vec::new());
        w.serialize(&row).expect("a closed-form row serialises");
        let line = w.into_inner().expect("an in-memory CSV writer");
        // One write of one short line to a file opened for appending: the lines of tests
        // running in parallel (threads, test binaries) do not interleave.
        let mut f = std::fs::OpenOptions::new().create(true).append(true).open(&path).expect("BDEM_CLOSED_FORMS file");
        f.write_all(&line).expect("write BDEM_CLOSED_FORMS");
    }
    assert_rel(actual, expected, tol, what);
}
