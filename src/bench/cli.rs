//! `bdem bench`: its arguments (clap) and its table; the timing is [`super`]'s and the
//! CUDA rows are `backend::gpu_bench`'s.

use super::{engine_bytes_per_particle, peak_rss_bytes, time_steps};
use crate::deck::args::{load_deck, DeckArgs};
use crate::output::progress::Progress;
use crate::protocol::RunOptions;
use anyhow::{bail, Result};
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
/// `bdem bench`: particle-steps per second of a deck's sample on the CPU (and CUDA).
pub struct BenchArgs {
    /// The deck whose sample is timed.
    #[command(flatten)]
    pub deck: DeckArgs,
    /// Steps timed per thread count.
    #[arg(value_parser = crate::cli::args::integer::<u64>, long, default_value_t = 20000)]
    pub steps: u64,
    /// Thread counts to time (default: 1 and all cores).
    #[arg(value_parser = crate::cli::args::integer::<usize>, long, value_delimiter = ',')]
    pub threads: Vec<usize>,
    /// Print the table as JSON.
    #[arg(long)]
    pub json: bool,
    /// Also write the timed sample as a LIGGGHTS deck (DIR/liggghts/) and a YADE script
    /// (DIR/yade/) that time the same step (scripts/bench-vs-peers.sh runs them).
    #[arg(long, value_name = "DIR")]
    pub peer_inputs: Option<PathBuf>,
    /// Steps the LIGGGHTS deck times (with --peer-inputs).
    #[arg(value_parser = crate::cli::args::integer::<u64>, long, value_name = "N", default_value_t = 20000)]
    pub liggghts_steps: u64,
    /// Steps the YADE script times (with --peer-inputs).
    #[arg(value_parser = crate::cli::args::integer::<u64>, long, value_name = "N", default_value_t = 3000)]
    pub yade_steps: u64,
    /// Also time the CUDA backend on batches of this many copies of the sample
    /// (e.g. --gpu-batch 1,400), after the CPU rows.
    #[arg(value_parser = crate::cli::args::integer::<usize>, long, value_delimiter = ',', value_name = "B")]
    pub gpu_batch: Vec<usize>,
    /// Steps timed per GPU batch.
    #[arg(value_parser = crate::cli::args::integer::<u64>, long, value_name = "N", default_value_t = 20000)]
    pub gpu_steps: u64,
}

/// `bdem bench`: the table (or `--json`) on stdout.
pub fn run(a: BenchArgs) -> Result<()> {
    let deck = load_deck(&a.deck)?;
    // The GPU rows' device, before the preparation and the CPU rows (minutes on a big deck).
    if a.gpu_batch.contains(&0) {
        bail!("--gpu-batch 0 is out of range: allowed 1 or more samples");
    }
    if !a.gpu_batch.is_empty() {
        crate::backend::select(crate::backend::Requested::GpuBatch, None)?.for_deck(&deck)?;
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
    let base_c = rayon::ThreadPoolBuilder::new()
        .build()?
        .install(|| crate::protocol::start(&deck, &RunOptions::default(), &mut obs))?;
    let base = base_c.system.clone();
    if let Some(dir) = &a.peer_inputs {
        let files = crate::validate::peer_bench::write_peer_inputs(&base, &deck, dir, a.liggghts_steps, a.yade_steps)?;
        eprintln!("peer inputs: {}", files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>().join(", "));
    }
    let mut rows = Vec::new();
    for &t in &threads {
        rows.push(time_steps(&base, a.steps, t)?);
    }
    let mut gpu_rows = Vec::new();
    for &b in &a.gpu_batch {
        gpu_rows.push(crate::backend::gpu_bench::time_batch(&base_c, b, a.gpu_steps)?);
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
fn print_gpu_rows(gpu: &[crate::backend::gpu_bench::GpuBenchRow], cpu: &[crate::bench::BenchRow]) {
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
