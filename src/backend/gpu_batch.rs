//! The compression phase of many samples at once on CUDA device 0.
//!
//! [`compress_batch`] takes compressions that have started on the host
//! ([`LoadingPhase::start`], after the CPU's preparation), runs each until its own stop
//! (eps_max, or the early stop after the peak) with the kernels `bdem_step` and
//! `bdem_maintain` (`kernels/step.cu`, `kernels/maintain.cu`), and hands back each
//! compression finished, as [`LoadingPhase::run`] would have left it: the same records, the
//! same breaks, the same final state, the same step count.
//!
//! # How the device runs a batch
//!
//! Each step is two launches: `bdem_step` (one thread per particle of the whole batch)
//! and `bdem_maintain` (one block per sample: record, early stop, rebuild when due); with
//! the pair pass ([`GpuOptions::pair_pass`]) three: `bdem_pairs` (each pair evaluated once,
//! at its lower end) and `bdem_gather` (the sums and the integration) instead of
//! `bdem_step`, the same operations in the same order. The launches of a step are
//! captured `graph_steps` times into one CUDA graph, which the host launches again and
//! again; between launches it reads only the samples' small
//! bookkeeping (every `sync_every` launches) to learn when all have stopped. A stopped
//! sample's threads return at once, and its state at the stop is kept in the snapshot
//! arrays, so the samples of a batch need not stop together.
//!
//! # What agrees with the CPU, and how closely
//!
//! The trajectory (positions, velocities, pair histories, breaks, rebuild steps) is the
//! CPU's bit for bit: the same law (`kernels/law.cuh`), the same gather order, the same
//! integrator, all with `--fmad=false`. The record sums (P&C stress, wall force, kinetic
//! energy) are added in a different order (a fixed tree per sample), so they agree with the
//! CPU's to rounding. The watchdog's thresholds are checked at every record rather than
//! every 100 steps, and its kinetic-energy growth test is not applied on the device; the
//! final state is checked on the host with the full watchdog.

use super::arrays::{BatchArrays, OnDevice, OnHost};
use super::batch::{self, BatchPointers, HostBatch, SampleSetup, STOP_RUNNING};
use super::cuda;
use super::error::CudaError;
pub use super::readback::{finish, BatchPlan, Readback};
use crate::deck::StressSource;
use crate::physics::math::Real;
pub use crate::protocol::loading::engine::SetupSplit;
use crate::protocol::EngineFailure;
use crate::protocol::{LoadingPhase, Observer, RunError};
use cudarc::driver::{DriverError, LaunchConfig, PushKernelArg};
use std::time::{Duration, Instant};

/// Threads per block of `bdem_step`, `bdem_pairs` and `bdem_gather` (`BDEM_STEP_BLOCK` of
/// kernels/step.cu).
pub const STEP_BLOCK: u32 = 128;
/// Threads per block of `bdem_maintain` (`BDEM_MAINT_THREADS`).
pub const MAINT_BLOCK: u32 = 256;

/// Options of a device run.
#[derive(Clone, Copy, Debug)]
pub struct GpuOptions {
    /// Steps per CUDA graph (even: the buffers alternate).
    pub graph_steps: u32,
    /// Graph launches between two looks at the samples' bookkeeping.
    pub sync_every: u32,
    /// Stop every sample after this many steps (a benchmark or a parity test); `None`
    /// runs each to its own stop.
    pub max_steps: Option<u64>,
    /// Pause every sample at its first record at least this many steps on (a multiple of
    /// its record interval, at least one interval; `protocol::loading::engine::Until::Steps`), so
    /// that the compression handed back can go on from there exactly as if it had not
    /// stopped: on the device again or on the CPU, after a checkpoint (`study::device_queue`,
    /// `run::compress_to_folder`). `None`: no pause.
    pub pause_after: Option<u64>,
    /// CUDA device ordinal (default 0); a study on several GPUs runs one batch per device
    /// at a time.
    pub device: usize,
    /// Run each step as the pair pass (`bdem_pairs`, then `bdem_gather`: every pair's law
    /// evaluated once, at its lower end, its force kept in its slot, 16 bytes per slot and
    /// 24 more for the record terms) instead of the fused `bdem_step` (every pair evaluated
    /// at both ends). The same operations in the same order, so the same bits; which is
    /// faster is the device's to say (`scripts/gpu-profile.sh`): on the H100 of
    /// 2026-12-21 the pair pass (without twin stores, kernels/step.cu) is, 2.98e9
    /// particle-steps/s at 400 samples against 2.68e9 fused. `None` (the default): the
    /// environment's `BDEM_GPU_PAIR_PASS` (unset, empty or `1`: the pair pass; `0`: fused).
    pub pair_pass: Option<bool>,
}

/// Name of the environment variable that chooses the pair pass when
/// [`GpuOptions::pair_pass`] is `None`.
pub const PAIR_PASS_ENV: &str = "BDEM_GPU_PAIR_PASS";

/// Whether a run uses the pair pass: `opts.pair_pass`, else `BDEM_GPU_PAIR_PASS` (unset,
/// empty or `1`: yes, the default; `0`: the fused step; anything else is an error naming
/// the variable, its value and the values allowed: [`CudaError::Setting`]).
pub fn pair_pass(opts: &GpuOptions) -> Result<bool, CudaError> {
    if let Some(p) = opts.pair_pass {
        return Ok(p);
    }
    parse_pair_pass(std::env::var(PAIR_PASS_ENV).ok().as_deref())
}

fn parse_pair_pass(v: Option<&str>) -> Result<bool, CudaError> {
    match v.map(str::trim) {
        Some("0") => Ok(false),
        None | Some("") | Some("1") => Ok(true),
        Some(other) => Err(CudaError::Setting {
            variable: PAIR_PASS_ENV,
            value: other.to_string(),
            allowed: "0 (fused step) and 1 (pair pass)",
        }),
    }
}

impl Default for GpuOptions {
    fn default() -> Self {
        GpuOptions { graph_steps: 100, sync_every: 20, max_steps: None, pause_after: None, device: 0, pair_pass: None }
    }
}

/// How a device run went, for the benchmark and the logs.
#[derive(Clone, Debug, Default)]
pub struct GpuRunStats {
    /// The device's name.
    pub device: String,
    /// Samples in the batch.
    pub samples: usize,
    /// Particles in the batch (walls included).
    pub particles: usize,
    /// Neighbour slots per particle M.
    pub slots: usize,
    /// The steps ran as the pair pass (`bdem_pairs`, `bdem_gather`), not fused.
    pub pair_pass: bool,
    /// Device memory of the batch's arrays (bytes).
    pub device_bytes: usize,
    /// Steps launched (the longest sample's).
    pub steps_launched: u64,
    /// Particle-steps done by samples still running (stopped ones excluded).
    pub particle_steps: u64,
    /// Time from the first graph launch to the last sample's stop.
    pub run_time: Duration,
    /// Time to build, upload, compile and capture (the sum of `setup_split`).
    pub setup_time: Duration,
    /// The setup's parts.
    pub setup_split: SetupSplit,
    /// Time to download and assemble the results.
    pub finish_time: Duration,
}

/// What a device run gives back: one result per compression handed in, in order, and the
/// run's statistics.
pub struct BatchOutcome {
    /// Each compression finished (or paused at `max_steps`), or why it failed.
    pub results: Vec<Result<LoadingPhase, RunError>>,
    /// Statistics.
    pub stats: GpuRunStats,
}

fn derr(call: &'static str) -> impl Fn(DriverError) -> CudaError {
    move |e| CudaError::driver(call, e)
}

/// The setup of one compression for the device (its loading plan and watchdog limits).
fn setup_of(c: &LoadingPhase, opts: &GpuOptions) -> SampleSetup {
    let est = c.total_estimate();
    let plan = &c.plan;
    SampleSetup {
        eps_max: plan.eps_max,
        stop_fraction: plan.stop_below_peak_fraction,
        stop_window: plan.stop_window_strain,
        stress_wall: plan.stress_source == StressSource::Wall,
        thickness: plan.thickness_m,
        limits: plan.watchdog.limits(),
        max_steps: opts
            .max_steps
            .unwrap_or(u64::MAX)
            .min(opts.pause_after.map_or(u64::MAX, |p| p.div_ceil(c.interval.max(1)).max(1) * c.interval.max(1))),
        rec_capacity: (est / c.interval.max(1)) as usize + 16,
        y_top_pre: c.system.particles.pos[c.top].y,
    }
}

/// Steps 1 of the device run on the host: for each compression the CPU loop's top (the
/// stop test, the strain of the break records) and the first half kick, drift and rebuild
/// ([`crate::physics::system::System::begin_step`]); then the batch of those still going.
///
/// Whether the kernels can run a compression's deck is decided where the backend is
/// chosen ([`super::Selected::for_deck`], [`super::cuda_supports`]), not here: this code reads only
/// each compression's [`crate::protocol::LoadingPlan`].
pub fn plan(comps: Vec<LoadingPhase>, opts: &GpuOptions) -> Result<BatchPlan, CudaError> {
    let pair_pass = pair_pass(opts)?;
    let mut results: Vec<Option<Result<LoadingPhase, RunError>>> = Vec::with_capacity(comps.len());
    let mut running: Vec<(usize, LoadingPhase, u64, Real)> = Vec::new();
    let mut setups = Vec::new();
    for (k, mut c) in comps.into_iter().enumerate() {
        if c.done || c.should_stop() {
            c.done = true;
            results.push(Some(Ok(c)));
            continue;
        }
        // The device counts steps from the batch's start and records every `interval` of
        // them: the CPU's record steps only if the run starts at one (a fresh compression,
        // or one paused at a record, as `pause_after` and the CPU's checkpoints do).
        if c.steps.compression % c.interval.max(1) != 0 {
            results.push(Some(Err(RunError::Gpu(EngineFailure::new(CudaError::NotAtRecordStep {
                step: c.steps.compression,
                interval: c.interval,
            })))));
            continue;
        }
        let setup = setup_of(&c, opts);
        let (step0, time0) = (c.system.step, c.system.time);
        c.system.current_strain = (c.h0 - c.height()) / c.h0;
        if let Err(e) = c.system.begin_step() {
            results.push(Some(Err(RunError::Engine(e))));
            continue;
        }
        results.push(None);
        setups.push(setup);
        running.push((k, c, step0, time0));
    }
    let batch = if running.is_empty() {
        None
    } else {
        let refs: Vec<&LoadingPhase> = running.iter().map(|r| &r.1).collect();
        Some(batch::build(&refs, &setups)?)
    };
    Ok(BatchPlan { results, running, batch, pair_pass })
}

/// Runs the compression phase of every compression on the GPU; see the module docs.
///
/// `Err` (never a panic) when the device cannot be used at all (no driver, no NVRTC, a
/// kernel that does not compile, a failed launch); a problem of one sample (an
/// instability, a capacity exceeded) is that sample's `Err` in the outcome.
pub fn compress_batch(
    comps: Vec<LoadingPhase>,
    opts: &GpuOptions,
    obs: &mut dyn Observer,
) -> Result<BatchOutcome, CudaError> {
    assert!(opts.graph_steps >= 2 && opts.graph_steps % 2 == 0, "graph_steps must be even and >= 2");
    let t_setup = Instant::now();
    let mut split = SetupSplit::default();
    let mut lap = Instant::now();
    let mut mark = |part: &mut f64| {
        *part = lap.elapsed().as_secs_f64();
        lap = Instant::now();
    };
    let (ctx, info) = cuda::context_on(opts.device)?;
    mark(&mut split.context_s);
    let plan = plan(comps, opts)?;
    mark(&mut split.plan_s);
    let two_pass = plan.pair_pass;
    // The fused step, or the pair pass's two kernels (one module, loaded once).
    let names: &[&str] = if two_pass { &["bdem_pairs", "bdem_gather"] } else { &["bdem_step"] };
    let mut step_fns = cuda::load_functions_on(opts.device, cuda::STEP_SOURCE, names)?.into_iter();
    let step_fn = step_fns.next().ok_or(CudaError::EmptyModule)?;
    let gather_fn = step_fns.next();
    let maint_fn = cuda::load_function_on(opts.device, cuda::MAINTAIN_SOURCE, "bdem_maintain")?;
    mark(&mut split.load_s);
    let mut stats = GpuRunStats {
        device: info.name.clone(),
        samples: plan.running.len(),
        pair_pass: two_pass,
        ..Default::default()
    };
    let Some(hb) = &plan.batch else {
        let results = finish(plan, Readback::empty());
        return Ok(BatchOutcome { results, stats });
    };
    let n = hb.sample_of.len();
    let n_samples = hb.params.len();
    stats.particles = n;
    stats.slots = hb.m as usize;

    let stream = ctx.new_stream().map_err(derr("creating a stream"))?;
    let on_device = OnDevice(&stream);
    let mut dev = BatchArrays::new(&on_device, hb, two_pass)?;
    stats.device_bytes = dev.bytes();
    let bp = dev.pointers(&on_device, n, hb.m);
    stream.synchronize().map_err(derr("uploading the batch"))?;
    mark(&mut split.upload_s);
    let step_cfg = LaunchConfig {
        grid_dim: ((n as u32).div_ceil(STEP_BLOCK), 1, 1),
        block_dim: (STEP_BLOCK, 1, 1),
        shared_mem_bytes: 0,
    };
    let maint_cfg =
        LaunchConfig { grid_dim: (n_samples as u32, 1, 1), block_dim: (MAINT_BLOCK, 1, 1), shared_mem_bytes: 0 };
    let launch_pair = |par: u32| -> Result<(), CudaError> {
        let mut l = stream.launch_builder(&step_fn);
        l.arg(&bp).arg(&par);
        // SAFETY: bdem_step or bdem_pairs (const Batch, unsigned): `bp` holds the addresses
        // of the live arrays of `dev` with the sizes the kernels index (built by
        // batch::build; the pair pass's per-slot arrays allocated when it runs); the
        // arrays outlive every launch (dropped after the final synchronize).
        unsafe { l.launch(step_cfg) }.map_err(derr("launching the step's pair kernel"))?;
        if let Some(g) = &gather_fn {
            let mut l = stream.launch_builder(g);
            l.arg(&bp).arg(&par);
            // SAFETY: as above, bdem_gather(const Batch, unsigned), after bdem_pairs.
            unsafe { l.launch(step_cfg) }.map_err(derr("launching bdem_gather"))?;
        }
        let mut l = stream.launch_builder(&maint_fn);
        l.arg(&bp).arg(&par);
        // SAFETY: as above, bdem_maintain(const Batch, unsigned), one block per sample.
        unsafe { l.launch(maint_cfg) }.map_err(derr("launching bdem_maintain"))?;
        Ok(())
    };
    stream
        .begin_capture(cudarc::driver::sys::CUstreamCaptureMode::CU_STREAM_CAPTURE_MODE_THREAD_LOCAL)
        .map_err(derr("capturing the step graph"))?;
    let captured = (0..opts.graph_steps).try_for_each(|k| launch_pair(k % 2));
    let graph = stream
        .end_capture(cudarc::driver::sys::CUgraphInstantiate_flags(0))
        .map_err(derr("instantiating the step graph"))?;
    captured?;
    let graph = graph.ok_or(CudaError::EmptyGraph)?;
    graph.upload().map_err(derr("uploading the step graph"))?;
    stream.synchronize().map_err(derr("preparing the step graph"))?;
    mark(&mut split.graph_s);
    stats.setup_time = t_setup.elapsed();
    stats.setup_split = split;

    let max_launches = longest_run(hb).div_ceil(opts.graph_steps as u64) + 1;
    obs.phase_start("compression (cuda)", longest_run(hb));
    let t_run = Instant::now();
    let mut launches = 0u64;
    let mut states = hb.state.clone();
    loop {
        for _ in 0..opts.sync_every {
            graph.launch().map_err(derr("launching the step graph"))?;
            launches += 1;
        }
        stream.memcpy_dtoh(&dev.st, &mut states).map_err(derr("reading the sample states"))?;
        stream.synchronize().map_err(derr("running the step graph"))?;
        let running_now = states.iter().filter(|s| s.stop == STOP_RUNNING).count();
        let done_steps = states.iter().map(|s| s.step).max().unwrap_or(0);
        obs.progress(done_steps, &format!("{running_now} of {n_samples} samples running"));
        if running_now == 0 || launches >= max_launches {
            break;
        }
        if obs.stop_requested() {
            // Abandoned where the graph launches left it (not at a record): nothing of
            // the segment is kept.
            let _ = stream.synchronize();
            let results = (0..plan.results.len())
                .map(|_| Err(RunError::Interrupted { phase: "compression (cuda)".into(), step: done_steps }))
                .collect();
            stats.run_time = t_run.elapsed();
            return Ok(BatchOutcome { results, stats });
        }
    }
    stats.run_time = t_run.elapsed();
    stats.steps_launched = launches * opts.graph_steps as u64;
    stats.particle_steps = states.iter().zip(&hb.params).map(|(s, p)| s.step * (p.p1 - p.p0) as u64).sum();
    obs.phase_end("compression (cuda)", stats.steps_launched);

    let t_fin = Instant::now();
    let rd = |what: &'static str| derr(what);
    let rb = Readback {
        state: states,
        snap: [
            stream.clone_dtoh(&dev.snap[0]).map_err(rd("reading positions"))?,
            stream.clone_dtoh(&dev.snap[1]).map_err(rd("reading velocities"))?,
            stream.clone_dtoh(&dev.snap[2]).map_err(rd("reading accelerations"))?,
            stream.clone_dtoh(&dev.snap[3]).map_err(rd("reading forces"))?,
        ],
        ref_pos: stream.clone_dtoh(&dev.ref_pos).map_err(rd("reading build positions"))?,
        lists: [
            stream.clone_dtoh(&dev.nb_count).map_err(rd("reading lists"))?,
            stream.clone_dtoh(&dev.nb_split).map_err(rd("reading lists"))?,
            stream.clone_dtoh(&dev.nb_j).map_err(rd("reading lists"))?,
            stream.clone_dtoh(&dev.bond_id).map_err(rd("reading bonds"))?,
        ],
        hist: [
            stream.clone_dtoh(&dev.state[0]).map_err(rd("reading histories"))?,
            stream.clone_dtoh(&dev.state[1]).map_err(rd("reading histories"))?,
        ],
        records: stream.clone_dtoh(&dev.records).map_err(rd("reading records"))?,
        events: stream.clone_dtoh(&dev.events).map_err(rd("reading break events"))?,
    };
    stream.synchronize().map_err(derr("reading the results"))?;
    drop(graph);
    drop(dev);
    let results = finish(plan, rb);
    stats.finish_time = t_fin.elapsed();
    Ok(BatchOutcome { results, stats })
}

/// The longest any sample of a batch may run (steps): its record reserve, or max_steps.
fn longest_run(hb: &HostBatch) -> u64 {
    hb.params.iter().map(|p| (p.rec_capacity as u64 * p.interval).min(p.max_steps)).max().unwrap_or(0)
}

/// The kernels compiled for the host (`tests/emu/`): `step(batch, par, blocks, threads)`
/// runs `bdem_step` for every (block, thread), `pairs` and `gather` likewise `bdem_pairs`
/// and `bdem_gather`, `maintain(batch, par, samples)` runs `bdem_maintain` for every
/// sample with one thread per block.
#[derive(Clone, Copy)]
pub struct HostKernels {
    /// `emu_step`.
    pub step: unsafe extern "C" fn(BatchPointers, u32, u32, u32),
    /// `emu_pairs`.
    pub pairs: unsafe extern "C" fn(BatchPointers, u32, u32, u32),
    /// `emu_gather`.
    pub gather: unsafe extern "C" fn(BatchPointers, u32, u32, u32),
    /// `emu_maintain`.
    pub maintain: unsafe extern "C" fn(BatchPointers, u32, u32),
}

/// Runs a planned batch with the CUDA kernels compiled as host C++ (the emulation that
/// lets the kernels' logic be tested on machines without a GPU, against the CPU engine):
/// the same arrays as on the device, in host memory, the same launch sequence (fused or
/// the pair pass, as `plan` resolved it).
///
/// # Safety
///
/// `k` must be the entry points of `tests/emu/emu.cpp` built from this crate's
/// `kernels/` (the struct layouts are the ones checked by `backend::batch`).
pub unsafe fn run_on_host(plan: &BatchPlan, k: HostKernels, max_steps: u64) -> Readback {
    let Some(hb) = &plan.batch else {
        return Readback::empty();
    };
    let n = hb.sample_of.len();
    let mut a = BatchArrays::new(&OnHost, hb, plan.pair_pass).expect("host memory");
    let bp = a.pointers(&OnHost, n, hb.m);
    let blocks = (n as u32).div_ceil(STEP_BLOCK);
    let limit = longest_run(hb).min(max_steps);
    let mut par = 0u32;
    for step in 0..limit {
        if plan.pair_pass {
            (k.pairs)(bp, par, blocks, STEP_BLOCK);
            (k.gather)(bp, par, blocks, STEP_BLOCK);
        } else {
            (k.step)(bp, par, blocks, STEP_BLOCK);
        }
        (k.maintain)(bp, par, hb.params.len() as u32);
        par ^= 1;
        // SAFETY (reads): the emulation runs on this thread; `a.st` is plain memory.
        if step % 64 == 63 && a.st.iter().all(|s| s.stop != STOP_RUNNING) {
            break;
        }
    }
    let [p0, v0, acc, force] = a.snap;
    Readback {
        state: a.st,
        snap: [p0, v0, acc, force],
        ref_pos: a.ref_pos,
        lists: [a.nb_count, a.nb_split, a.nb_j, a.bond_id],
        hist: a.state,
        records: a.records,
        events: a.events,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// BDEM_GPU_PAIR_PASS: unset, empty or 1 is the pair pass (the default), 0 the fused step; any
    /// other value is an error naming the variable, the value and the values allowed; an
    /// explicit `GpuOptions::pair_pass` wins over the environment.
    #[test]
    fn pair_pass_setting_is_parsed_strictly() {
        assert_eq!(parse_pair_pass(None), Ok(true));
        assert_eq!(parse_pair_pass(Some("")), Ok(true));
        assert_eq!(parse_pair_pass(Some("0")), Ok(false));
        assert_eq!(parse_pair_pass(Some(" 1 ")), Ok(true));
        let e = parse_pair_pass(Some("yes")).unwrap_err().to_string();
        assert!(e.contains("BDEM_GPU_PAIR_PASS") && e.contains("\"yes\"") && e.contains("0") && e.contains("1"), "{e}");
        assert_eq!(pair_pass(&GpuOptions { pair_pass: Some(true), ..GpuOptions::default() }), Ok(true));
        assert_eq!(pair_pass(&GpuOptions { pair_pass: Some(false), ..GpuOptions::default() }), Ok(false));
    }
}
