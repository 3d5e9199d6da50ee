//! Running, resuming and inspecting a study as library calls: what `bdem study run` and
//! `bdem study status` do, with typed results and errors, for the command line
//! ([`super::cli`], which prints them) and for the Python package (`bdem.study`,
//! `bdem.study_status`).
//!
//! * [`SpecChoice`]: which study, and the options that shrink it (`--realizations`,
//!   `--subset`, `--particles`, `--set`); [`open_for_run`] opens or creates its folder.
//! * [`run`]: the backend chosen, the folder opened, the runs not yet complete (of the
//!   shard) run, each stored as it finishes, the session recorded, then results.csv, the
//!   figures and report.md built (not for a shard). It reports as it goes through
//!   [`Event`]s and can be stopped between runs ([`RunOptions::stop`]).
//! * [`status`]: the counts and states of a study folder ([`StudyStatus`]).

use super::figures::figure2_run;
use super::report::{self, Built};
use super::runner::{run_jobs_until, BatchTiming, FrameRequest, Job, StudyBackend};
use super::spec::{RunSpec, Shard, StudyError, StudySpec};
use super::store::{FailedRun, RunRow, RunState, Session, Store, STOP_VALIDITY_LIMIT, STUDY_FILE};
use crate::backend::{BackendChoice, BackendError};
use crate::protocol::{RunError, RunResult};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Why a study could not be run or inspected. Runs that fail are no error: they are
/// stored as failed and counted in the [`Outcome`].
#[derive(Debug, thiserror::Error)]
pub enum DriverError {
    /// The study, its folder or an option was refused, or a file of the folder could not
    /// be read or written.
    #[error(transparent)]
    Study(#[from] StudyError),
    /// The backend asked for cannot run (no CUDA device, `gpus` with the CPU, a deck the
    /// kernels cannot run).
    #[error(transparent)]
    Backend(#[from] BackendError),
    /// An option out of its range: the option, its value and what is allowed.
    #[error("{option} = {value} is out of range: allowed {allowed}")]
    Option {
        /// The option's name.
        option: String,
        /// The value given.
        value: String,
        /// What is allowed, in words.
        allowed: String,
    },
    /// Runs finished but could not be stored (their result or failure record not
    /// written): one line per run, `ID: error`.
    #[error("{} runs could not be stored:\n{}", .0.len(), .0.join("\n"))]
    NotStored(Vec<String>),
    /// results.csv, the figures or report.md could not be built.
    #[error("{0}")]
    Report(#[from] super::report::ReportError),
}

/// Which study to run: an embedded study or a study file, and the options that make a
/// smaller one from it (applied in the order particles, sets, subsets, realizations).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SpecChoice {
    /// An embedded study (`paper`) or a study file; None: the study already in the
    /// folder, else `paper`.
    pub study: Option<String>,
    /// Realizations per combination (overrides the study's).
    pub realizations: Option<u32>,
    /// Keep only these values of an axis, `AXIS=V1,V2` (axis name or deck key; one axis
    /// each).
    pub subset: Vec<String>,
    /// N particles per sample, in a box scaled by sqrt(N / N_base) each way.
    pub particles: Option<usize>,
    /// Overrides of the base deck, `KEY=VALUE`.
    pub set: Vec<String>,
}

impl SpecChoice {
    /// True when any option changes the study (realizations, subsets, particles, sets).
    pub fn has_modifiers(&self) -> bool {
        self.realizations.is_some() || !self.subset.is_empty() || self.particles.is_some() || !self.set.is_empty()
    }

    /// The study with the options applied (particles first, then sets, subsets,
    /// realizations), validated.
    pub fn resolve(&self) -> Result<StudySpec, StudyError> {
        let name = self.study.as_deref().unwrap_or("paper");
        let mut s = StudySpec::load(name)?;
        if let Some(n) = self.particles {
            s.set_particles(n)?;
        }
        for x in &self.set {
            s.add_set(x)?;
        }
        for x in &self.subset {
            s.apply_subset(x)?;
        }
        if let Some(r) = self.realizations {
            s.set_realizations(r)?;
        }
        s.validate()?;
        Ok(s)
    }
}

/// The folder of a study run: `out` as it is when it holds a study and no study or option
/// is given (a resume), else the study resolved from `spec` in `out` (default
/// `out/study/NAME`), created, or opened when it holds the same study (else refused).
pub fn open_for_run(spec: &SpecChoice, out: Option<&Path>) -> Result<Store, StudyError> {
    if let Some(out) = out {
        if spec.study.is_none() && !spec.has_modifiers() && out.join(STUDY_FILE).exists() {
            return Store::open(out);
        }
    }
    let resolved = spec.resolve()?;
    let out = out.map(Path::to_path_buf).unwrap_or_else(|| PathBuf::from("out/study").join(&resolved.name));
    Store::create_or_open(&out, &resolved)
}

/// How to run a study ([`run`]); the options of `bdem study run`.
#[derive(Clone, Debug)]
pub struct RunOptions<'a> {
    /// Only this shard's runs (None: all).
    pub shard: Option<Shard>,
    /// cpu, cuda or auto (CUDA when a device is usable, else the CPU).
    pub backend: BackendChoice,
    /// CPU threads in all (>= 1; None: all cores).
    pub threads: Option<usize>,
    /// The GPUs, `all` or ordinals `0,1,3` (implies CUDA; None: device 0).
    pub gpus: Option<String>,
    /// Run again the runs that failed (by default a failed run is kept failed).
    pub retry_failed: bool,
    /// Set from another thread to stop ([`super::runner::run_jobs_until`]): on the CPU no
    /// run is started after it is seen and the runs under way finish and are stored; on
    /// CUDA each device's segment under way ends and its unfinished runs are checkpointed
    /// as after every segment. The study folder stays resumable; [`run`] then returns with
    /// [`Outcome::stopped`] and builds no table. None: never stopped.
    pub stop: Option<&'a AtomicBool>,
}

impl Default for RunOptions<'_> {
    fn default() -> Self {
        RunOptions {
            shard: None,
            backend: BackendChoice::Auto,
            threads: None,
            gpus: None,
            retry_failed: false,
            stop: None,
        }
    }
}

/// What [`run`] is about to do, before any run.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// The study's name.
    pub name: String,
    /// Its folder.
    pub dir: PathBuf,
    /// Runs in the whole study.
    pub runs: usize,
    /// The shard, with its runs, if one was asked.
    pub shard: Option<(Shard, usize)>,
    /// Runs (of the shard) complete before this session.
    pub done_before: usize,
    /// Runs (of the shard) failed before and kept failed (not run again).
    pub failed_kept: usize,
    /// Runs to do now.
    pub to_run: usize,
    /// "cpu" or "cuda".
    pub backend: &'static str,
    /// The device, in words (CPU model and threads, or the GPUs).
    pub device: String,
}

impl std::fmt::Display for Plan {
    /// The line `bdem study run` starts with.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "study {} in {}: {} runs{}, {} complete, {} failed (kept; --retry-failed runs them again), {} to run on {} \
             ({})",
            self.name,
            self.dir.display(),
            self.runs,
            self.shard.map(|(s, n)| format!(", shard {s}: {n}")).unwrap_or_default(),
            self.done_before,
            self.failed_kept,
            self.to_run,
            self.backend,
            self.device
        )
    }
}

/// How one run of a session ended.
#[derive(Clone, Debug, PartialEq)]
pub enum RunEnd {
    /// Complete and stored, with its row.
    Stored(Box<RunRow>),
    /// Failed (and stored as failed): the error.
    Failed(String),
    /// Complete but not stored: the error (the session then ends in
    /// [`DriverError::NotStored`]).
    NotStored(String),
}

/// One run of a session ended ([`Event::Run`]).
#[derive(Clone, Debug, PartialEq)]
pub struct RunEnded {
    /// The run's id.
    pub id: String,
    /// How it ended.
    pub end: RunEnd,
    /// Its wall time (s).
    pub wall_s: f64,
    /// Runs of this session ended so far, this one included (stored or failed).
    pub ended: usize,
    /// Runs this session is to do.
    pub of: usize,
}

impl std::fmt::Display for RunEnded {
    /// The line `bdem study run` prints for the run, without its `[k/n]` counter.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.end {
            RunEnd::Stored(row) => write!(
                f,
                "{}: sigma_c = {:.4} MPa at eps = {:.4}{}{}, E = {}, {:.1} s",
                self.id,
                row.sigma_c_pa / 1e6,
                row.eps_at_peak,
                if row.peak_at_end_of_curve { " (end of curve)" } else { "" },
                if row.stop == STOP_VALIDITY_LIMIT {
                    format!(" (validity limit at eps {:.4})", row.final_eps_yy)
                } else {
                    String::new()
                },
                row.youngs_modulus_pa.map(|e| format!("{:.4} GPa", e / 1e9)).unwrap_or("n/a".into()),
                self.wall_s
            ),
            RunEnd::Failed(msg) => write!(f, "{}: FAILED: {}", self.id, msg.lines().next().unwrap_or("")),
            RunEnd::NotStored(e) => write!(f, "{}: cannot store: {e}", self.id),
        }
    }
}

/// The line `bdem study run` prints for a device segment: its samples and worker, where
/// its time went, the particle-steps per second while it ran.
pub fn segment_line(t: &BatchTiming) -> String {
    format!(
        "segment of {} on {}: preparation {:.1} s, device setup {:.1} s, run {:.1} s ({:.3e} particle-steps/s), \
         finish {:.1} s, checkpoints {:.1} s",
        t.samples,
        t.worker,
        t.prep_s,
        t.setup_s,
        t.run_s,
        t.material_particle_steps as f64 / t.run_s.max(1e-9),
        t.finish_s,
        t.checkpoint_s
    )
}

/// What [`run`] tells as it goes, in order: at most one `Fallback`, the `Plan`, a `Run`
/// per run that ended (from the runner's threads, one at a time) and on CUDA a `Segment`
/// per device segment, then `Finished` before the tables are built.
#[derive(Clone, Copy, Debug)]
pub enum Event<'a> {
    /// `auto` runs on the CPU: why (the note `bdem study run` prints).
    Fallback(&'a str),
    /// The plan, before any run.
    Plan(&'a Plan),
    /// A run ended.
    Run(&'a RunEnded),
    /// A device segment ended: where its time went.
    Segment(&'a BatchTiming),
    /// Every run of the session ended (or the session was stopped): runs stored, runs
    /// failed, wall time (s).
    Finished {
        /// Runs complete and stored in this session.
        done: usize,
        /// Runs failed in this session.
        failed: usize,
        /// Wall time of the session (s).
        wall_s: f64,
    },
}

/// What [`run`] did.
#[derive(Debug)]
pub struct Outcome {
    /// The study folder (its dir and resolved study).
    pub store: Store,
    /// What was planned.
    pub plan: Plan,
    /// Runs complete and stored in this session.
    pub runs_done: usize,
    /// Runs failed in this session (stored as failed).
    pub runs_failed: usize,
    /// Wall time of the session (s).
    pub wall_s: f64,
    /// True when [`RunOptions::stop`] stopped the session before every run was done.
    pub stopped: bool,
    /// results.csv, the figures and report.md, built when the whole study was run (None
    /// for a shard, or when stopped).
    pub built: Option<Built>,
}

impl Outcome {
    /// Failed runs among those of the session's shard: failed now or kept failed.
    pub fn failed_total(&self) -> usize {
        self.runs_failed + self.plan.failed_kept
    }
}

fn now_unix() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0)
}

fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .or_else(|_| std::env::var("HOSTNAME"))
        .unwrap_or_default()
}

/// Runs or resumes a study (`bdem study run`): the backend chosen first (nothing is
/// written for one that cannot run), then the folder opened or created
/// ([`open_for_run`]), the backend checked against the study's deck, every run of the
/// shard that is neither complete nor kept failed run and stored as soon as it ends (a
/// run that reached the contact law's validity limit is complete, its curve up to the
/// last good record), the session record rewritten after each; then, for the whole study
/// and unless stopped, results.csv, the figures and report.md built. `on_event` gets the
/// [`Event`]s (from the runner's threads too).
pub fn run(
    spec: &SpecChoice,
    out: Option<&Path>,
    opts: &RunOptions,
    on_event: &(dyn Fn(Event<'_>) + Sync),
) -> Result<Outcome, DriverError> {
    let t0 = Instant::now();
    let shard = opts.shard;
    let threads = match opts.threads {
        Some(0) => {
            return Err(DriverError::Option {
                option: "threads".into(),
                value: "0".into(),
                allowed: "an integer >= 1 (or none for all cores)".into(),
            })
        }
        Some(n) => n,
        None => std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
    };
    // The devices first (crate::backend::select: the same rules as `bdem run`), so that
    // nothing is written for a backend that cannot run; then what the kernels can run of
    // the study's deck (crate::backend::cuda_supports), before any run (a run failed for
    // it would be kept).
    let selected = crate::backend::select(crate::backend::Requested::Backend(opts.backend), opts.gpus.as_deref())?;
    let store = open_for_run(spec, out)?;
    let spec = &store.spec;
    let selected = selected.for_deck(&spec.base_deck()?)?;
    if let Some(note) = selected.fallback_note() {
        on_event(Event::Fallback(&note));
    }
    let backend = if selected.is_cuda() {
        StudyBackend::Cuda { devices: selected.devices }
    } else {
        StudyBackend::Cpu { threads }
    };
    let runs = spec.expand()?;
    let fig2 = figure2_run(spec).map(|x| x.0);
    let mine: Vec<&RunSpec> = runs.iter().filter(|r| shard.is_none_or(|s| s.contains(r.index))).collect();
    let mut done_before = 0;
    let mut failed_kept = 0;
    let mut todo = Vec::new();
    for r in &mine {
        match store.state(r) {
            RunState::Done(_) => done_before += 1,
            RunState::Failed(_) if !opts.retry_failed => failed_kept += 1,
            _ => todo.push(*r),
        }
    }
    let jobs: Vec<Job> = todo
        .iter()
        .map(|r| Job {
            id: r.id.clone(),
            index: r.index,
            deck: r.deck.clone(),
            frames: (fig2.as_deref() == Some(r.id.as_str())).then(|| FrameRequest {
                dir: store.run_dir(&r.id).join("vtk"),
                strains: spec.figure2.as_ref().map(|f| f.strains.clone()).unwrap_or_default(),
            }),
            checkpoint: (fig2.as_deref() != Some(r.id.as_str())).then(|| store.checkpoint_path(&r.id)),
        })
        .collect();
    let device = backend.device();
    let plan = Plan {
        name: spec.name.clone(),
        dir: store.dir.clone(),
        runs: runs.len(),
        shard: shard.map(|s| (s, mine.len())),
        done_before,
        failed_kept,
        to_run: jobs.len(),
        backend: backend.name(),
        device: device.clone(),
    };
    on_event(Event::Plan(&plan));
    let started = now_unix();
    let session = Mutex::new(Session {
        id: format!(
            "{started}-{}{}",
            std::process::id(),
            shard.map(|s| format!("-shard{}of{}", s.index, s.count)).unwrap_or_default()
        ),
        started_unix_s: started,
        wall_s: 0.0,
        backend: backend.name().into(),
        device,
        host: host_name(),
        shard,
        runs_planned: jobs.len(),
        runs_done: 0,
        runs_failed: 0,
        bdem_version: env!("CARGO_PKG_VERSION").into(),
        batches: Vec::new(),
    });
    if !jobs.is_empty() {
        store.write_session(&session.lock().expect("session lock"))?;
    }
    let by_id: HashMap<&str, &RunSpec> = todo.iter().map(|r| (r.id.as_str(), *r)).collect();
    let errors: Mutex<Vec<String>> = Mutex::new(Vec::new());
    let n_jobs = jobs.len();
    let on_done = |job: &Job, res: Result<RunResult, RunError>, wall: Duration| {
        let run = by_id[job.id.as_str()];
        // A run that reached the contact law's validity limit is a result (its curve up
        // to the last good record, `stop` = validity_limit), not a failure.
        let res = match res {
            Err(RunError::Unstable { what, last_good: Some(good) }) if what.validity_limit => {
                Ok(good.finish_stopped(&what))
            }
            other => other,
        };
        let mut s = session.lock().expect("session lock");
        let end = match res {
            Ok(r) => match store.write_result(run, &r, wall, backend.name()) {
                Ok(row) => {
                    s.runs_done += 1;
                    RunEnd::Stored(Box::new(row))
                }
                Err(e) => {
                    errors.lock().expect("lock").push(format!("{}: {e}", job.id));
                    RunEnd::NotStored(e.to_string())
                }
            },
            Err(e) => {
                s.runs_failed += 1;
                let msg = e.to_string();
                if let Err(w) = store.write_failure(run, &msg, wall, backend.name()) {
                    errors.lock().expect("lock").push(format!("{}: {w}", job.id));
                }
                RunEnd::Failed(msg)
            }
        };
        s.wall_s = t0.elapsed().as_secs_f64();
        if let Err(e) = store.write_session(&s) {
            errors.lock().expect("lock").push(format!("session record: {e}"));
        }
        let ended = RunEnded {
            id: job.id.clone(),
            end,
            wall_s: wall.as_secs_f64(),
            ended: s.runs_done + s.runs_failed,
            of: n_jobs,
        };
        on_event(Event::Run(&ended));
    };
    let on_batch = |t: BatchTiming| {
        let mut s = session.lock().expect("session lock");
        on_event(Event::Segment(&t));
        s.batches.push(t);
        if let Err(e) = store.write_session(&s) {
            errors.lock().expect("lock").push(format!("session record: {e}"));
        }
    };
    let never = AtomicBool::new(false);
    let stopped = run_jobs_until(&jobs, &backend, &on_done, &on_batch, opts.stop.unwrap_or(&never))?;
    let s = session.into_inner().expect("session lock");
    let errors = errors.into_inner().expect("lock");
    if !errors.is_empty() {
        return Err(DriverError::NotStored(errors));
    }
    let wall_s = t0.elapsed().as_secs_f64();
    on_event(Event::Finished { done: s.runs_done, failed: s.runs_failed, wall_s });
    let built = match (shard, stopped) {
        (None, false) => Some(report::build(&store)?),
        _ => None,
    };
    Ok(Outcome { store, plan, runs_done: s.runs_done, runs_failed: s.runs_failed, wall_s, stopped, built })
}

/// Where a pending run's checkpoint is: it goes on from there when run again.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CheckpointAt {
    /// LoadingPhase steps done.
    pub compression_step: u64,
    /// Strain eps_yy of its last record (-).
    pub eps_yy: f64,
}

/// A run not yet complete nor failed.
#[derive(Clone, Debug, PartialEq)]
pub struct PendingRun {
    /// The run's id.
    pub id: String,
    /// True when its folder holds a checkpoint file (readable or not).
    pub has_checkpoint: bool,
    /// The checkpoint's position, when it reads.
    pub checkpoint: Option<CheckpointAt>,
}

/// What `bdem study status` tells of a study folder (or one shard of it).
#[derive(Clone, Debug)]
pub struct StudyStatus {
    /// The study's name.
    pub name: String,
    /// Its folder.
    pub dir: PathBuf,
    /// The shard asked about, if any.
    pub shard: Option<Shard>,
    /// Runs (of the shard).
    pub total: usize,
    /// Runs complete.
    pub done: usize,
    /// Runs failed, with their errors.
    pub failed: Vec<FailedRun>,
    /// Runs neither complete nor failed, in run order.
    pub pending: Vec<PendingRun>,
    /// Sum of the complete runs' wall times (s).
    pub run_wall_s: f64,
    /// Complete runs that stopped at the contact law's validity limit: (id, final eps_yy).
    pub validity_limited: Vec<(String, f64)>,
    /// The sessions that ran the study (`sessions/*.json`), by id.
    pub sessions: Vec<Session>,
}

impl StudyStatus {
    /// Percentage of the runs complete (0 for a study of no run).
    pub fn percent_done(&self) -> f64 {
        100.0 * self.done as f64 / self.total.max(1) as f64
    }
}

/// The status of the study folder `dir` (`bdem study status`), of shard `shard` only if
/// given. Each pending run's checkpoint is read when it has one.
pub fn status(dir: &Path, shard: Option<Shard>) -> Result<StudyStatus, DriverError> {
    let store = Store::open(dir)?;
    let runs: Vec<RunSpec> =
        store.spec.expand()?.into_iter().filter(|r| shard.is_none_or(|s| s.contains(r.index))).collect();
    let st = store.status(&runs);
    let validity_limited = store
        .rows(&runs)
        .into_iter()
        .filter(|r| r.stop == STOP_VALIDITY_LIMIT)
        .map(|r| (r.id, r.final_eps_yy))
        .collect();
    let pending = st
        .pending
        .iter()
        .map(|id| {
            let path = store.checkpoint_path(id);
            let has_checkpoint = path.is_file();
            let checkpoint =
                has_checkpoint.then(|| crate::checkpoint::read(&path).ok()).flatten().map(|(_, c)| CheckpointAt {
                    compression_step: c.steps.compression,
                    eps_yy: c.records.last().map_or(0.0, |r| r.eps_yy),
                });
            PendingRun { id: id.clone(), has_checkpoint, checkpoint }
        })
        .collect();
    Ok(StudyStatus {
        name: store.spec.name.clone(),
        dir: dir.to_path_buf(),
        shard,
        total: st.total,
        done: st.done,
        failed: st.failed,
        pending,
        run_wall_s: st.run_wall_s,
        validity_limited,
        sessions: store.sessions(),
    })
}
