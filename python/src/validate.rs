//! `bdem._bdem.validate`: bdem against a peer code (LIGGGHTS or YADE) on the validation
//! cases, through the library's validation driver (`bdem::validate::driver`: the cases
//! loaded, bdem's side run, the peer run live or its stored outputs read, the checks
//! made), returning the table of checks (the rows of the report's `results.csv`).

use bdem::validate::peer::{liggghts::Liggghts, yade::Yade, Peer};
use bdem::validate::report::CheckRow;
use bdem::validate::{self as v, CaseResult, ValidateError};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::{Path, PathBuf};

create_exception!(
    bdem,
    ValidationError,
    PyRuntimeError,
    "A validation could not be made: a case file refused, the peer's binary missing or failed, stored references \
     stale or altered, a file not read or written."
);

/// The peer named `name` ("liggghts" or "yade").
fn peer_named(name: &str) -> PyResult<&'static (dyn Peer + Sync)> {
    match name {
        "liggghts" => Ok(&Liggghts),
        "yade" => Ok(&Yade),
        _ => Err(PyValueError::new_err(format!("peer = {name:?}: allowed \"liggghts\" or \"yade\""))),
    }
}

/// The checks of every case, and the peer's line of the report (its version and binary,
/// or the stored outputs).
type Compared = (Vec<CaseResult>, String);

/// Runs the validation of `peer` (stored outputs in `references`, else the live peer
/// `binary`), writing the report folder `report/<peer>` and `report/VERIFICATION.md`
/// when `report` is given (else a live run works in a temporary folder, removed after).
fn compare(
    peer: &dyn Peer,
    cases: &[String],
    cases_dir: &Path,
    references: Option<&Path>,
    binary: Option<&Path>,
    report: Option<&Path>,
) -> Result<Compared, ValidateError> {
    let loaded = v::load_cases(cases_dir, cases)?;
    let (results, line) = match references {
        Some(refs) => {
            let n = v::verify_provenance(refs)?;
            let dir = report.map(|r| r.join(peer.subcommand()));
            let results = v::compare_stored(peer, &loaded, refs, dir.as_deref())?;
            (results, format!("stored {} outputs in {} ({n} files, sha256 checked)", peer.name(), refs.display()))
        }
        None => {
            let binary = peer.find(binary)?;
            let banner = peer.version(&binary)?;
            let (dir, temporary) = match report {
                Some(r) => (r.join(peer.subcommand()), false),
                None => {
                    let t = std::env::temp_dir().join(format!(
                        "bdem-validate-{}-{}",
                        peer.subcommand(),
                        std::process::id()
                    ));
                    (t, true)
                }
            };
            let results = v::validate_live(peer, &binary, &loaded, &dir);
            if temporary {
                let _ = std::fs::remove_dir_all(&dir);
            }
            (results?, format!("{banner} ({})", binary.display()))
        }
    };
    if let Some(r) = report {
        let dir = r.join(peer.subcommand());
        v::report::write_summary(&dir, &results, peer.name(), &v::report_header(&line))?;
        let record = v::PeerRecord::new(peer.name(), &line, cases_dir, &results);
        v::write_verification(r, &[record], &[])?;
    }
    Ok((results, line))
}

/// Compares bdem with `peer` ("liggghts" or "yade") on its validation cases and returns
/// `(rows, against)`: one dict per check (`case`, `quantity`, `bdem`, `peer`, `error`,
/// `criterion`, `limit`, `pass`: the columns of the report's results.csv) and what bdem
/// was compared against. `cases`: case names (None: all of `cases_dir`); `references`: a
/// folder of stored peer outputs (no peer binary needed), else the peer runs live
/// (`binary`, default the peer's environment variable or PATH); `report`: a folder to
/// write the report into, as `bdem validate --report`. The GIL is released meanwhile.
#[pyfunction]
#[pyo3(signature = (peer, cases=None, references=None, cases_dir=None, binary=None, report=None))]
pub fn validate<'py>(
    py: Python<'py>,
    peer: &str,
    cases: Option<Vec<String>>,
    references: Option<PathBuf>,
    cases_dir: Option<PathBuf>,
    binary: Option<PathBuf>,
    report: Option<PathBuf>,
) -> PyResult<(Vec<Bound<'py, PyDict>>, String)> {
    let p = peer_named(peer)?;
    let cases = cases.unwrap_or_default();
    let cases_dir = cases_dir.unwrap_or_else(|| PathBuf::from(p.cases_dir()));
    let (results, line) = py
        .allow_threads(|| compare(p, &cases, &cases_dir, references.as_deref(), binary.as_deref(), report.as_deref()))
        .map_err(|e| ValidationError::new_err(crate::words::python_words(&crate::study::chain(&e))))?;
    let mut rows = Vec::new();
    for c in results.iter().flat_map(|r| r.comparison.checks.iter()) {
        let c = CheckRow::from(c);
        let d = PyDict::new(py);
        d.set_item("case", &c.case)?;
        d.set_item("quantity", &c.quantity)?;
        d.set_item("bdem", c.bdem)?;
        d.set_item("peer", c.peer)?;
        d.set_item("error", c.error)?;
        d.set_item("criterion", &c.criterion)?;
        d.set_item("limit", c.limit)?;
        d.set_item("pass", c.pass)?;
        rows.push(d);
    }
    Ok((rows, line))
}

/// Registers `validate` and `ValidationError` on the extension module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(validate, m)?)?;
    m.add("ValidationError", m.py().get_type::<ValidationError>())?;
    Ok(())
}
