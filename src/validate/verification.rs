//! `VERIFICATION.md`: what one `bdem validate` checked, in one file a paper can cite.
//!
//! `bdem validate` (every peer, or the one named) writes `DIR/VERIFICATION.md` beside the
//! peers' report folders: the date (UTC), bdem's version and commit, and then
//!
//! * for each peer: what bdem was compared against (the peer's version banner and binary,
//!   or the stored outputs and their provenance), the sha256 of every case file run, and
//!   every check of every case: the quantity, bdem's and the peer's value, the measured
//!   error, what is asserted (the tolerance) and whether it held;
//! * the closed forms, when the run is given the table the test suite writes
//!   (`bdem validate --closed-forms FILE`; `scripts/test.sh` writes it from the tests
//!   that compare bdem with a closed form, tests/common/tol.rs `closed_form`): the test,
//!   the quantity, bdem's value, the closed form's, the relative error and its tolerance.
//!
//! docs/verification.md keeps the latest one (README, "Verification").

use super::compare::{Check, Criterion};
use super::error::{io_err, ValidateError};
use super::references::{sha256_hex, utc_now};
use super::result::CaseResult;
use crate::output::csv::sci;
use crate::output::write_atomic;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

/// The file name, in the report folder.
pub const VERIFICATION_FILE: &str = "VERIFICATION.md";

/// One peer's part of the record: what bdem was compared against and every check.
#[derive(Clone, Debug, PartialEq)]
pub struct PeerRecord {
    /// The peer's name ("LIGGGHTS", "YADE").
    pub peer: String,
    /// What bdem was compared against: the version banner and binary of a live run, or the
    /// stored outputs with their provenance.
    pub against: String,
    /// Each case run: its name and the sha256 of its file (None when the file was not
    /// found under the cases folder, e.g. a case given by path elsewhere).
    pub cases: Vec<(String, Option<String>)>,
    /// Every check of every case, in the order of the table.
    pub checks: Vec<Check>,
}

impl PeerRecord {
    /// The record of `results`, the cases' files read from `cases_dir` (`<name>.toml`).
    pub fn new(peer: &str, against: &str, cases_dir: &Path, results: &[CaseResult]) -> PeerRecord {
        let cases = results
            .iter()
            .map(|r| {
                let file = cases_dir.join(format!("{}.toml", r.case.name));
                (r.case.name.clone(), std::fs::read(file).ok().map(|b| sha256_hex(&b)))
            })
            .collect();
        let checks = results.iter().flat_map(|r| r.comparison.checks.iter().cloned()).collect();
        PeerRecord { peer: peer.to_string(), against: against.to_string(), cases, checks }
    }

    /// Checks asserted (not `info`) and how many of them held.
    pub fn counts(&self) -> (usize, usize) {
        let asserted: Vec<&Check> = self.checks.iter().filter(|c| c.criterion != Criterion::Info).collect();
        (asserted.len(), asserted.iter().filter(|c| c.pass).count())
    }
}

/// One row of the closed-form table the test suite writes (`BDEM_CLOSED_FORMS`, one line
/// per check, no header): a value of bdem against its closed form, asserted as
/// |bdem - closed form| <= tolerance |closed form|.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClosedForm {
    /// `test`: the test, `<test binary>::<test function>`.
    pub test: String,
    /// `quantity`: what is compared and the closed form's name.
    pub quantity: String,
    /// `bdem`: bdem's value (unit of the quantity).
    #[serde(serialize_with = "sci")]
    pub bdem: f64,
    /// `closed_form`: the closed form's value.
    #[serde(serialize_with = "sci")]
    pub closed_form: f64,
    /// `error`: |bdem - closed form| / |closed form| (-).
    #[serde(serialize_with = "sci")]
    pub error: f64,
    /// `tolerance`: the largest accepted relative error (-).
    #[serde(serialize_with = "sci")]
    pub tolerance: f64,
}

impl ClosedForm {
    /// Whether the check held (a NaN error never does).
    pub fn pass(&self) -> bool {
        self.error <= self.tolerance
    }
}

/// Reads the closed-form table (headerless CSV, the columns of [`ClosedForm`]), sorted by
/// test and quantity with repeated lines dropped (a test run twice writes its lines twice).
pub fn read_closed_forms(path: &Path) -> Result<Vec<ClosedForm>, ValidateError> {
    let text = std::fs::read_to_string(path).map_err(|e| io_err(path, e))?;
    let mut rows: Vec<ClosedForm> = Vec::new();
    let mut reader = csv::ReaderBuilder::new().has_headers(false).from_reader(text.as_bytes());
    for (i, r) in reader.deserialize::<ClosedForm>().enumerate() {
        let row = r.map_err(|e| ValidateError::Parse {
            path: path.display().to_string(),
            message: format!("line {}: {e} (a line is test,quantity,bdem,closed_form,error,tolerance)", i + 1),
        })?;
        rows.push(row);
    }
    rows.sort_by(|a, b| (&a.test, &a.quantity).cmp(&(&b.test, &b.quantity)));
    rows.dedup_by(|a, b| a.test == b.test && a.quantity == b.quantity && a.error.to_bits() == b.error.to_bits());
    Ok(rows)
}

/// What a check asserts, for the table.
fn asserted(c: &Check) -> String {
    match c.criterion {
        Criterion::Relative { tolerance } => format!("error <= {tolerance:.1e}"),
        Criterion::AtMost { bound } => format!("both <= {bound:.8}"),
        Criterion::AtLeast { threshold } => format!("both >= {threshold:.1e}"),
        Criterion::Info => "(reported)".into(),
    }
}

fn held(c: &Check) -> &'static str {
    match (c.criterion, c.pass) {
        (Criterion::Info, _) => "info",
        (_, true) => "yes",
        (_, false) => "**NO**",
    }
}

/// The text of `VERIFICATION.md` (see the module docs); `date` is the UTC time of the run.
pub fn verification_md(records: &[PeerRecord], closed: &[ClosedForm], date: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Verification record of bdem {}\n", env!("CARGO_PKG_VERSION"));
    let commit = option_env!("BDEM_GIT_COMMIT").filter(|c| !c.is_empty()).unwrap_or("unknown");
    let _ =
        writeln!(s, "Written by `bdem validate` on {date}; bdem {} (commit {commit}).\n", env!("CARGO_PKG_VERSION"));
    let _ = writeln!(s, "| part | checks asserted | held |\n|---|---|---|");
    for r in records {
        let (n, ok) = r.counts();
        let _ = writeln!(s, "| {} | {n} | {ok} |", r.peer);
    }
    if !closed.is_empty() {
        let ok = closed.iter().filter(|c| c.pass()).count();
        let _ = writeln!(s, "| closed forms | {} | {ok} |", closed.len());
    }
    s.push('\n');
    for r in records {
        let _ = writeln!(s, "## Against {}\n\n{}\n", r.peer, r.against);
        let _ = writeln!(s, "| case | sha256 of its file |\n|---|---|");
        for (name, hash) in &r.cases {
            let _ = writeln!(
                s,
                "| `{name}` | {} |",
                hash.as_deref().map(|h| format!("`{h}`")).unwrap_or("(not read)".into())
            );
        }
        let _ = writeln!(
            s,
            "\nErrors are relative (docs/model.md and validation/README.md give each norm); a bound check's \
             error is the worse of the two values.\n"
        );
        let _ = writeln!(
            s,
            "| case | quantity | bdem | {} | error | asserted | held |\n|---|---|---|---|---|---|---|",
            r.peer
        );
        for c in &r.checks {
            let _ = writeln!(
                s,
                "| `{}` | {} | {:.10e} | {:.10e} | {:.3e} | {} | {} |",
                c.case,
                c.quantity.replace('|', "\\|"),
                c.bdem,
                c.peer,
                c.error,
                asserted(c),
                held(c)
            );
        }
        s.push('\n');
    }
    if !closed.is_empty() {
        let _ = writeln!(
            s,
            "## Against closed forms\n\nThe tests that compare bdem with a closed form (`scripts/test.sh` writes \
             this table), each asserted as |bdem - closed form| <= tolerance |closed form|.\n"
        );
        let _ = writeln!(
            s,
            "| test | quantity | bdem | closed form | error | tolerance | held |\n|---|---|---|---|---|---|---|"
        );
        for c in closed {
            let _ = writeln!(
                s,
                "| `{}` | {} | {:.10e} | {:.10e} | {:.3e} | {:.1e} | {} |",
                c.test,
                c.quantity.replace('|', "\\|"),
                c.bdem,
                c.closed_form,
                c.error,
                c.tolerance,
                if c.pass() { "yes" } else { "**NO**" }
            );
        }
        s.push('\n');
    }
    s
}

/// Writes `dir/VERIFICATION.md` (atomically) for this run, dated now.
pub fn write_verification(dir: &Path, records: &[PeerRecord], closed: &[ClosedForm]) -> Result<(), ValidateError> {
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    let path = dir.join(VERIFICATION_FILE);
    let text = verification_md(records, closed, &utc_now());
    write_atomic(&path, text.as_bytes()).map_err(|e| io_err(&path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(quantity: &str, criterion: Criterion, pass: bool) -> Check {
        Check { case: "head_on".into(), quantity: quantity.into(), bdem: 1.0, peer: 1.5, error: 0.5, criterion, pass }
    }

    #[test]
    fn the_record_lists_every_check_and_counts_the_asserted_ones() {
        let r = PeerRecord {
            peer: "LIGGGHTS".into(),
            against: "LIGGGHTS 3.8.0 (/usr/bin/liggghts)".into(),
            cases: vec![("head_on".into(), Some("ab".repeat(32))), ("other".into(), None)],
            checks: vec![
                check("peak force", Criterion::Relative { tolerance: 1e-6 }, true),
                check("energy", Criterion::AtMost { bound: 1.0 }, false),
                check("note | x", Criterion::Info, true),
            ],
        };
        assert_eq!(r.counts(), (2, 1));
        let closed = vec![ClosedForm {
            test: "analytic::period".into(),
            quantity: "period".into(),
            bdem: 1.0,
            closed_form: 1.0,
            error: 0.0,
            tolerance: 1e-3,
        }];
        let md = verification_md(&[r], &closed, "2026-12-23 20:00 UTC");
        assert!(md.contains("on 2026-12-23 20:00 UTC"), "{md}");
        assert!(md.contains("| LIGGGHTS | 2 | 1 |"), "{md}");
        assert!(md.contains("| closed forms | 1 | 1 |"), "{md}");
        assert!(md.contains(&format!("| `head_on` | `{}` |", "ab".repeat(32))), "{md}");
        assert!(md.contains("| `other` | (not read) |"), "{md}");
        assert!(md.contains("| error <= 1.0e-6 | yes |"), "{md}");
        assert!(md.contains("| both <= 1.00000000 | **NO** |"), "{md}");
        assert!(md.contains("note \\| x"), "{md}");
        assert!(md.contains("| `analytic::period` | period |"), "{md}");
    }

    #[test]
    fn closed_forms_read_sorted_without_repeats_and_refuse_bad_lines() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.csv");
        std::fs::write(
            &p,
            "b::t,q,1e0,1e0,0e0,1e-3\na::t,\"q, with comma\",2e0,1e0,1e0,1e-3\nb::t,q,1e0,1e0,0e0,1e-3\n",
        )
        .unwrap();
        let rows = read_closed_forms(&p).unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0].test, "a::t");
        assert_eq!(rows[0].quantity, "q, with comma");
        assert!(!rows[0].pass());
        assert!(rows[1].pass());
        std::fs::write(&p, "a::t,q,x,1,0,1\n").unwrap();
        let e = read_closed_forms(&p).unwrap_err().to_string();
        assert!(e.contains("line 1"), "{e}");
    }
}
