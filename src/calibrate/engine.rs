//! The seam between the calibration (which decides what to run) and the engines: an
//! [`Evaluator`] runs a batch of decks and reports each run as it finishes. The one
//! used by `bdem calibrate` is [`StudyEvaluator`], the study's runner
//! ([`crate::study::runner::run_jobs`]: parallel runs on the CPU cores, or the batched
//! CUDA runner); the tests also use synthetic evaluators (a known law, no engine).

use super::error::CalibError;
use super::quantity::{scalar_quantities, stress_key, Quantity};
use crate::deck::Deck;
use crate::output::run_dir::run_files;
use crate::protocol::{RunError, RunResult};
use crate::study::runner::{run_jobs, Job, StudyBackend};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Duration;

/// One run to make.
#[derive(Clone, Debug)]
pub struct PlannedRun {
    /// Run id (its folder name).
    pub id: String,
    /// The resolved deck (the point's parameters, the realization's seed).
    pub deck: Deck,
    /// Where it keeps its checkpoint while running (None: no checkpoints).
    pub checkpoint: Option<PathBuf>,
}

/// What a finished run gives the calibration.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// Quantity key -> value (SI units, positive): every quantity a target may name that
    /// the run has ([`super::spec::Quantity::of`]).
    pub values: BTreeMap<String, f64>,
    /// The peak is the curve's last point.
    pub peak_at_end_of_curve: bool,
    /// Wall time (s).
    pub wall_s: f64,
    /// Files to store in the run's folder (name, bytes).
    pub files: Vec<(String, Vec<u8>)>,
}

/// Called once per finished run, from any thread: the run and its outcome or error.
pub type OnRun<'a> = dyn Fn(&PlannedRun, Result<Outcome, String>) + Sync + 'a;

/// Runs decks.
pub trait Evaluator: Sync {
    /// The backend's name ("cpu", "cuda", or a test's).
    fn name(&self) -> String;
    /// The device, in words.
    fn device(&self) -> String;
    /// Runs every run, calling `on_done` as each finishes. Err: the backend could not run
    /// at all (or, in tests, was stopped).
    fn run(&self, runs: &[PlannedRun], on_done: &OnRun) -> Result<(), CalibError>;
}

/// The study's runner as an evaluator.
#[derive(Clone, Debug)]
pub struct StudyEvaluator {
    /// CPU (threads) or CUDA (devices).
    pub backend: StudyBackend,
    /// The strains at which each run reports its stress (the calibration's
    /// `stress_at_strain_pa` targets; empty without them).
    pub strains: Vec<f64>,
}

/// The outcome of a finished run: its quantities (every scalar one, and the stress at
/// each of `strains`) and the data files `bdem run` writes ([`run_files`]).
pub fn outcome_of(r: &RunResult, wall: Duration, strains: &[f64]) -> Outcome {
    let s = &r.summary;
    let mut values: BTreeMap<String, f64> =
        scalar_quantities().filter_map(|q| q.of(r, None).map(|v| (q.key().to_string(), v))).collect();
    for &e in strains {
        if let Some(v) = Quantity::StressAtStrainPa.of(r, Some(e)) {
            values.insert(stress_key(e), v);
        }
    }
    Outcome { values, peak_at_end_of_curve: s.peak_at_end_of_curve, wall_s: wall.as_secs_f64(), files: run_files(r) }
}

impl Evaluator for StudyEvaluator {
    fn name(&self) -> String {
        self.backend.name().to_string()
    }

    fn device(&self) -> String {
        self.backend.device()
    }

    fn run(&self, runs: &[PlannedRun], on_done: &OnRun) -> Result<(), CalibError> {
        let jobs: Vec<Job> = runs
            .iter()
            .enumerate()
            .map(|(index, r)| Job {
                id: r.id.clone(),
                index,
                deck: r.deck.clone(),
                frames: None,
                checkpoint: r.checkpoint.clone(),
            })
            .collect();
        let done = |job: &Job, res: Result<RunResult, RunError>, wall: Duration| {
            // As in the study: a run that reached the contact law's validity limit is a
            // result (its curve up to the last good record), not a failure.
            let res = match res {
                Err(RunError::Unstable { what, last_good: Some(good) }) if what.validity_limit => {
                    Ok(good.finish_stopped(&what))
                }
                other => other,
            };
            on_done(&runs[job.index], res.map(|r| outcome_of(&r, wall, &self.strains)).map_err(|e| e.to_string()));
        };
        run_jobs(&jobs, &self.backend, &done, &|_| {})?;
        Ok(())
    }
}
