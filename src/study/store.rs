//! The output folder of a study, resumable and mergeable:
//!
//! ```text
//! DIR/study.toml                 the resolved study (base deck inlined): what the folder holds
//! DIR/runs/<id>/deck.toml        the run's resolved deck
//! DIR/runs/<id>/stress_strain.csv, breaks.csv, summary.json   as `bdem run` writes them
//! DIR/runs/<id>/result.json      the study's row of the run, written last: the run is
//!                                complete exactly when this file exists and parses, and its
//!                                deck hash is the run's
//! DIR/runs/<id>/failed.json      the error of a run that failed (replaced by a later success)
//! DIR/runs/<id>/vtk/             frames of the Fig. 2 run only
//! DIR/runs/<id>/checkpoint.bin   the state of a run still running (every
//!                                BDEM_STUDY_CHECKPOINT_S, default 120 s); a killed study
//!                                goes on from it; removed when the run's result is stored
//!                                (kept with a failure, for --retry-failed)
//! DIR/sessions/<session>.json    one per `bdem study run` (or shard): wall time, backend, device
//! DIR/results.csv, report.md, regression.json, figures/   built from the complete runs
//! ```
//!
//! Every file is written atomically ([`crate::output::write_atomic`]), so a killed study
//! leaves whole files and no run is counted that did not finish. On resume the complete
//! runs are skipped; a run that was in progress when the study was killed has no
//! `result.json` and is run again from its start (runs are deterministic, so it gives the
//! same numbers).

use super::run_folder::{first_difference, RunFolder, RunRecord, WriteError};
pub use super::run_folder::{CHECKPOINT_FILE, RESULT_FILE, RUNS_DIR};
use super::spec::{RunSpec, Shard, StudyError, StudySpec};
use crate::io_error::IoError;
use crate::output::run_dir::run_files;
use crate::output::{pretty_json, write_atomic};
use crate::protocol::RunResult;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The resolved study of an output folder.
pub const STUDY_FILE: &str = "study.toml";
/// [`RunRow::stop`] of a run that reached the contact law's validity limit.
pub const STOP_VALIDITY_LIMIT: &str = "validity_limit";

/// A failed run's error.
pub const FAILED_FILE: &str = "failed.json";

/// Folder of the session records.
pub const SESSIONS_DIR: &str = "sessions";

/// One run's row: what `results.csv` holds (units in the names).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunRow {
    /// Run id (its folder name).
    pub id: String,
    /// Position in the study's expansion.
    pub index: usize,
    /// Realization (1-based).
    pub realization: u32,
    /// sample.seed.
    pub seed: u64,
    /// Axis name -> value.
    pub values: BTreeMap<String, f64>,
    /// Material particles.
    pub n_particles: usize,
    /// Young's modulus E (Pa); None when the fit band had fewer than 2 points.
    pub youngs_modulus_pa: Option<f64>,
    /// Compressive strength sigma_c (Pa).
    pub sigma_c_pa: f64,
    /// Strain at the peak (-).
    pub eps_at_peak: f64,
    /// The maximum is the last point of the curve (sigma_c is then a lower bound).
    pub peak_at_end_of_curve: bool,
    /// Points in the E fit band.
    pub e_fit_points: usize,
    /// Bonds formed.
    pub n_bonds_formed: usize,
    /// Bonds broken in tension during compression.
    pub broken_tension: usize,
    /// Bonds broken in shear during compression.
    pub broken_shear: usize,
    /// Bonds broken in tension before compression (relaxation after bonding).
    pub broken_before_loading_tension: usize,
    /// Bonds broken in shear before compression.
    pub broken_before_loading_shear: usize,
    /// Strain at the end of the run.
    pub final_eps_yy: f64,
    /// Why the run ended: "eps_max" (the strain limit `loading.eps_max`), "softened" (the
    /// early stop `loading.stop_below_peak_fraction`) or "validity_limit" (the watchdog
    /// found the contact law's validity limit, [`crate::physics::watchdog::Instability::validity_limit`]:
    /// the curve up to the last good record is kept; if the maximum is its last point,
    /// sigma_c is a lower bound). Empty in rows of studies stored before this column.
    #[serde(default)]
    pub stop: String,
    /// Time step (s).
    pub dt_s: f64,
    /// Top-wall speed (m/s).
    pub wall_speed_m_per_s: f64,
    /// Steps of settling + relaxation + compression.
    pub steps_total: u64,
    /// Wall time of the run (s).
    pub wall_s: f64,
    /// Backend that ran it ("cpu", "cuda").
    pub backend: String,
    /// sha256 of the run's resolved deck.
    pub deck_hash: String,
    /// bdem version.
    pub bdem_version: String,
    /// git commit of the binary, if known.
    pub git_commit: Option<String>,
    /// E three ways ([`crate::physics::measure::EForms`]), not stored in `result.json` (whose bytes
    /// stay as they were): `bdem study report` computes them from each run's curve
    /// ([`super::eforms::fill`]), for runs stored before too.
    #[serde(skip)]
    pub e_forms: Option<crate::physics::measure::EForms>,
    /// The quasi-static indicator at the peak ([`crate::physics::measure::wall_imbalance`], -), not
    /// stored in `result.json` either: from the run's summary, or from its curve at report
    /// time ([`super::eforms::fill`]); None when undefined or not recorded.
    #[serde(skip)]
    pub wall_imbalance: Option<f64>,
    /// Whether the run's curve has the bottom wall's stress (runs stored before bdem
    /// recorded it have not).
    #[serde(skip)]
    pub bottom_wall_recorded: bool,
}

impl RunRow {
    /// The row of a finished run.
    pub fn new(run: &RunSpec, r: &RunResult, wall: Duration, backend: &str) -> RunRow {
        let s = &r.summary;
        // The study counts every watchdog stop it stores as the validity limit (the others
        // are failures and never reach a row).
        let stop = if s.stopped_by.is_some() { STOP_VALIDITY_LIMIT } else { s.stop };
        RunRow {
            id: run.id.clone(),
            index: run.index,
            realization: run.realization,
            seed: run.seed,
            values: run.values.iter().cloned().collect(),
            n_particles: s.n_particles,
            youngs_modulus_pa: s.youngs_modulus_pa,
            sigma_c_pa: s.sigma_c_pa,
            eps_at_peak: s.eps_at_peak,
            peak_at_end_of_curve: s.peak_at_end_of_curve,
            e_fit_points: s.e_fit_points,
            n_bonds_formed: s.n_bonds_formed,
            broken_tension: s.broken_tension - s.broken_before_loading_tension,
            broken_shear: s.broken_shear - s.broken_before_loading_shear,
            broken_before_loading_tension: s.broken_before_loading_tension,
            broken_before_loading_shear: s.broken_before_loading_shear,
            final_eps_yy: s.final_eps_yy,
            stop: stop.to_string(),
            dt_s: s.dt_s,
            wall_speed_m_per_s: s.wall_speed_m_per_s,
            steps_total: s.steps.settle + s.steps.post_bond + s.steps.compression,
            wall_s: wall.as_secs_f64(),
            backend: backend.to_string(),
            deck_hash: s.deck_hash.clone(),
            bdem_version: s.bdem_version.clone(),
            git_commit: s.git_commit.clone(),
            e_forms: Some(s.e_forms),
            wall_imbalance: s.wall_imbalance_at_peak,
            bottom_wall_recorded: true,
        }
    }

    /// The value of an axis.
    pub fn value(&self, axis: &str) -> f64 {
        self.values.get(axis).copied().unwrap_or(f64::NAN)
    }
}

impl RunRecord for RunRow {
    fn id(&self) -> &str {
        &self.id
    }
    fn deck_hash(&self) -> &str {
        &self.deck_hash
    }
}

/// The record of a failed run (`failed.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FailedRun {
    /// Run id.
    pub id: String,
    /// The error.
    pub error: String,
    /// Wall time until the failure (s).
    pub wall_s: f64,
    /// Backend that ran it.
    pub backend: String,
    /// sha256 of the run's deck.
    pub deck_hash: String,
}

/// Where a run stands.
#[derive(Clone, Debug, PartialEq)]
pub enum RunState {
    /// Complete, with its row.
    Done(Box<RunRow>),
    /// Failed, with the error.
    Failed(FailedRun),
    /// Not run yet (or killed while running).
    Pending,
}

/// One `bdem study run` invocation (or one shard), rewritten after each finished run so
/// that a killed session still counts its time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Session {
    /// Unique id: start time (unix s), process id, shard.
    pub id: String,
    /// Start time (seconds since the Unix epoch).
    pub started_unix_s: u64,
    /// Wall time from the start to the last finished run (s).
    pub wall_s: f64,
    /// Backend ("cpu", "cuda").
    pub backend: String,
    /// Device: the CPU model and thread count, or the GPU's name.
    pub device: String,
    /// Host name, if known.
    pub host: String,
    /// `--shard`, if any.
    pub shard: Option<Shard>,
    /// Runs this session was to run.
    pub runs_planned: usize,
    /// Runs it completed.
    pub runs_done: usize,
    /// Runs that failed.
    pub runs_failed: usize,
    /// bdem version.
    pub bdem_version: String,
    /// Where each batch's time went (batched backends; empty on the CPU).
    #[serde(default)]
    pub batches: Vec<crate::study::runner::BatchTiming>,
}

/// Counts of [`Store::status`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Status {
    /// Runs in the study (or the shard asked about).
    pub total: usize,
    /// Complete.
    pub done: usize,
    /// Failed (with their ids and errors).
    pub failed: Vec<FailedRun>,
    /// Neither.
    pub pending: Vec<String>,
    /// Sum of the complete runs' wall times (s).
    pub run_wall_s: f64,
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> StudyError + '_ {
    move |e| StudyError::Io(IoError::at(path, e))
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), StudyError> {
    write_atomic(path, bytes).map_err(io_err(path))
}

impl From<WriteError> for StudyError {
    fn from(e: WriteError) -> Self {
        StudyError::Io(IoError::at(&e.path, e.source))
    }
}

/// A study's output folder.
#[derive(Clone, Debug)]
pub struct Store {
    /// The folder.
    pub dir: PathBuf,
    /// Its resolved study.
    pub spec: StudySpec,
}

impl Store {
    /// Opens `dir` for `spec` (resolved here): creates it and writes `study.toml`, or, if
    /// it already holds a study, checks that it is the same one (the same runs and decks)
    /// and refuses otherwise.
    pub fn create_or_open(dir: &Path, spec: &StudySpec) -> Result<Store, StudyError> {
        let resolved = spec.resolved()?;
        let p = dir.join(STUDY_FILE);
        if p.exists() {
            let stored = Store::open(dir)?;
            if !stored.spec.same_experiment(&resolved) {
                let diff = first_difference(&stored.spec.to_toml(), &resolved.to_toml());
                return Err(StudyError::Other(format!(
                    "{} holds another study ({diff}); resume it with `bdem study run --out {}` and no study \
                     options, or give another --out",
                    dir.display(),
                    dir.display()
                )));
            }
            return Ok(stored);
        }
        RunFolder::new(dir).create()?;
        write(&p, resolved.to_toml().as_bytes())?;
        Ok(Store { dir: dir.to_path_buf(), spec: resolved })
    }

    /// Opens an existing study folder.
    pub fn open(dir: &Path) -> Result<Store, StudyError> {
        let p = dir.join(STUDY_FILE);
        let text = std::fs::read_to_string(&p).map_err(|e| {
            StudyError::Io(IoError::at(
                &p,
                format!("{e} (is {} a study folder made by `bdem study run`?)", dir.display()),
            ))
        })?;
        let spec = StudySpec::from_toml(&text, &p.display().to_string(), None)?;
        Ok(Store { dir: dir.to_path_buf(), spec })
    }

    /// The checkpoint of run `id` while it runs (`runs/<id>/checkpoint.bin`; removed when
    /// its result is stored, kept with a failure: a device error mid-batch then costs
    /// nothing, and `--retry-failed` goes on from it).
    pub fn checkpoint_path(&self, id: &str) -> PathBuf {
        self.runs().checkpoint_path(id)
    }

    /// The folder of a run.
    pub fn run_dir(&self, id: &str) -> PathBuf {
        self.runs().dir(id)
    }

    fn runs(&self) -> RunFolder {
        RunFolder::new(&self.dir)
    }

    /// Where a run stands (a `result.json` whose id or deck hash is not the run's is
    /// treated as absent).
    pub fn state(&self, run: &RunSpec) -> RunState {
        let hash = run.deck.hash();
        if let Some(row) = self.runs().load::<RunRow>(&run.id, &hash) {
            return RunState::Done(Box::new(row));
        }
        let failed = std::fs::read_to_string(self.run_dir(&run.id).join(FAILED_FILE))
            .ok()
            .and_then(|text| serde_json::from_str::<FailedRun>(&text).ok());
        match failed {
            Some(f) if f.id == run.id && f.deck_hash == hash => RunState::Failed(f),
            _ => RunState::Pending,
        }
    }

    /// Stores a finished run: [`run_files`], then `result.json` last (through
    /// [`RunFolder::store`]); a `failed.json` of an earlier try is removed.
    pub fn write_result(
        &self,
        run: &RunSpec,
        r: &RunResult,
        wall: Duration,
        backend: &str,
    ) -> Result<RunRow, StudyError> {
        let row = RunRow::new(run, r, wall, backend);
        self.runs().store(&row, &run_files(r))?;
        let _ = std::fs::remove_file(self.run_dir(&run.id).join(FAILED_FILE));
        Ok(row)
    }

    /// Stores the error of a failed run.
    pub fn write_failure(&self, run: &RunSpec, error: &str, wall: Duration, backend: &str) -> Result<(), StudyError> {
        let d = self.run_dir(&run.id);
        std::fs::create_dir_all(&d).map_err(io_err(&d))?;
        let f = FailedRun {
            id: run.id.clone(),
            error: error.to_string(),
            wall_s: wall.as_secs_f64(),
            backend: backend.to_string(),
            deck_hash: run.deck.hash(),
        };
        write(&d.join(FAILED_FILE), &pretty_json(&f))
    }

    /// What is done among `runs`.
    pub fn status(&self, runs: &[RunSpec]) -> Status {
        let mut s = Status { total: runs.len(), ..Status::default() };
        for r in runs {
            match self.state(r) {
                RunState::Done(row) => {
                    s.done += 1;
                    s.run_wall_s += row.wall_s;
                }
                RunState::Failed(f) => s.failed.push(f),
                RunState::Pending => s.pending.push(r.id.clone()),
            }
        }
        s
    }

    /// The rows of the complete runs among `runs`, in run order.
    pub fn rows(&self, runs: &[RunSpec]) -> Vec<RunRow> {
        runs.iter()
            .filter_map(|r| match self.state(r) {
                RunState::Done(row) => Some(*row),
                _ => None,
            })
            .collect()
    }

    /// Writes (replaces) a session record.
    pub fn write_session(&self, s: &Session) -> Result<(), StudyError> {
        let d = self.dir.join(SESSIONS_DIR);
        std::fs::create_dir_all(&d).map_err(io_err(&d))?;
        write(&d.join(format!("{}.json", s.id)), &pretty_json(s))
    }

    /// Every session record, oldest first.
    pub fn sessions(&self) -> Vec<Session> {
        let mut v: Vec<Session> = std::fs::read_dir(self.dir.join(SESSIONS_DIR))
            .into_iter()
            .flatten()
            .flatten()
            .filter(|e| e.path().extension().is_some_and(|x| x == "json"))
            .filter_map(|e| serde_json::from_str(&std::fs::read_to_string(e.path()).ok()?).ok())
            .collect();
        v.sort_by(|a: &Session, b| (a.started_unix_s, &a.id).cmp(&(b.started_unix_s, &b.id)));
        v
    }

    /// Copies the complete runs and the sessions of another folder of the same study
    /// (a shard's) into this one. A run already complete here is kept. Each run folder is
    /// copied under a temporary name and renamed, so a killed merge leaves no half run.
    /// Returns (runs copied, runs already here).
    pub fn merge_from(&self, src: &Path, runs: &[RunSpec]) -> Result<(usize, usize), StudyError> {
        let other = Store::open(src)?;
        if !other.spec.same_experiment(&self.spec) {
            return Err(StudyError::Other(format!(
                "{} holds another study than {} (their study.toml differ): only shards of one study can be merged",
                src.display(),
                self.dir.display()
            )));
        }
        let (mut copied, mut here) = (0, 0);
        for r in runs {
            if !matches!(other.state(r), RunState::Done(_)) {
                continue;
            }
            if matches!(self.state(r), RunState::Done(_)) {
                here += 1;
                continue;
            }
            let to = self.run_dir(&r.id);
            let tmp = self.dir.join(RUNS_DIR).join(format!(".{}.merge-tmp", r.id));
            let _ = std::fs::remove_dir_all(&tmp);
            copy_dir(&other.run_dir(&r.id), &tmp)?;
            let _ = std::fs::remove_dir_all(&to);
            std::fs::rename(&tmp, &to).map_err(io_err(&to))?;
            copied += 1;
        }
        for s in other.sessions() {
            self.write_session(&s)?;
        }
        Ok((copied, here))
    }
}

fn copy_dir(from: &Path, to: &Path) -> Result<(), StudyError> {
    std::fs::create_dir_all(to).map_err(io_err(to))?;
    for e in std::fs::read_dir(from).map_err(io_err(from))? {
        let e = e.map_err(io_err(from))?;
        let p = e.path();
        let name = e.file_name();
        if name.to_string_lossy().ends_with(".tmp") {
            continue;
        }
        let q = to.join(&name);
        if e.file_type().map_err(io_err(&p))?.is_dir() {
            copy_dir(&p, &q)?;
        } else {
            std::fs::copy(&p, &q).map_err(io_err(&p))?;
        }
    }
    Ok(())
}
