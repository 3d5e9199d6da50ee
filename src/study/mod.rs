//! `bdem study`: the paper's numerical experiment (docs/model.md §8) and any other parameter
//! study, as a resumable, shardable set of runs.
//!
//! * [`spec`]: study files (base deck, axes, realizations, figures, regressions), the
//!   embedded `paper` study, the options that shrink a study (`--realizations`,
//!   `--subset`, `--particles`, `--set`), and the expansion into runs with deterministic
//!   ids and seeds; `--shard i/n`.
//! * [`store`]: the study folder: resume, status, merge of shard folders, session
//!   records, over [`run_folder`] (one folder per run written atomically, `result.json`
//!   last marks it complete; the calibration's folder uses it too).
//! * [`runner`]: the seam to the engines: [`runner::run_jobs`] runs jobs on a
//!   [`runner::StudyBackend`] and calls back as each finishes (CPU: parallel over cores;
//!   CUDA: the device queue, [`runner::run_jobs_cuda`]).
//! * [`device_queue`]: the GPU scheduler: runs stream through each device in segments,
//!   topped up from the runs prepared on the CPU cores as samples end.
//! * [`job`]: one run (its deck, frames, checkpoint), the callbacks that store it, one run
//!   on the CPU: the base of the runner and the device queue.
//! * [`results`]: `results.csv`, written and read through its record [`results::ResultsRow`].
//! * [`eforms`]: E three ways (band, the paper's set S, initial tangent) per run and in
//!   the report.
//! * [`regression`]: least squares with confidence intervals, R^2, mean relative error,
//!   and how many realizations would be needed; the panel of models fitted side by side
//!   on the runs and on the combination means, with their error measures.
//! * [`figures`]: the paper's Fig. 2, 3 and 4.
//! * [`report`]: `report.md`, each claim of the paper beside our number.
//! * [`compare`]: readings of the experiment side by side on unit-free criteria from the
//!   paper's figures (`bdem study compare`).
//! * [`driver`]: run or resume a study ([`driver::run`]) and tell its status
//!   ([`driver::status`]) as library calls with typed results and errors: what `bdem study
//!   run` and `bdem study status` print, and what the Python package calls.
//! * [`cli`]: the `bdem study` subcommands (thin callers of [`driver`] for `run` and
//!   `status`).

pub mod cli;
pub mod compare;
pub mod device_queue;
pub mod driver;
pub mod eforms;
pub mod figures;
pub mod job;
pub mod quasistatic;
pub mod regression;
pub mod report;
pub mod results;
pub mod run_folder;
pub mod runner;
pub mod spec;
pub mod store;

pub use spec::{StudyError, StudySpec};
