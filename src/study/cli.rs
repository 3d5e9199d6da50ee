//! `bdem study`: run, resume, inspect, merge and report a study (clap derive; `main.rs`
//! only dispatches here).

use super::driver::{self, Event, RunOptions, SpecChoice};
use super::report;
use super::spec::{Shard, StudySpec, STUDIES};
use super::store::Store;
use crate::cli::exit::Ending;
use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand, ValueEnum};
use std::path::{Path, PathBuf};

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
    #[arg(value_parser = crate::cli::args::integer::<u32>, long, value_name = "R")]
    pub realizations: Option<u32>,
    /// Keep only these values of an axis: --subset mu=0,0.5 (axis name or deck key;
    /// repeatable, one axis each).
    #[arg(long = "subset", value_name = "AXIS=V1,V2")]
    pub subset: Vec<String>,
    /// N particles per sample, in a box scaled by sqrt(N / N_base) each way.
    #[arg(value_parser = crate::cli::args::integer::<usize>, long, value_name = "N")]
    pub particles: Option<usize>,
    /// Override a key of the base deck: --set loading.eps_max=0.05 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

impl SpecArgs {
    /// The choice of study these options make ([`SpecChoice`], what [`driver::run`] takes).
    pub fn choice(&self) -> SpecChoice {
        SpecChoice {
            study: self.study.clone(),
            realizations: self.realizations,
            subset: self.subset.clone(),
            particles: self.particles,
            set: self.set.clone(),
        }
    }

    fn has_modifiers(&self) -> bool {
        self.choice().has_modifiers()
    }

    /// The study with the options applied (particles first, then sets, subsets,
    /// realizations): [`SpecChoice::resolve`].
    pub fn resolve(&self) -> Result<StudySpec> {
        Ok(self.choice().resolve()?)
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
    #[arg(value_parser = crate::cli::args::integer::<usize>, long)]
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
pub fn run(a: StudyArgs) -> Result<Ending> {
    let done = Ending::after::<anyhow::Error>;
    match a.command {
        StudyCommand::Run(r) => cmd_run(r),
        StudyCommand::Status { dir, shard, counts } => done(cmd_status(&dir, shard.as_deref(), counts)),
        StudyCommand::Merge { dir, shards } => done(cmd_merge(&dir, &shards)),
        StudyCommand::Report { dir } => done(cmd_report(&dir)),
        StudyCommand::Show(s) => done(cmd_show(&s)),
        StudyCommand::Compare { readings, out } => done(cmd_compare(&readings, out.as_deref())),
    }
}

fn cmd_run(a: RunArgs) -> Result<Ending> {
    if let Some(out) = &a.out {
        crate::cli::args::out_folder("--out", out).map_err(anyhow::Error::msg)?;
    }
    let shard = a.shard.as_deref().map(Shard::parse).transpose()?;
    if a.threads == Some(0) {
        bail!("--threads 0 is out of range: allowed 1 or more");
    }
    let opts = RunOptions {
        shard,
        backend: a.backend.into(),
        threads: a.threads,
        gpus: a.gpus.clone(),
        retry_failed: a.retry_failed,
        stop: None,
    };
    let quiet = a.quiet;
    let on_event = |e: Event<'_>| match e {
        Event::Fallback(note) if !quiet => eprintln!("{note}"),
        Event::Plan(p) => eprintln!("{p}"),
        Event::Run(r) if !quiet => eprintln!("[{}/{}] {r}", r.ended, r.of),
        Event::Segment(t) if !quiet => eprintln!("{}", driver::segment_line(t)),
        Event::Finished { done, failed, wall_s } => eprintln!("{done} runs done, {failed} failed in {wall_s:.1} s"),
        _ => {}
    };
    let o = driver::run(&a.spec.choice(), a.out.as_deref(), &opts, &on_event)?;
    match (shard, &o.built) {
        (Some(sh), _) => eprintln!(
            "shard {sh} done; when every shard is, `bdem study merge DIR SHARD_DIRS...` builds the tables and report"
        ),
        (None, Some(b)) => println!(
            "study {}: {}/{} runs complete -> {}, {}",
            o.store.spec.name,
            b.status.done,
            b.status.total,
            o.store.dir.join("results.csv").display(),
            b.report.display()
        ),
        (None, None) => {}
    }
    if o.failed_total() > 0 {
        eprintln!(
            "error: {} runs failed (see `bdem study status {}` and runs/<id>/failed.json)",
            o.failed_total(),
            o.store.dir.display()
        );
        return Ok(Ending::Failed);
    }
    Ok(Ending::Done)
}

fn cmd_status(dir: &Path, shard: Option<&str>, counts: bool) -> Result<()> {
    let shard = shard.map(Shard::parse).transpose()?;
    let st = driver::status(dir, shard)?;
    if counts {
        println!("{} {} {} {}", st.done, st.total, st.failed.len(), st.pending.len());
        return Ok(());
    }
    println!(
        "study {} in {}{}: {} of {} runs complete ({:.1} %), {} failed, {} pending; complete runs took {:.1} s in all",
        st.name,
        dir.display(),
        shard.map(|s| format!(", shard {s}")).unwrap_or_default(),
        st.done,
        st.total,
        st.percent_done(),
        st.failed.len(),
        st.pending.len(),
        st.run_wall_s
    );
    for (id, eps) in &st.validity_limited {
        println!("validity limit: {id} (complete, its curve up to eps {eps:.4})");
    }
    for f in &st.failed {
        println!("failed: {}: {}", f.id, f.error.lines().next().unwrap_or(""));
    }
    for p in st.pending.iter().take(10) {
        match p.checkpoint {
            Some(c) => println!(
                "pending: {} (checkpoint at compression step {}, eps {:.4}: goes on from there)",
                p.id, c.compression_step, c.eps_yy
            ),
            None => println!("pending: {}", p.id),
        }
    }
    if st.pending.len() > 10 {
        println!("pending: ... and {} more", st.pending.len() - 10);
    }
    let with_ck = st.pending.iter().filter(|p| p.has_checkpoint).count();
    if with_ck > 0 {
        println!("{with_ck} of the pending runs have a checkpoint and go on from it");
    }
    for s in &st.sessions {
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
    let b = report::build(&store)?;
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
    let b = report::build(&store)?;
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
