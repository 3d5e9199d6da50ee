//! The `bdem` command. Thin: it parses arguments, reads decks and hands the work to the
//! library.
//!
//! Each subcommand's arguments and printing live beside the library code it drives
//! (`deck::args`, `bench::cli`, `validate::cli`, `study::cli`, `calibrate::cli`); here are
//! the command table, `bdem run`, `bdem check`, `bdem presets` and `bdem render`, and the
//! exit status.

use anyhow::{bail, Result};
use bdem::cli::exit::{Ending, EXIT_ERROR, EXIT_UNSTABLE};
use bdem::deck::args::{load_deck, DeckArgs};
use bdem::deck::presets::{preset, PRESETS};
use bdem::output::progress::Progress;
use bdem::protocol::RunOptions;
use clap::{Args, Parser, Subcommand};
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
    Bench(bdem::bench::cli::BenchArgs),
    /// Draw a run's sample at a strain as circles with the broken bonds marked (PNG and
    /// SVG in the run folder; needs frames recorded with `bdem run --vtk-every N`).
    Render {
        /// The run folder.
        run: PathBuf,
        /// Strain eps_yy of the frame to draw: the closest recorded frame is drawn, and
        /// the files are named after its strain (beyond the last frame: the last one,
        /// with a note). Negative values are accepted: --strain -0.001, --strain -1e-4.
        #[arg(value_parser = bdem::cli::args::number, long, default_value_t = 0.0, allow_hyphen_values = true)]
        strain: f64,
        /// Picture width in pixels.
        #[arg(value_parser = bdem::cli::args::integer::<u32>, long, default_value_t = 900)]
        width: u32,
    },
    /// Compare bdem with peer codes on the validation cases; without a peer, every peer
    /// (LIGGGHTS and YADE). Prints the table, writes the report, exits 1 if a check fails.
    Validate(bdem::validate::cli::ValidateArgs),
    /// Parameter studies: `bdem study run paper` runs the paper's 400-run experiment
    /// (docs/model.md §8), resumable and shardable; status, merge, report, show.
    Study(bdem::study::cli::StudyArgs),
    /// Find the free micro-parameters whose runs meet measured targets (sigma_c, E, ...):
    /// `bdem calibrate CALIB.toml --out DIR`, `bdem calibrate example` (docs/calibrate/).
    Calibrate(bdem::calibrate::cli::CalibrateArgs),
}

#[derive(Args)]
struct RunArgs {
    #[command(flatten)]
    deck: DeckArgs,
    /// Output folder (created; files in it are replaced atomically).
    #[arg(long, default_value = "out/run")]
    out: PathBuf,
    /// Worker threads (default: all cores).
    #[arg(value_parser = bdem::cli::args::integer::<usize>, long)]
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
    #[arg(value_parser = bdem::cli::args::integer::<u64>, long, value_name = "N", default_value_t = 0)]
    checkpoint_every: u64,
    /// Print the summary as JSON on stdout instead of the one-line result (for scripts).
    #[arg(long)]
    json: bool,
    /// Write a ParaView frame (OUT/vtk/frame_STEP.vtu, listed in OUT/vtk/series.pvd) at
    /// the start of compression, then at least every N compression steps, and at the end.
    #[arg(value_parser = bdem::cli::args::integer::<u64>, long, value_name = "N", default_value_t = 0)]
    vtk_every: u64,
    /// Engine of the compression phase: cpu, cuda, or auto (CUDA when a device is
    /// usable, else the CPU; saying why when auto is given). Default: auto. Preparation
    /// always runs on the CPU.
    #[arg(long, value_enum)]
    backend: Option<bdem::backend::BackendChoice>,
    /// Resume the run whose checkpoint is DIR/checkpoint.bin (its deck is in it; --deck,
    /// --preset, --set and --seed are ignored) and write its outputs into DIR.
    #[arg(long, value_name = "DIR")]
    resume: Option<PathBuf>,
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
    if a.resume.is_none() {
        bdem::cli::args::out_folder("--out", &a.out).map_err(anyhow::Error::msg)?;
    }
    let opts = RunOptions { allow_unstable_dt: a.allow_unstable_dt };
    let pool = pool(a.threads)?;
    let choice = a.backend.unwrap_or(bdem::backend::BackendChoice::Auto);
    let selected = bdem::backend::select(bdem::backend::Requested::Backend(choice), None)?;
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
    // The default falls back to the CPU without a word (summary.json's `backend` says
    // what ran); `--backend auto` given says why it is not CUDA.
    if let Some(note) = backend.fallback_note() {
        if !a.quiet && a.backend.is_some() {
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
        Some(name) => DeckArgs { deck: None, preset: Some(name.to_string()), set, seed: None },
        None => DeckArgs { deck: Some(PathBuf::from(deck)), preset: None, set, seed: None },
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
        Command::Bench(a) => done(bdem::bench::cli::run(a)),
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
        Command::Validate(a) => bdem::validate::cli::run(a),
        Command::Study(a) => bdem::study::cli::run(a),
        Command::Calibrate(a) => bdem::calibrate::cli::run(a),
    };
    match r {
        Ok(ending) => ExitCode::from(ending.code()),
        Err(e) => {
            eprintln!("error: {}", bdem::cli::error_chain::one_line(e.chain()));
            // The watchdog's error: 3; anything else (bad input, I/O): 2 (bdem::cli::exit).
            let unstable = e.chain().any(|c| {
                matches!(c.downcast_ref::<bdem::protocol::RunError>(), Some(bdem::protocol::RunError::Unstable { .. }))
            });
            ExitCode::from(if unstable { EXIT_UNSTABLE } else { EXIT_ERROR })
        }
    }
}
