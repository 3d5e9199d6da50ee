//! `bdem study`: run, resume, inspect, merge and report a study (clap derive; `main.rs`
//! only dispatches here).

use super::figures::figure2_run;
use super::report;
use super::runner::{run_jobs, FrameRequest, Job, StudyBackend};
use super::spec::{Shard, StudySpec, STUDIES};
use super::store::{RunState, Session, Store, STOP_VALIDITY_LIMIT};
use crate::protocol::uniaxial::RunError;
use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand, ValueEnum};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// `bdem study`: the numerical experiment of docs/model.md §8 (and any other study file).
#[derive(Args, Debug)]
pub struct StudyArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: StudyCommand,
}

/// The subcommands of `bdem study`.
#[derive(Subcommand, Debug)]
pub enum StudyCommand {
    /// Run a study into a folder, or resume it there: finished runs are skipped, each run
    /// is stored as soon as it finishes; then writes results.csv, the figures and report.md
    /// (not with --shard: `bdem study merge` does that).
    Run(RunArgs),
    /// Tell what is done in a study folder.
    Status {
        /// The study folder.
        dir: PathBuf,
        /// Only this shard's runs (I/N).
        #[arg(long, value_name = "I/N")]
        shard: Option<String>,
        /// Print only the counts, for scripts: one line `COMPLETE PLANNED FAILED PENDING`
        /// (runs, space-separated), nothing else.
        #[arg(long)]
        counts: bool,
    },
    /// Join shard folders into DIR (created from the first if needed), then build
    /// results.csv, the figures and report.md from every complete run.
    Merge {
        /// The merged study folder.
        dir: PathBuf,
        /// Shard folders of the same study (none: DIR already holds every shard's runs).
        shards: Vec<PathBuf>,
    },
    /// Rebuild results.csv, regression.json, the figures and report.md of a study folder.
    Report {
        /// The study folder.
        dir: PathBuf,
    },
    /// Put readings of the experiment side by side on the unit-free criteria read from
    /// the paper (src/study/compare.rs): interior peaks, the strength ratio of Fig. 3,
    /// E_max / sigma_c_max of Fig. 4, the mu^2 term, the curvature in d_crit and k_t; over
    /// the combinations every reading has and over all runs. Prints compare.md; with
    /// --out also writes compare.md and compare.json there.
    Compare {
        /// Two or more readings, each `LABEL=DIR[,DIR...]` (folders pooled, same axes) or
        /// `DIR[,DIR...]` (labelled by the first folder's name).
        #[arg(required = true, num_args = 2..)]
        readings: Vec<String>,
        /// Folder for compare.md and compare.json.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// List the embedded studies, or print one resolved (with the options applied) and
    /// its number of runs.
    Show(SpecArgs),
}

/// Options that make a (smaller) study from a study file.
#[derive(Args, Debug, Default, Clone)]
pub struct SpecArgs {
    /// An embedded study (`paper`) or a study file. Default: the study already in --out,
    /// else `paper`.
    pub study: Option<String>,
    /// Realizations per combination (overrides the study's).
    #[arg(long, value_name = "R")]
    pub realizations: Option<u32>,
    /// Keep only these values of an axis: --subset mu=0,0.5 (axis name or deck key;
    /// repeatable, one axis each).
    #[arg(long = "subset", value_name = "AXIS=V1,V2")]
    pub subset: Vec<String>,
    /// N particles per sample, in a box scaled by sqrt(N / N_base) each way.
    #[arg(long, value_name = "N")]
    pub particles: Option<usize>,
    /// Override a key of the base deck: --set loading.eps_max=0.05 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

impl SpecArgs {
    fn has_modifiers(&self) -> bool {
        self.realizations.is_some() || !self.subset.is_empty() || self.particles.is_some() || !self.set.is_empty()
    }

    /// The study with the options applied (particles first, then sets, subsets,
    /// realizations).
    pub fn resolve(&self) -> Result<StudySpec> {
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

/// Which engine runs the study.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum BackendArg {
    /// The CPU engine, runs in parallel over the cores.
    Cpu,
    /// The batched CUDA runner (an error where no CUDA device is usable).
    Cuda,
    /// CUDA when a device is usable, else the CPU (saying why).
    Auto,
}

impl From<BackendArg> for crate::backend::BackendChoice {
    fn from(a: BackendArg) -> Self {
        match a {
            BackendArg::Cpu => crate::backend::BackendChoice::Cpu,
            BackendArg::Cuda => crate::backend::BackendChoice::Cuda,
            BackendArg::Auto => crate::backend::BackendChoice::Auto,
        }
    }
}

/// `bdem study run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    /// Which study.
    #[command(flatten)]
    pub spec: SpecArgs,
    /// Study folder (default out/study/NAME, NAME the study's name). If it holds a study,
    /// that study is resumed; the study and options given must then be the same (or none).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// cpu, cuda or auto (CUDA when a device is usable, else the CPU).
    #[arg(long, value_enum, default_value_t = BackendArg::Auto)]
    pub backend: BackendArg,
    /// CPU threads in all (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// The GPUs that run the batches, one worker each: `all` or ordinals "0,1,3" (implies
    /// the CUDA backend; default: device 0).
    #[arg(long, value_name = "all|0,1,...")]
    pub gpus: Option<String>,
    /// Run only shard I of N (runs whose index k has k mod N = I - 1), 1 <= I <= N.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Run again the runs that failed (by default a failed run is kept failed: runs are
    /// deterministic).
    #[arg(long)]
    pub retry_failed: bool,
    /// No line per finished run.
    #[arg(long)]
    pub quiet: bool,
}

/// Runs `bdem study ...`.
pub fn run(a: StudyArgs) -> Result<()> {
    match a.command {
        StudyCommand::Run(r) => cmd_run(r),
        StudyCommand::Status { dir, shard, counts } => cmd_status(&dir, shard.as_deref(), counts),
        StudyCommand::Merge { dir, shards } => cmd_merge(&dir, &shards),
        StudyCommand::Report { dir } => cmd_report(&dir),
        StudyCommand::Show(s) => cmd_show(&s),
        StudyCommand::Compare { readings, out } => cmd_compare(&readings, out.as_deref()),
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

fn open_for_run(a: &RunArgs) -> Result<Store> {
    if let Some(out) = &a.out {
        if a.spec.study.is_none() && !a.spec.has_modifiers() && out.join(super::store::STUDY_FILE).exists() {
            return Ok(Store::open(out)?);
        }
    }
    let spec = a.spec.resolve()?;
    let out = a.out.clone().unwrap_or_else(|| PathBuf::from("out/study").join(&spec.name));
    Ok(Store::create_or_open(&out, &spec)?)
}

fn cmd_run(a: RunArgs) -> Result<()> {
    let t0 = Instant::now();
    let shard = a.shard.as_deref().map(Shard::parse).transpose()?;
    let threads = match a.threads {
        Some(0) => bail!("--threads 0 is out of range: allowed 1 or more"),
        Some(n) => n,
        None => std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
    };
    // The devices first (crate::backend::select: the same rules as `bdem run`), so that
    // nothing is written for a backend that cannot run; then what the kernels can run of
    // the study's deck (crate::backend::cuda_supports), before any run (a run failed for
    // it would be kept).
    let selected = crate::backend::select(crate::backend::Requested::Backend(a.backend.into()), a.gpus.as_deref())?;
    let store = open_for_run(&a)?;
    let spec = &store.spec;
    let selected = selected.for_deck(&spec.base_deck()?)?;
    if let Some(note) = selected.fallback_note() {
        if !a.quiet {
            eprintln!("{note}");
        }
    }
    let backend = if selected.is_cuda() {
        StudyBackend::Cuda { devices: selected.devices }
    } else {
        StudyBackend::Cpu { threads }
    };
    let runs = spec.expand()?;
    let fig2 = figure2_run(spec).map(|x| x.0);
    let mine: Vec<_> = runs.iter().filter(|r| shard.is_none_or(|s| s.contains(r.index))).collect();
    let mut done_before = 0;
    let mut failed_kept = 0;
    let mut todo = Vec::new();
    for r in &mine {
        match store.state(r) {
            RunState::Done(_) => done_before += 1,
            RunState::Failed(_) if !a.retry_failed => failed_kept += 1,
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
    eprintln!(
        "study {} in {}: {} runs{}, {} complete, {} failed (kept; --retry-failed runs them again), {} to run on {} \
         ({device})",
        spec.name,
        store.dir.display(),
        runs.len(),
        shard.map(|s| format!(", shard {s}: {}", mine.len())).unwrap_or_default(),
        done_before,
        failed_kept,
        jobs.len(),
        backend.name()
    );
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
        device: device.clone(),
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
    let by_id: HashMap<&str, &super::spec::RunSpec> = todo.iter().map(|r| (r.id.as_str(), *r)).collect();
    let errors: Mutex<Vec<String>> = Mutex::new(Vec::new());
    let n_jobs = jobs.len();
    let on_done = |job: &Job,
                   res: Result<crate::protocol::uniaxial::RunResult, crate::protocol::uniaxial::RunError>,
                   wall: Duration| {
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
        let line = match res {
            Ok(r) => match store.write_result(run, &r, wall, backend.name()) {
                Ok(row) => {
                    s.runs_done += 1;
                    format!(
                        "{}: sigma_c = {:.4} MPa at eps = {:.4}{}{}, E = {}, {:.1} s",
                        job.id,
                        row.sigma_c_pa / 1e6,
                        row.eps_at_peak,
                        if row.peak_at_end_of_curve { " (end of curve)" } else { "" },
                        if row.stop == STOP_VALIDITY_LIMIT {
                            format!(" (validity limit at eps {:.4})", row.final_eps_yy)
                        } else {
                            String::new()
                        },
                        row.youngs_modulus_pa.map(|e| format!("{:.4} GPa", e / 1e9)).unwrap_or("n/a".into()),
                        wall.as_secs_f64()
                    )
                }
                Err(e) => {
                    errors.lock().expect("lock").push(format!("{}: {e}", job.id));
                    format!("{}: cannot store: {e}", job.id)
                }
            },
            Err(e) => {
                s.runs_failed += 1;
                let msg = e.to_string();
                if let Err(w) = store.write_failure(run, &msg, wall, backend.name()) {
                    errors.lock().expect("lock").push(format!("{}: {w}", job.id));
                }
                format!("{}: FAILED: {}", job.id, msg.lines().next().unwrap_or(""))
            }
        };
        s.wall_s = t0.elapsed().as_secs_f64();
        if let Err(e) = store.write_session(&s) {
            errors.lock().expect("lock").push(format!("session record: {e}"));
        }
        if !a.quiet {
            eprintln!("[{}/{n_jobs}] {line}", s.runs_done + s.runs_failed);
        }
    };
    let on_batch = |t: super::runner::BatchTiming| {
        let mut s = session.lock().expect("session lock");
        if !a.quiet {
            eprintln!(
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
            );
        }
        s.batches.push(t);
        if let Err(e) = store.write_session(&s) {
            errors.lock().expect("lock").push(format!("session record: {e}"));
        }
    };
    run_jobs(&jobs, &backend, &on_done, &on_batch)?;
    let s = session.into_inner().expect("session lock");
    let errors = errors.into_inner().expect("lock");
    if !errors.is_empty() {
        bail!("{} runs could not be stored:\n{}", errors.len(), errors.join("\n"));
    }
    eprintln!("{} runs done, {} failed in {:.1} s", s.runs_done, s.runs_failed, t0.elapsed().as_secs_f64());
    match shard {
        Some(sh) => eprintln!(
            "shard {sh} done; when every shard is, `bdem study merge DIR SHARD_DIRS...` builds the tables and report"
        ),
        None => {
            let b = report::build(&store).map_err(anyhow::Error::msg)?;
            println!(
                "study {}: {}/{} runs complete -> {}, {}",
                spec.name,
                b.status.done,
                b.status.total,
                store.dir.join("results.csv").display(),
                b.report.display()
            );
        }
    }
    if s.runs_failed > 0 || failed_kept > 0 {
        eprintln!(
            "error: {} runs failed (see `bdem study status {}` and runs/<id>/failed.json)",
            s.runs_failed + failed_kept,
            store.dir.display()
        );
        std::process::exit(1);
    }
    Ok(())
}

fn cmd_status(dir: &Path, shard: Option<&str>, counts: bool) -> Result<()> {
    let shard = shard.map(Shard::parse).transpose()?;
    let store = Store::open(dir)?;
    let runs: Vec<_> = store.spec.expand()?.into_iter().filter(|r| shard.is_none_or(|s| s.contains(r.index))).collect();
    let st = store.status(&runs);
    if counts {
        println!("{} {} {} {}", st.done, st.total, st.failed.len(), st.pending.len());
        return Ok(());
    }
    println!(
        "study {} in {}{}: {} of {} runs complete ({:.1} %), {} failed, {} pending; complete runs took {:.1} s in all",
        store.spec.name,
        dir.display(),
        shard.map(|s| format!(", shard {s}")).unwrap_or_default(),
        st.done,
        st.total,
        100.0 * st.done as f64 / st.total.max(1) as f64,
        st.failed.len(),
        st.pending.len(),
        st.run_wall_s
    );
    for r in store.rows(&runs).iter().filter(|r| r.stop == STOP_VALIDITY_LIMIT) {
        println!("validity limit: {} (complete, its curve up to eps {:.4})", r.id, r.final_eps_yy);
    }
    for f in &st.failed {
        println!("failed: {}: {}", f.id, f.error.lines().next().unwrap_or(""));
    }
    for id in st.pending.iter().take(10) {
        match crate::checkpoint::read(&store.checkpoint_path(id)) {
            Ok((_, c)) => println!(
                "pending: {id} (checkpoint at compression step {}, eps {:.4}: goes on from there)",
                c.steps.compression,
                c.records.last().map_or(0.0, |r| r.eps_yy)
            ),
            Err(_) => println!("pending: {id}"),
        }
    }
    if st.pending.len() > 10 {
        println!("pending: ... and {} more", st.pending.len() - 10);
    }
    let with_ck = st.pending.iter().filter(|id| store.checkpoint_path(id).is_file()).count();
    if with_ck > 0 {
        println!("{with_ck} of the pending runs have a checkpoint and go on from it");
    }
    for s in store.sessions() {
        println!(
            "session {}: {} on {} ({}), {}/{} runs, {} failed, {:.1} s",
            s.id, s.backend, s.device, s.host, s.runs_done, s.runs_planned, s.runs_failed, s.wall_s
        );
    }
    Ok(())
}

fn cmd_merge(dir: &Path, shards: &[PathBuf]) -> Result<()> {
    let store = if dir.join(super::store::STUDY_FILE).exists() {
        Store::open(dir)?
    } else {
        let first = shards.first().context(format!(
            "{} holds no study and no shard folder was given: `bdem study merge DIR SHARD_DIR...`",
            dir.display()
        ))?;
        let s = Store::open(first)?;
        Store::create_or_open(dir, &s.spec)?
    };
    let runs = store.spec.expand()?;
    for s in shards {
        if s == dir {
            continue;
        }
        let (copied, here) = store.merge_from(s, &runs)?;
        eprintln!("{}: {copied} runs copied, {here} already in {}", s.display(), dir.display());
    }
    let b = report::build(&store).map_err(anyhow::Error::msg)?;
    println!(
        "study {}: {}/{} runs complete ({} failed, {} missing) -> {}",
        store.spec.name,
        b.status.done,
        b.status.total,
        b.status.failed.len(),
        b.status.pending.len(),
        b.report.display()
    );
    Ok(())
}

fn cmd_report(dir: &Path) -> Result<()> {
    let store = Store::open(dir)?;
    let b = report::build(&store).map_err(anyhow::Error::msg)?;
    println!(
        "study {}: {}/{} runs complete -> {}, {} figures",
        store.spec.name,
        b.status.done,
        b.status.total,
        b.report.display(),
        b.figures.len()
    );
    Ok(())
}

fn cmd_compare(readings: &[String], out: Option<&Path>) -> Result<()> {
    let rs = readings.iter().map(|a| super::compare::open_reading(a)).collect::<Result<Vec<_>, _>>()?;
    let mut labels: Vec<&str> = rs.iter().map(|r| r.label.as_str()).collect();
    labels.sort_unstable();
    if let Some(w) = labels.windows(2).find(|w| w[0] == w[1]) {
        anyhow::bail!("study compare: the label `{}` is given twice; name each reading LABEL=DIR", w[0]);
    }
    let c = super::compare::compare(&rs);
    print!("{}", super::compare::markdown(&c));
    if let Some(dir) = out {
        super::compare::write(&c, dir)?;
        eprintln!("-> {}, {}", dir.join("compare.md").display(), dir.join("compare.json").display());
    }
    Ok(())
}

fn cmd_show(s: &SpecArgs) -> Result<()> {
    if s.study.is_none() && !s.has_modifiers() {
        for (n, d, _) in STUDIES {
            println!("{n:<8} {d}");
        }
        return Ok(());
    }
    let spec = s.resolve()?;
    let runs = spec.expand()?;
    print!("{}", spec.to_toml());
    println!(
        "\n# {} runs: {} .. {}",
        runs.len(),
        runs.first().map(|r| r.id.as_str()).unwrap_or(""),
        runs.last().map(|r| r.id.as_str()).unwrap_or("")
    );
    Ok(())
}
