//! The calibration folder, resumable:
//!
//! ```text
//! DIR/calibration.toml         the resolved calibration (base deck inlined): what the folder holds
//! DIR/runs/<id>/deck.toml, summary.json, stress_strain.csv, breaks.csv   as `bdem run` writes them
//! DIR/runs/<id>/result.json    the calibration's record of the run, written last: the run is
//!                              complete exactly when it exists, parses, and holds the run's
//!                              id and deck hash
//! DIR/runs/<id>/checkpoint.bin while the run runs (the study's checkpoints)
//! DIR/calibration.json, report.md, figures/   rewritten after every batch / at the end
//! ```
//!
//! Run ids are `bKK-pJJ-rR`: batch K, point J of the batch, realization R. The runs are
//! kept as a study keeps them ([`crate::study::run_folder`]: the same files, `result.json`
//! last, the same rule for a complete run), and every file goes through the crate's one
//! atomic writer ([`crate::output::write_atomic`]), so a killed calibration leaves whole
//! files; on resume the batches are designed again from the stored runs (the design is a
//! deterministic function of them) and the complete runs are read back, not run.

use super::error::CalibError;
use super::spec::CalibSpec;
use crate::output::{pretty_json, write_atomic};
use crate::study::run_folder::{self, first_difference, RunFolder, WriteError};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The resolved calibration of a folder.
pub const CALIB_FILE: &str = "calibration.toml";

/// One run's record (`result.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// Run id.
    pub id: String,
    /// Batch (0: the Latin hypercube).
    pub batch: usize,
    /// Point in the batch.
    pub point: usize,
    /// Realization (1-based).
    pub realization: u32,
    /// sample.seed.
    pub seed: u64,
    /// The point in unit coordinates.
    pub u: Vec<f64>,
    /// The point in deck units.
    pub x: Vec<f64>,
    /// sha256 of the run's deck.
    pub deck_hash: String,
    /// Quantity key (`sigma_c_pa`, ...) -> value (SI units), for every target quantity
    /// the run has (E is absent without a fit band).
    pub values: BTreeMap<String, f64>,
    /// The peak is the curve's last point (sigma_c is a lower bound).
    pub peak_at_end_of_curve: bool,
    /// The run failed: its error (then `values` is empty).
    pub error: Option<String>,
    /// Wall time (s).
    pub wall_s: f64,
    /// Backend that ran it.
    pub backend: String,
}

impl run_folder::RunRecord for RunRecord {
    fn id(&self) -> &str {
        &self.id
    }
    fn deck_hash(&self) -> &str {
        &self.deck_hash
    }
}

impl From<WriteError> for CalibError {
    fn from(e: WriteError) -> Self {
        CalibError::io(&e.path, e.source)
    }
}

/// A calibration's folder.
#[derive(Clone, Debug)]
pub struct CalibStore {
    /// The folder.
    pub dir: PathBuf,
}

impl CalibStore {
    /// Opens `dir` for `spec`: creates it and writes `calibration.toml` (resolved), or,
    /// if it holds a calibration already, checks that it is the same one and refuses
    /// otherwise. Returns the store and the resolved calibration.
    pub fn create_or_open(dir: &Path, spec: &CalibSpec) -> Result<(CalibStore, CalibSpec), CalibError> {
        let resolved = spec.resolved()?;
        let p = dir.join(CALIB_FILE);
        if p.exists() {
            let text = std::fs::read_to_string(&p).map_err(|e| CalibError::io(&p, e))?;
            let stored = CalibSpec::from_toml(&text, &p.display().to_string(), None)?;
            if !stored.same_calibration(&resolved) {
                let diff = first_difference(&stored.to_toml(), &resolved.to_toml());
                return Err(CalibError::Store(format!(
                    "{} holds another calibration ({diff}); give another --out, or the same file to resume it",
                    dir.display()
                )));
            }
        } else {
            RunFolder::new(dir).create()?;
            write_atomic(&p, resolved.to_toml().as_bytes()).map_err(|e| CalibError::io(&p, e))?;
        }
        Ok((CalibStore { dir: dir.to_path_buf() }, resolved))
    }

    /// The folder of a run.
    pub fn run_dir(&self, id: &str) -> PathBuf {
        self.runs().dir(id)
    }

    /// The checkpoint of a run while it runs.
    pub fn checkpoint_path(&self, id: &str) -> PathBuf {
        self.runs().checkpoint_path(id)
    }

    /// The stored record of run `id` with this deck hash, if complete.
    pub fn load(&self, id: &str, deck_hash: &str) -> Option<RunRecord> {
        self.runs().load(id, deck_hash)
    }

    /// Stores a finished run: its `files` (name, bytes) first, then `result.json`.
    pub fn write_run(&self, record: &RunRecord, files: &[(String, Vec<u8>)]) -> Result<(), CalibError> {
        Ok(self.runs().store(record, files)?)
    }

    fn runs(&self) -> RunFolder {
        RunFolder::new(&self.dir)
    }

    /// Writes a file of the folder (relative path; its parent folder is created).
    pub fn write_file(&self, rel: &str, bytes: &[u8]) -> Result<PathBuf, CalibError> {
        let p = self.dir.join(rel);
        if let Some(parent) = p.parent() {
            std::fs::create_dir_all(parent).map_err(|e| CalibError::io(parent, e))?;
        }
        write_atomic(&p, bytes).map_err(|e| CalibError::io(&p, e))?;
        Ok(p)
    }

    /// Writes a value as pretty JSON.
    pub fn write_json<T: Serialize>(&self, rel: &str, v: &T) -> Result<PathBuf, CalibError> {
        self.write_file(rel, &pretty_json(v))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(id: &str) -> RunRecord {
        RunRecord {
            id: id.into(),
            batch: 0,
            point: 1,
            realization: 2,
            seed: 2,
            u: vec![0.25],
            x: vec![0.025],
            deck_hash: "h".into(),
            values: [("sigma_c_pa".to_string(), 1.2345678901234567e8)].into_iter().collect(),
            peak_at_end_of_curve: false,
            error: None,
            wall_s: 1.0,
            backend: "cpu".into(),
        }
    }

    /// A stored run reads back with its id and hash, and is absent under
    /// another hash; a folder of another calibration is refused.
    #[test]
    fn runs_round_trip_and_another_calibration_is_refused() {
        let tmp = tempfile::tempdir().unwrap();
        let spec = CalibSpec::load("example").unwrap();
        let (st, _) = CalibStore::create_or_open(tmp.path(), &spec).unwrap();
        let r = record("b00-p01-r2");
        st.write_run(&r, &[("summary.json".into(), b"{}".to_vec())]).unwrap();
        // serde_json reads a float back to within an ulp (its default parser is not the
        // round-trip one), so the values are compared to 1e-15 relative; the driver reads
        // every run back from the folder, so a fresh and a resumed calibration see the
        // same numbers.
        let back = st.load("b00-p01-r2", "h").unwrap();
        let (a, b) = (back.values["sigma_c_pa"], r.values["sigma_c_pa"]);
        assert!((a - b).abs() <= 1e-15 * b, "{a} {b}");
        assert_eq!(RunRecord { values: r.values.clone(), ..back }, r);
        assert_eq!(st.load("b00-p01-r2", "other"), None);
        assert!(st.run_dir("b00-p01-r2").join("summary.json").is_file());
        CalibStore::create_or_open(tmp.path(), &spec).unwrap();
        let mut other = spec.clone();
        other.budget_runs += 3;
        let e = CalibStore::create_or_open(tmp.path(), &other).unwrap_err().to_string();
        assert!(e.contains("holds another calibration (stored `budget_runs = 96`, asked `budget_runs = 99`)"), "{e}");
    }
}
