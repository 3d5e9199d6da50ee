//! `bdem calibrate CALIB.toml --out DIR` and `bdem calibrate example --out DIR` (clap
//! derive; `main.rs` only dispatches here). Exit status 0 when the targets are met, 4
//! when they are not (budget spent or out of reach: the closest point is reported), 2 on
//! a bad file or an I/O error.

use super::driver::{calibrate, Calibration, Status};
use super::engine::{Evaluator, StudyEvaluator};
use super::error::CalibError;
use super::report::write_report;
use super::spec::CalibSpec;
use super::store::CalibStore;
use crate::backend::{select, BackendChoice, Requested};
use crate::cli::exit::Ending;
use crate::study::runner::StudyBackend;
use anyhow::Result;
use clap::Args;
use std::path::{Path, PathBuf};

/// `bdem calibrate`: find the free micro-parameters whose runs meet measured targets.
#[derive(Args, Debug)]
pub struct CalibrateArgs {
    /// A calibration file (docs/calibrate/README.md), or `example`: the embedded example
    /// (sigma_c = 200 MPa and E = 13 GPa on 1000-particle samples, d_crit and k_t free).
    pub calib: String,
    /// Output folder (default out/calibrate/NAME). A folder holding the same calibration
    /// is resumed: its finished runs are read back, not run again.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// cpu, cuda or auto (default: the file's `backend`, else auto: CUDA when a device is
    /// usable, else the CPU).
    #[arg(long, value_enum)]
    pub backend: Option<BackendChoice>,
    /// CPU threads in all (default: the file's `threads`, else every core).
    #[arg(value_parser = crate::cli::args::integer::<usize>, long)]
    pub threads: Option<usize>,
    /// The GPUs: `all` or ordinals "0,1" (implies CUDA; default device 0).
    #[arg(long, value_name = "all|0,1,...")]
    pub gpus: Option<String>,
    /// Print the calibration file resolved (every deck key) and exit.
    #[arg(long)]
    pub show: bool,
    /// No line per finished run.
    #[arg(long)]
    pub quiet: bool,
}

/// The evaluator of a calibration: the study's runner on the backend asked for
/// (`backend`, else the file's), [`crate::backend::select`]'s rules (CUDA needs a usable
/// device; `auto` falls back to the CPU, saying why).
pub fn evaluator_for(
    spec: &CalibSpec,
    backend: Option<BackendChoice>,
    threads: Option<usize>,
    gpus: Option<&str>,
) -> Result<StudyEvaluator, CalibError> {
    let threads = match threads.or(spec.threads) {
        Some(0) => return Err(CalibError::value("--threads", "0", "1 or more")),
        Some(n) => n,
        None => std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
    };
    let asked = backend.or(spec.backend);
    let selected = select(Requested::Backend(asked.unwrap_or(BackendChoice::Auto)), gpus)?;
    let deck = spec.deck_at(&spec.fixed_table()?, &spec.parameters.iter().map(|p| p.min).collect::<Vec<_>>(), 1)?;
    let selected = selected.for_deck(&deck)?;
    // The default falls back to the CPU without a word (the start line names the engine);
    // an `auto` asked for says why it is not CUDA.
    if let (Some(note), Some(_)) = (selected.fallback_note(), asked) {
        eprintln!("{note}");
    }
    let backend = if selected.is_cuda() {
        StudyBackend::Cuda { devices: selected.devices }
    } else {
        StudyBackend::Cpu { threads }
    };
    Ok(StudyEvaluator { backend, strains: spec.strains() })
}

/// Runs (or resumes) `spec` into `dir` on `eval`: the folder, the loop, calibration.json,
/// report.md and the figures. Figures that cannot be drawn are told through `log`.
pub fn calibrate_into(
    spec: &CalibSpec,
    dir: &Path,
    eval: &dyn Evaluator,
    log: &(dyn Fn(&str) + Sync),
) -> Result<Calibration, CalibError> {
    let (store, resolved) = CalibStore::create_or_open(dir, spec)?;
    let cal = calibrate(&resolved, &store, eval, log)?;
    for note in write_report(&store, &cal)? {
        log(&format!("note: {note}"));
    }
    Ok(cal)
}

/// Runs `bdem calibrate ...`: [`Ending::NotMet`] when the calibration ended without
/// meeting its targets (exit status 4).
pub fn run(a: CalibrateArgs) -> Result<Ending> {
    let spec = CalibSpec::load(&a.calib)?;
    if a.show {
        print!("{}", spec.resolved()?.to_toml());
        return Ok(Ending::Done);
    }
    let dir = a.out.clone().unwrap_or_else(|| PathBuf::from("out/calibrate").join(&spec.name));
    crate::cli::args::out_folder("--out", &dir).map_err(anyhow::Error::msg)?;
    let eval = evaluator_for(&spec, a.backend, a.threads, a.gpus.as_deref())?;
    eprintln!(
        "calibration {} in {}: {} targets, {} free parameters, {} realizations per point, budget {} runs, on {} ({})",
        spec.name,
        dir.display(),
        spec.targets.len(),
        spec.dim(),
        spec.realizations,
        spec.budget_runs,
        eval.name(),
        eval.device()
    );
    let quiet = a.quiet;
    let log = move |l: &str| {
        if !quiet || !l.starts_with('b') || l.starts_with("batch") {
            eprintln!("{l}");
        }
    };
    let cal = calibrate_into(&spec, &dir, &eval, &log)?;
    println!("{}", cal.answer.as_ref().map(|a| a.statement.as_str()).unwrap_or(""));
    println!("-> {}/calibration.json, report.md, figures/", dir.display());
    Ok(if cal.answer.as_ref().is_some_and(|a| a.status != Status::Met) { Ending::NotMet } else { Ending::Done })
}
