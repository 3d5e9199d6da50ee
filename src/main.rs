//! The `bdem` command. Thin: it parses arguments, reads decks and hands the work to the
//! library.
//!
//! Over 700 lines, on purpose: the clap structs of every subcommand with their flags' help
//! texts (what `bdem <cmd> --help` prints) are in this one file, so that the whole command
//! line reads in one place; the functions below them only print what the library returns
//! (`bdem study` and `bdem calibrate` have their own `cli.rs` in their modules).

use anyhow::{bail, Context, Result};
use bdem::bench::{engine_bytes_per_particle, peak_rss_bytes, time_steps};
use bdem::deck::presets::{preset, PRESETS};
use bdem::deck::Deck;
use bdem::exit::{Ending, EXIT_ERROR, EXIT_UNSTABLE};
use bdem::protocol::{Observer, RunOptions};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// bdem: bonded discrete-element simulation of uniaxial compression.
#[derive(Parser)]
#[command(name = "bdem", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the laboratory test of a deck (`loading.test`: uniaxial compression or the diametral test; default: the embedded `paper` preset).
    Run(RunArgs),
    /// List the embedded presets, or print one.
    Presets {
        /// Preset to print (omit to list them all).
        name: Option<String>,
    },
    /// Validate a deck and print the resolved deck, the time-step bound and the step estimate.
    Check {
        /// Deck file, or `preset:NAME`.
        deck: String,
        /// Override a key: --set contact.mu=0.3 (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Time the compression step: particle-steps/s with 1 thread and with all threads.
    Bench(BenchArgs),
    /// Draw a run's sample at a strain as circles with the broken bonds marked (PNG and
    /// SVG in the run folder; needs frames recorded with `bdem run --vtk-every N`).
    Render {
        /// The run folder.
        run: PathBuf,
        /// Strain eps_yy of the frame to draw: the closest recorded frame is drawn, and
        /// the files are named after its strain (beyond the last frame: the last one,
        /// with a note). Negative values are accepted: --strain -0.001, --strain -1e-4.
        #[arg(value_parser = bdem::args::number, long, default_value_t = 0.0, allow_hyphen_values = true)]
        strain: f64,
        /// Picture width in pixels.
        #[arg(value_parser = bdem::args::integer::<u32>, long, default_value_t = 900)]
        width: u32,
    },
    /// Compare bdem with peer codes on the validation cases; without a peer, every peer
    /// (LIGGGHTS and YADE). Prints the table, writes the report, exits 1 if a check fails.
    Validate(ValidateArgs),
    /// Parameter studies: `bdem study run paper` runs the paper's 400-run experiment
    /// (docs/model.md §8), resumable and shardable; status, merge, report, show.
    Study(bdem::study::cli::StudyArgs),
    /// Find the free micro-parameters whose runs meet measured targets (sigma_c, E, ...):
    /// `bdem calibrate CALIB.toml --out DIR`, `bdem calibrate example` (docs/calibrate/).
    Calibrate(bdem::calibrate::cli::CalibrateArgs),
}

#[derive(Args)]
struct ValidateArgs {
    #[command(subcommand)]
    peer: Option<PeerCommand>,
    /// Report folder (each peer writes into DIR/<peer>/; DIR/VERIFICATION.md records every
    /// check of the run).
    #[arg(long, global = true, value_name = "DIR", default_value = "out/validate")]
    report: PathBuf,
    /// The closed-form table the test suite writes (`scripts/test.sh`, BDEM_CLOSED_FORMS), to
    /// include in VERIFICATION.md.
    #[arg(long, global = true, value_name = "FILE")]
    closed_forms: Option<PathBuf>,
}

#[derive(Subcommand)]
enum PeerCommand {
    /// LIGGGHTS-PUBLIC 3.8.0 (Debian `liggghts`): the cases of validation/cases/liggghts/.
    Liggghts(LiggghtsArgs),
    /// YADE 2023.02a (Debian `yade`): the cases of validation/cases/yade/.
    Yade(YadeArgs),
}

#[derive(Args)]
struct YadeArgs {
    /// Cases to run: names in the cases folder or paths to .toml files (default: all).
    cases: Vec<String>,
    /// Folder of the case files.
    #[arg(long, value_name = "DIR", default_value = bdem::validate::peer::yade::CASES_DIR)]
    cases_dir: PathBuf,
    /// The YADE binary (default: env BDEM_YADE, else `yade` on PATH).
    #[arg(long, value_name = "PATH")]
    yade: Option<PathBuf>,
    /// After the run, store each case's script, output and log in DIR with
    /// PROVENANCE.md (what scripts/regenerate-references.sh does).
    #[arg(long, value_name = "DIR")]
    write_references: Option<PathBuf>,
    /// Compare against the stored outputs in DIR instead of running YADE.
    #[arg(long, value_name = "DIR", conflicts_with = "write_references")]
    references: Option<PathBuf>,
}

impl Default for YadeArgs {
    fn default() -> Self {
        YadeArgs {
            cases: Vec::new(),
            cases_dir: bdem::validate::peer::yade::CASES_DIR.into(),
            yade: None,
            write_references: None,
            references: None,
        }
    }
}

#[derive(Args, Default)]
struct LiggghtsArgs {
    /// Cases to run: names in the cases folder or paths to .toml files (default: all).
    cases: Vec<String>,
    /// Folder of the case files.
    #[arg(long, value_name = "DIR", default_value = bdem::validate::peer::liggghts::CASES_DIR)]
    cases_dir: PathBuf,
    /// The LIGGGHTS binary (default: env BDEM_LIGGGHTS, else `liggghts` on PATH).
    #[arg(long, value_name = "PATH")]
    liggghts: Option<PathBuf>,
    /// After the run, store each case's deck, data file, dump and log in DIR with
    /// PROVENANCE.md (what scripts/regenerate-references.sh does).
    #[arg(long, value_name = "DIR")]
    write_references: Option<PathBuf>,
    /// Compare against the stored outputs in DIR instead of running LIGGGHTS.
    #[arg(long, value_name = "DIR", conflicts_with = "write_references")]
    references: Option<PathBuf>,
}

#[derive(Args)]
struct DeckArgs {
    /// Deck file (TOML, version = 1). Without it the `--preset` is used.
    #[arg(long, value_name = "FILE")]
    deck: Option<PathBuf>,
    /// Embedded preset to start from when no --deck is given.
    #[arg(long, default_value = "paper")]
    preset: String,
    /// Override a key: --set contact.mu=0.3 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Seed of radii and positions (overrides sample.seed).
    #[arg(value_parser = bdem::args::integer::<u64>, long)]
    seed: Option<u64>,
}

#[derive(Args)]
struct RunArgs {
    #[command(flatten)]
    deck: DeckArgs,
    /// Output folder (created; files in it are replaced atomically).
    #[arg(long, default_value = "out/run")]
    out: PathBuf,
    /// Worker threads (default: all cores).
    #[arg(value_parser = bdem::args::integer::<usize>, long)]
    threads: Option<usize>,
    /// Run even with a time step above the stability bound.
    #[arg(long)]
    allow_unstable_dt: bool,
    /// No progress output.
    #[arg(long)]
    quiet: bool,
    /// Write OUT/checkpoint.bin (atomically) at least every N compression steps, so a
    /// killed run can be resumed with --resume; it is removed once the run has finished.
    /// On CUDA the compression then runs in segments of about N steps (each pays the
    /// device's setup, about a second), with the same result as without them.
    #[arg(value_parser = bdem::args::integer::<u64>, long, value_name = "N", default_value_t = 0)]
    checkpoint_every: u64,
    /// Print the summary as JSON on stdout instead of the one-line result (for scripts).
    #[arg(long)]
    json: bool,
    /// Write a ParaView frame (OUT/vtk/frame_STEP.vtu, listed in OUT/vtk/series.pvd) at
    /// the start of compression, then at least every N compression steps, and at the end.
    #[arg(value_parser = bdem::args::integer::<u64>, long, value_name = "N", default_value_t = 0)]
    vtk_every: u64,
    /// Engine of the compression phase: cpu, cuda, or auto (CUDA when a device is
    /// usable, else the CPU, saying which). Preparation always runs on the CPU.
    #[arg(long, value_enum, default_value_t = bdem::backend::BackendChoice::Cpu)]
    backend: bdem::backend::BackendChoice,
    /// Resume the run whose checkpoint is DIR/checkpoint.bin (its deck is in it; --deck,
    /// --preset, --set and --seed are ignored) and write its outputs into DIR.
    #[arg(long, value_name = "DIR")]
    resume: Option<PathBuf>,
}

#[derive(Args)]
struct BenchArgs {
    #[command(flatten)]
    deck: DeckArgs,
    /// Steps timed per thread count.
    #[arg(value_parser = bdem::args::integer::<u64>, long, default_value_t = 20000)]
    steps: u64,
    /// Thread counts to time (default: 1 and all cores).
    #[arg(value_parser = bdem::args::integer::<usize>, long, value_delimiter = ',')]
    threads: Vec<usize>,
    /// Print the table as JSON.
    #[arg(long)]
    json: bool,
    /// Also write the timed sample as a LIGGGHTS deck (DIR/liggghts/) and a YADE script
    /// (DIR/yade/) that time the same step (scripts/bench-vs-peers.sh runs them).
    #[arg(long, value_name = "DIR")]
    peer_inputs: Option<PathBuf>,
    /// Steps the LIGGGHTS deck times (with --peer-inputs).
    #[arg(value_parser = bdem::args::integer::<u64>, long, value_name = "N", default_value_t = 20000)]
    liggghts_steps: u64,
    /// Steps the YADE script times (with --peer-inputs).
    #[arg(value_parser = bdem::args::integer::<u64>, long, value_name = "N", default_value_t = 3000)]
    yade_steps: u64,
    /// Also time the CUDA backend on batches of this many copies of the sample
    /// (e.g. --gpu-batch 1,400), after the CPU rows.
    #[arg(value_parser = bdem::args::integer::<usize>, long, value_delimiter = ',', value_name = "B")]
    gpu_batch: Vec<usize>,
    /// Steps timed per GPU batch.
    #[arg(value_parser = bdem::args::integer::<u64>, long, value_name = "N", default_value_t = 20000)]
    gpu_steps: u64,
}

fn load_deck(a: &DeckArgs) -> Result<Deck> {
    let (text, origin) = match &a.deck {
        Some(p) => (
            std::fs::read_to_string(p).with_context(|| format!("cannot read deck {}", p.display()))?,
            p.display().to_string(),
        ),
        None => match preset(&a.preset) {
            Some(t) => (t.to_string(), format!("preset:{}", a.preset)),
            None => bail!(
                "unknown preset `{}`; known: {}",
                a.preset,
                PRESETS.iter().map(|p| p.0).collect::<Vec<_>>().join(", ")
            ),
        },
    };
    let mut set = a.set.clone();
    if let Some(s) = a.seed {
        set.push(format!("sample.seed={s}"));
    }
    Deck::from_toml_with_overrides(&text, &set).with_context(|| format!("deck {origin} refused"))
}

/// The bar on a terminal: at most 54 columns before the message (the longest phase name,
/// "compression (cuda)", included), so that the bar and a typical message ("eps 0.0123
/// sigma_yy 1.234e6 Pa", "3 of 16 samples running") fit one line of an 80-column
/// terminal; a longer message is cut at the terminal's width (`wide_msg`), never wrapped.
fn bar_style() -> ProgressStyle {
    ProgressStyle::with_template("{prefix:>11} [{bar:18}] {percent:>3}% ETA {eta:>4} {wide_msg}")
        .expect("template")
        .progress_chars("=> ")
}

/// A duration for people: "42 s", "3 min 05 s", "2 h 07 min".
fn human_duration(seconds: f64) -> String {
    let s = seconds.max(0.0).round() as u64;
    match s {
        0..=59 => format!("{s} s"),
        60..=3599 => format!("{} min {:02} s", s / 60, s % 60),
        _ => format!("{} h {:02} min", s / 3600, (s % 3600) / 60),
    }
}

/// The line printed every 10 % when stderr is not a terminal (a pipe, a log file): the
/// phase, the share done, the steps, the time elapsed and an estimate of the time left
/// (elapsed x steps left / steps done; the compression's total is itself an estimate, so
/// past it no time left is given), then the run's message.
fn progress_line(name: &str, done: u64, total: u64, elapsed_s: f64, message: &str) -> String {
    let total = total.max(1);
    let left = if done == 0 {
        ", time left not known yet".to_string()
    } else if done < total {
        format!(", about {} left", human_duration(elapsed_s * (total - done) as f64 / done as f64))
    } else {
        ", past the estimated total".to_string()
    };
    format!(
        "[{name}] {}% ({done}/{total} steps, {} elapsed{left}) {message}",
        100 * done.min(total) / total,
        human_duration(elapsed_s)
    )
}

/// Progress: a bar with ETA on a terminal, plain lines every 10 % otherwise (elapsed and
/// estimated time left).
struct Progress {
    quiet: bool,
    tty: bool,
    bar: Option<ProgressBar>,
    total: u64,
    next_line: u64,
    name: String,
    t0: Instant,
}

impl Progress {
    fn new(quiet: bool) -> Self {
        Progress {
            quiet,
            tty: std::io::stderr().is_terminal(),
            bar: None,
            total: 0,
            next_line: 0,
            name: String::new(),
            t0: Instant::now(),
        }
    }
}

impl Observer for Progress {
    fn phase_start(&mut self, name: &str, total: u64) {
        self.name = name.to_string();
        self.total = total.max(1);
        self.next_line = self.total / 10;
        self.t0 = Instant::now();
        if self.quiet {
            return;
        }
        if self.tty {
            let b = ProgressBar::new(self.total);
            b.set_style(bar_style());
            b.set_prefix(name.to_string());
            self.bar = Some(b);
        }
    }
    fn progress(&mut self, done: u64, message: &str) {
        if self.quiet {
            return;
        }
        if let Some(b) = &self.bar {
            b.set_position(done.min(self.total));
            b.set_message(message.to_string());
        } else if done >= self.next_line {
            eprintln!("{}", progress_line(&self.name, done, self.total, self.t0.elapsed().as_secs_f64(), message));
            self.next_line = done + self.total / 10;
        }
    }
    fn phase_end(&mut self, name: &str, steps: u64) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
        if !self.quiet {
            eprintln!("[{name}] done: {steps} steps in {:.1} s", self.t0.elapsed().as_secs_f64());
        }
    }
}

fn pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        if n == 0 {
            bail!("--threads 0 is out of range: allowed 1 or more");
        }
        b = b.num_threads(n);
    }
    Ok(b.build()?)
}

fn cmd_run(a: RunArgs) -> Result<Ending> {
    use bdem::checkpoint;
    use bdem::run::{run_to_folder, RunFailure, RunPlan};
    let opts = RunOptions { allow_unstable_dt: a.allow_unstable_dt };
    let pool = pool(a.threads)?;
    let selected = bdem::backend::select(bdem::backend::Requested::Backend(a.backend), None)?;
    // the deck first (a resumed run's from its checkpoint), to know whether CUDA can run it
    let resumed = match &a.resume {
        Some(dir) => Some(checkpoint::read(&dir.join(checkpoint::FILE_NAME))?),
        None => None,
    };
    let deck = match &resumed {
        Some((d, _)) => d.clone(),
        None => load_deck(&a.deck)?,
    };
    let backend = selected.for_deck(&deck)?;
    if let Some(note) = backend.fallback_note() {
        if !a.quiet {
            eprintln!("{note}");
        }
    }
    let out = a.resume.clone().unwrap_or_else(|| a.out.clone());
    let plan = RunPlan {
        out: Some(out.clone()),
        checkpoint_every: a.checkpoint_every,
        vtk_every: a.vtk_every,
        resumed: a.resume.is_some(),
    };
    let engine = backend.engine();
    if backend.is_cuda() && !a.quiet {
        eprintln!("backend: {}", engine.name());
    }
    let t0 = Instant::now();
    let mut obs = Progress::new(a.quiet);
    let (deck, comp) = match (resumed, &a.resume) {
        (Some((deck, c)), Some(dir)) => {
            if !a.quiet {
                eprintln!(
                    "resuming {} at step {} (eps {:.4})",
                    dir.display(),
                    c.system.step,
                    c.records.last().map(|r| r.eps_yy).unwrap_or(0.0)
                );
            }
            (deck, Some(c))
        }
        _ => {
            deck.check_time_step(opts.allow_unstable_dt)?;
            (deck, None)
        }
    };
    let result = match pool.install(|| run_to_folder(&deck, comp, &opts, &plan, &*engine, &mut obs)) {
        Ok(r) => r,
        Err(RunFailure::Unstable { message }) => {
            eprintln!("error: {message}");
            return Ok(Ending::Unstable);
        }
        // The run's own error as it is, so that the exit status sees a watchdog stop in
        // the preparation (3) as before.
        Err(RunFailure::Run(e)) => return Err(e.into()),
        Err(e) => return Err(e.into()),
    };
    let s = &result.summary;
    if a.json {
        println!("{}", serde_json::to_string(s).expect("summary serialises"));
        return Ok(Ending::Done);
    }
    let mut lines = s.describe().into_iter();
    if let Some(first) = lines.next() {
        println!("bdem run: {first}, {:.1} s wall -> {}", t0.elapsed().as_secs_f64(), out.display());
    }
    for l in lines {
        println!("{l}");
    }
    Ok(Ending::Done)
}

fn cmd_check(deck: String, set: Vec<String>) -> Result<()> {
    let a = match deck.strip_prefix("preset:") {
        Some(name) => DeckArgs { deck: None, preset: name.to_string(), set, seed: None },
        None => DeckArgs { deck: Some(PathBuf::from(deck)), preset: "paper".into(), set, seed: None },
    };
    let d = load_deck(&a)?;
    let b = d.time_step_bound();
    let dt = d.time_step();
    print!("{}", d.to_toml());
    println!("\n# time step: {dt:.4e} s = {:.3} of the bound", dt / b.tau_max_s);
    println!("# bound: {}", b.explain());
    let est = d.step_estimate();
    println!(
        "# estimated steps: settle <= {}, relax <= {}, compression ~ {} (h0 ~ {:.4e} m at packing fraction {}); \
         ~ {:.3e} particle-steps",
        est.settle_max,
        est.relax_max,
        est.compression,
        est.h0_m,
        bdem::deck::ESTIMATE_PACKING_FRACTION,
        est.particle_steps
    );
    if dt > b.tau_max_s {
        bail!(
            "time step {dt:.4e} s is above the bound {:.4e} s: `bdem run` refuses it without --allow-unstable-dt",
            b.tau_max_s
        );
    }
    Ok(())
}

fn cmd_bench(a: BenchArgs) -> Result<()> {
    let deck = load_deck(&a.deck)?;
    // The GPU rows' device, before the preparation and the CPU rows (minutes on a big deck).
    if a.gpu_batch.contains(&0) {
        bail!("--gpu-batch 0 is out of range: allowed 1 or more samples");
    }
    if !a.gpu_batch.is_empty() {
        bdem::backend::select(bdem::backend::Requested::GpuBatch, None)?.for_deck(&deck)?;
    }
    let all = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    let threads = if a.threads.is_empty() {
        if all > 1 {
            vec![1, all]
        } else {
            vec![1]
        }
    } else {
        a.threads.clone()
    };
    let mut obs = Progress::new(a.json);
    let base_c = pool(None)?.install(|| bdem::protocol::start(&deck, &RunOptions::default(), &mut obs))?;
    let base = base_c.system.clone();
    if let Some(dir) = &a.peer_inputs {
        let files = bdem::validate::peer_bench::write_peer_inputs(&base, &deck, dir, a.liggghts_steps, a.yade_steps)?;
        eprintln!("peer inputs: {}", files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>().join(", "));
    }
    let mut rows = Vec::new();
    for &t in &threads {
        rows.push(time_steps(&base, a.steps, t)?);
    }
    let mut gpu_rows = Vec::new();
    for &b in &a.gpu_batch {
        gpu_rows.push(bdem::backend::gpu_bench::time_batch(&base_c, b, a.gpu_steps)?);
    }
    let bpp = engine_bytes_per_particle(&base);
    let rss = peak_rss_bytes();
    if a.json {
        println!(
            "{}",
            serde_json::json!({"rows": rows, "gpu_rows": gpu_rows, "engine_bytes_per_particle": bpp, "peak_rss_bytes": rss})
        );
        return Ok(());
    }
    print_gpu_rows(&gpu_rows, &rows);
    println!("bdem bench: deck hash {}, {} steps per row", &deck.hash()[..12], a.steps);
    println!(
        "{:>7} {:>10} {:>9} {:>14} {:>16} {:>9} {:>8} {:>7}",
        "threads", "particles", "seconds", "p-steps/s", "p-steps/s/thread", "rebuild%", "rebuilds", "pairs"
    );
    for r in &rows {
        println!(
            "{:>7} {:>10} {:>9.3} {:>14.4e} {:>16.4e} {:>8.2}% {:>8} {:>7}",
            r.threads,
            r.particles,
            r.seconds,
            r.particle_steps_per_s,
            r.particle_steps_per_s_per_thread,
            100.0 * r.rebuild_share,
            r.rebuilds,
            r.pairs
        );
    }
    println!(
        "engine arrays: {bpp:.0} bytes per particle; peak RSS {}",
        rss.map(|b| format!("{:.1} MiB", b as f64 / 1048576.0)).unwrap_or("n/a".into())
    );
    Ok(())
}

/// The GPU rows of `bdem bench`, with the gain over the fastest CPU row.
fn print_gpu_rows(gpu: &[bdem::backend::gpu_bench::GpuBenchRow], cpu: &[bdem::bench::BenchRow]) {
    if gpu.is_empty() {
        return;
    }
    let best_cpu = cpu.iter().map(|r| r.particle_steps_per_s).fold(0.0, f64::max);
    println!(
        "bdem bench --backend cuda: {} ({} steps per row; step: {})",
        gpu[0].device,
        gpu[0].steps,
        if gpu[0].pair_pass { "pair pass, BDEM_GPU_PAIR_PASS=1" } else { "fused" }
    );
    println!(
        "{:>7} {:>10} {:>9} {:>14} {:>12} {:>10} {:>9} {:>9}",
        "samples", "particles", "seconds", "p-steps/s", "x best CPU", "B/particle", "roofline", "setup s"
    );
    for r in gpu {
        println!(
            "{:>7} {:>10} {:>9.3} {:>14.4e} {:>12.1} {:>10.0} {:>8.1}% {:>9.2}",
            r.samples,
            r.particles * r.samples,
            r.seconds,
            r.particle_steps_per_s,
            if best_cpu > 0.0 { r.particle_steps_per_s / best_cpu } else { f64::NAN },
            r.device_bytes_per_particle,
            100.0 * r.roofline_fraction,
            r.setup_seconds
        );
    }
}

/// What `bdem validate <peer>` is given, the same for every peer.
struct PeerArgs<'a> {
    cases: &'a [String],
    cases_dir: &'a std::path::Path,
    binary: Option<&'a std::path::Path>,
    write_references: Option<&'a std::path::Path>,
    references: Option<&'a std::path::Path>,
}

impl<'a> From<&'a LiggghtsArgs> for PeerArgs<'a> {
    fn from(a: &'a LiggghtsArgs) -> Self {
        PeerArgs {
            cases: &a.cases,
            cases_dir: &a.cases_dir,
            binary: a.liggghts.as_deref(),
            write_references: a.write_references.as_deref(),
            references: a.references.as_deref(),
        }
    }
}

impl<'a> From<&'a YadeArgs> for PeerArgs<'a> {
    fn from(a: &'a YadeArgs) -> Self {
        PeerArgs {
            cases: &a.cases,
            cases_dir: &a.cases_dir,
            binary: a.yade.as_deref(),
            write_references: a.write_references.as_deref(),
            references: a.references.as_deref(),
        }
    }
}

/// `bdem validate <peer>`: Ok(true) when every check passed.
/// One peer's validation: the report folder DIR/<peer>/, the table on stdout; whether
/// every check held, and the peer's part of VERIFICATION.md.
fn cmd_validate_peer(
    peer: &dyn bdem::validate::peer::Peer,
    a: PeerArgs,
    report: &std::path::Path,
) -> Result<(bool, bdem::validate::PeerRecord)> {
    use bdem::validate as v;
    let cases = v::load_cases(a.cases_dir, a.cases)?;
    let dir = report.join(peer.subcommand());
    let (results, peer_line) = match a.references {
        Some(refs) => {
            let n = v::verify_provenance(refs)?;
            let results = v::compare_stored(peer, &cases, refs, Some(&dir))?;
            (results, format!("stored {} outputs in {} ({n} files, sha256 checked)", peer.name(), refs.display()))
        }
        None => {
            let binary = peer.find(a.binary).map_err(|e| {
                let ci = std::env::var_os("CI").is_some();
                anyhow::anyhow!(
                    "{e}{}",
                    if ci { " (CI is set: a missing peer is a failure, never a skip)" } else { "" }
                )
            })?;
            let banner = peer.version(&binary)?;
            let results = v::validate_live(peer, &binary, &cases, &dir)?;
            if let Some(refs) = a.write_references {
                let info =
                    v::PeerInfo { banner: banner.clone(), package: peer.package_version(), binary: binary.clone() };
                v::write_references(peer, &results, &dir, refs, a.cases_dir, &info)?;
                eprintln!("references written to {}", refs.display());
            }
            (results, format!("{banner} ({})", binary.display()))
        }
    };
    let text = v::report::write_summary(&dir, &results, peer.name(), &v::report_header(&peer_line))?;
    print!("{text}");
    let record = v::PeerRecord::new(peer.name(), &peer_line, a.cases_dir, &results);
    Ok((results.iter().all(|r| r.passed()), record))
}

fn cmd_validate(a: ValidateArgs) -> Result<Ending> {
    use bdem::validate::peer::{
        liggghts::{self, Liggghts},
        yade::Yade,
    };
    // Read first: a bad table is refused before any peer runs.
    let closed = match &a.closed_forms {
        Some(p) => bdem::validate::read_closed_forms(p)?,
        None => Vec::new(),
    };
    let parts = match &a.peer {
        Some(PeerCommand::Liggghts(l)) => vec![cmd_validate_peer(&Liggghts, l.into(), &a.report)?],
        Some(PeerCommand::Yade(y)) => vec![cmd_validate_peer(&Yade, y.into(), &a.report)?],
        // Every peer bdem knows (LIGGGHTS, then YADE), each with all its cases.
        None => {
            let all = LiggghtsArgs { cases_dir: liggghts::CASES_DIR.into(), ..Default::default() };
            vec![
                cmd_validate_peer(&Liggghts, (&all).into(), &a.report)?,
                cmd_validate_peer(&Yade, (&YadeArgs::default()).into(), &a.report)?,
            ]
        }
    };
    let ok = parts.iter().all(|(ok, _)| *ok) && closed.iter().all(|c| c.pass());
    let records: Vec<_> = parts.into_iter().map(|(_, r)| r).collect();
    bdem::validate::write_verification(&a.report, &records, &closed)?;
    eprintln!("verification record: {}", a.report.join(bdem::validate::VERIFICATION_FILE).display());
    Ok(if ok { Ending::Done } else { Ending::Failed })
}

/// A closed stdout (`bdem study status DIR | head`) ends the process quietly, as it does
/// any Unix filter, instead of panicking in `println!`: the default action of SIGPIPE,
/// which Rust's runtime sets to "ignore" before `main`.
fn restore_sigpipe() {
    #[cfg(unix)]
    // SAFETY: signal(2) with a valid signal number and SIG_DFL, before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() -> ExitCode {
    restore_sigpipe();
    let cli = Cli::parse();
    let done = Ending::after::<anyhow::Error>;
    let r = match cli.command {
        Command::Run(a) => cmd_run(a),
        Command::Presets { name } => done(match name {
            None => {
                let w = PRESETS.iter().map(|p| p.0.len()).max().unwrap_or(0);
                for (n, d, _) in PRESETS {
                    println!("{n:<w$} {d}");
                }
                Ok(())
            }
            Some(n) => match preset(&n) {
                Some(t) => {
                    print!("{t}");
                    Ok(())
                }
                None => Err(anyhow::anyhow!(
                    "unknown preset `{n}`; known: {}",
                    PRESETS.iter().map(|p| p.0).collect::<Vec<_>>().join(", ")
                )),
            },
        }),
        Command::Check { deck, set } => done(cmd_check(deck, set)),
        Command::Bench(a) => done(cmd_bench(a)),
        Command::Render { run, strain, width } => done(
            bdem::output::render::render_at_strain(&run, strain, width)
                .map(|r| {
                    if let Some(note) = r.outside() {
                        eprintln!("note: {note}");
                    }
                    println!("frame at eps = {:.4} -> {} and {}", r.frame_strain, r.png.display(), r.svg.display())
                })
                .map_err(anyhow::Error::from),
        ),
        Command::Validate(a) => cmd_validate(a),
        Command::Study(a) => bdem::study::cli::run(a),
        Command::Calibrate(a) => bdem::calibrate::cli::run(a),
    };
    match r {
        Ok(ending) => ExitCode::from(ending.code()),
        Err(e) => {
            eprintln!("error: {}", bdem::error_chain::one_line(e.chain()));
            // The watchdog's error: 3; anything else (bad input, I/O): 2 (bdem::exit).
            let unstable = e.chain().any(|c| {
                matches!(c.downcast_ref::<bdem::protocol::RunError>(), Some(bdem::protocol::RunError::Unstable { .. }))
            });
            ExitCode::from(if unstable { EXIT_UNSTABLE } else { EXIT_ERROR })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Arc, Mutex};

    /// A terminal of 80 columns that keeps what is drawn on it.
    #[derive(Debug, Clone, Default)]
    struct Term80(Arc<Mutex<Vec<String>>>);

    impl indicatif::TermLike for Term80 {
        fn width(&self) -> u16 {
            80
        }
        fn move_cursor_up(&self, _: usize) -> std::io::Result<()> {
            Ok(())
        }
        fn move_cursor_down(&self, _: usize) -> std::io::Result<()> {
            Ok(())
        }
        fn move_cursor_right(&self, _: usize) -> std::io::Result<()> {
            Ok(())
        }
        fn move_cursor_left(&self, _: usize) -> std::io::Result<()> {
            Ok(())
        }
        fn write_line(&self, s: &str) -> std::io::Result<()> {
            self.0.lock().unwrap().push(s.to_string());
            Ok(())
        }
        fn write_str(&self, s: &str) -> std::io::Result<()> {
            self.write_line(s)
        }
        fn clear_line(&self) -> std::io::Result<()> {
            Ok(())
        }
        fn flush(&self) -> std::io::Result<()> {
            Ok(())
        }
    }

    /// On an 80-column terminal the bar and its message are one line of at most 80
    /// columns, for every phase name and the messages the runs give; a longer message is
    /// cut, not wrapped.
    #[test]
    fn bar_and_message_fit_one_line_of_80_columns() {
        // Each phase with the longest message it gives (uniaxial.rs, gpu_batch.rs).
        let phases = [
            ("deposition", ""),
            ("settle", "rms speed -1.234e-3 m/s"),
            ("relax", "rms speed -1.234e-3 m/s"),
            ("compression", "eps 0.0123 sigma_yy -1.234e8 Pa"),
            ("compression (cuda)", "400 of 400 samples running"),
        ];
        let long = "x".repeat(120);
        for (name, longest) in phases {
            for message in [longest, long.as_str()] {
                let term = Term80::default();
                let b = ProgressBar::with_draw_target(
                    Some(1_000_000),
                    indicatif::ProgressDrawTarget::term_like(Box::new(term.clone())),
                );
                b.set_style(bar_style());
                b.set_prefix(name.to_string());
                b.set_message(message.to_string());
                b.set_position(123_456);
                b.tick();
                let drawn = term.0.lock().unwrap().clone();
                // indicatif writes the bar's line, then may write empty strings.
                let last = drawn.iter().rev().find(|l| l.contains(name)).expect("the bar was drawn");
                assert!(!last.contains('\n'), "{last:?}");
                let columns = last.chars().count();
                assert!(columns <= 80, "{name}: {columns} columns: {last:?}");
                if message.len() < 40 {
                    assert!(last.ends_with(message), "{name}: the message is cut: {last:?}");
                }
            }
        }
    }

    /// Piped, a line gives the time elapsed and an estimate of the time left.
    #[test]
    fn piped_progress_lines_give_the_time_left() {
        assert_eq!(
            progress_line("compression", 250, 1000, 30.0, "eps 0.0010 sigma_yy 1.000e5 Pa"),
            "[compression] 25% (250/1000 steps, 30 s elapsed, about 1 min 30 s left) eps 0.0010 sigma_yy 1.000e5 Pa"
        );
        assert_eq!(
            progress_line("settle", 100, 1000, 4000.0, ""),
            "[settle] 10% (100/1000 steps, 1 h 06 min elapsed, about 10 h 00 min left) "
        );
        assert!(progress_line("compression", 1200, 1000, 60.0, "")
            .contains("100% (1200/1000 steps, 1 min 00 s elapsed, past the estimated total)"));
        assert!(progress_line("deposition", 0, 0, 0.0, "").contains("0 s elapsed, time left not known yet"));
    }
}
