//! The compression phase of many samples at once on CUDA device 0.
//!
//! [`compress_batch`] takes compressions that have started on the host
//! ([`Compression::start`], after the CPU's preparation), runs each until its own stop
//! (eps_max, or the early stop after the peak) with the kernels `bdem_step` and
//! `bdem_maintain` (`kernels/step.cu`, `kernels/maintain.cu`), and hands back each
//! compression finished, as [`Compression::run`] would have left it: the same records, the
//! same breaks, the same final state, the same step count.
//!
//! # How the device runs a batch
//!
//! Each step is two launches: `bdem_step` (one thread per particle of the whole batch)
//! and `bdem_maintain` (one block per sample: record, early stop, rebuild when due). The
//! pair `(step, maintain)` is captured `graph_steps` times into one CUDA graph, which the
//! host launches again and again; between launches it reads only the samples' small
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

use super::batch::{
    self, BatchPointers, BreakEvent, DeviceRecord, HostBatch, SampleSetup, SampleState, CONTRIB, ERR_CELL_CAPACITY,
    ERR_EVENT_CAPACITY, ERR_NEIGHBOR_CAPACITY, ERR_RECORD_CAPACITY, ERR_UNSTABLE, STOP_EPS_MAX, STOP_ERROR,
    STOP_MAX_STEPS, STOP_RUNNING, STOP_SOFTENED,
};
use super::cuda;
use crate::deck::{Deck, StressSource};
use crate::law::{BreakMode, PairState};
use crate::math::{Real, Vec2};
use crate::protocol::uniaxial::{Compression, Observer, Record, RunError};
use cudarc::driver::{CudaSlice, CudaStream, DevicePtr, DeviceRepr, LaunchConfig, PushKernelArg, ValidAsZeroBits};
use std::sync::Arc;
use std::time::{Duration, Instant};

// SAFETY: plain #[repr(C)] structs of f64/u64/u32 fields laid out as in kernels/batch.cuh
// (sizes checked by backend::batch tests); any bit pattern is valid.
unsafe impl DeviceRepr for batch::SampleParams {}
// SAFETY: as above.
unsafe impl DeviceRepr for SampleState {}
// SAFETY: as above.
unsafe impl DeviceRepr for DeviceRecord {}
// SAFETY: as above.
unsafe impl DeviceRepr for BreakEvent {}
// SAFETY: as above (device addresses as u64).
unsafe impl DeviceRepr for BatchPointers {}
// SAFETY: #[repr(C)] pair of f64 (kernels' vec2).
unsafe impl DeviceRepr for Vec2 {}
// SAFETY: all-zero bits are valid values of these structs.
unsafe impl ValidAsZeroBits for SampleState {}
// SAFETY: as above.
unsafe impl ValidAsZeroBits for DeviceRecord {}
// SAFETY: as above.
unsafe impl ValidAsZeroBits for BreakEvent {}
// SAFETY: as above.
unsafe impl ValidAsZeroBits for Vec2 {}
// SAFETY: as above.
unsafe impl ValidAsZeroBits for PairState {}

/// Threads per block of `bdem_step`.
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
    /// Pause every sample at its last record step within this many steps (a multiple of
    /// its record interval, at least one interval), so that the compression handed back
    /// can go on from there exactly as if it had not stopped: on the device again or on
    /// the CPU, after a checkpoint (`study::runner::run_in_segments`). `None`: no pause.
    pub pause_after: Option<u64>,
    /// CUDA device ordinal (default 0); a study on several GPUs runs one batch per device
    /// at a time.
    pub device: usize,
}

impl Default for GpuOptions {
    fn default() -> Self {
        GpuOptions { graph_steps: 100, sync_every: 20, max_steps: None, pause_after: None, device: 0 }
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
    /// Device memory of the batch's arrays (bytes).
    pub device_bytes: usize,
    /// Steps launched (the longest sample's).
    pub steps_launched: u64,
    /// Particle-steps done by samples still running (stopped ones excluded).
    pub particle_steps: u64,
    /// Time from the first graph launch to the last sample's stop.
    pub run_time: Duration,
    /// Time to build, upload, compile and capture.
    pub setup_time: Duration,
    /// Time to download and assemble the results.
    pub finish_time: Duration,
}

/// What a device run gives back: one result per compression handed in, in order, and the
/// run's statistics.
pub struct BatchOutcome {
    /// Each compression finished (or paused at `max_steps`), or why it failed.
    pub results: Vec<Result<Compression, RunError>>,
    /// Statistics.
    pub stats: GpuRunStats,
}

fn derr(what: &'static str) -> impl Fn(cudarc::driver::DriverError) -> String {
    move |e| format!("{what}: {e}")
}

/// All device arrays of a batch (kept alive while the graph runs).
struct DeviceBatch {
    sp: CudaSlice<batch::SampleParams>,
    st: CudaSlice<SampleState>,
    sample_of: CudaSlice<u32>,
    flags: CudaSlice<u32>,
    radius: CudaSlice<Real>,
    mass: CudaSlice<Real>,
    inv_mass: CudaSlice<Real>,
    damping: CudaSlice<Real>,
    pos: [CudaSlice<Vec2>; 2],
    vel: [CudaSlice<Vec2>; 2],
    ref_pos: CudaSlice<Vec2>,
    nb_count: CudaSlice<u32>,
    nb_split: CudaSlice<u32>,
    nb_j: CudaSlice<u32>,
    nb_canon: CudaSlice<u32>,
    bond_id: CudaSlice<u32>,
    state: [CudaSlice<PairState>; 2],
    new_count: CudaSlice<u32>,
    new_split: CudaSlice<u32>,
    new_j: CudaSlice<u32>,
    new_bond: CudaSlice<u32>,
    new_state: CudaSlice<PairState>,
    cell_count: CudaSlice<u32>,
    cell_members: CudaSlice<u32>,
    snap_pos: CudaSlice<Vec2>,
    snap_vel: CudaSlice<Vec2>,
    snap_acc: CudaSlice<Vec2>,
    snap_force: CudaSlice<Vec2>,
    contrib: CudaSlice<Real>,
    records: CudaSlice<DeviceRecord>,
    events: CudaSlice<BreakEvent>,
}

impl DeviceBatch {
    fn upload(s: &Arc<CudaStream>, b: &HostBatch) -> Result<DeviceBatch, String> {
        let n = b.sample_of.len();
        let slots = b.nb_j.len();
        let one = |v: usize| v.max(1);
        Ok(DeviceBatch {
            sp: s.clone_htod(&b.params).map_err(derr("uploading parameters"))?,
            st: s.clone_htod(&b.state).map_err(derr("uploading states"))?,
            sample_of: s.clone_htod(&b.sample_of).map_err(derr("uploading"))?,
            flags: s.clone_htod(&b.flags).map_err(derr("uploading"))?,
            radius: s.clone_htod(&b.radius).map_err(derr("uploading"))?,
            mass: s.clone_htod(&b.mass).map_err(derr("uploading"))?,
            inv_mass: s.clone_htod(&b.inv_mass).map_err(derr("uploading"))?,
            damping: s.clone_htod(&b.damping).map_err(derr("uploading"))?,
            pos: [s.clone_htod(&b.pos).map_err(derr("uploading"))?, s.clone_htod(&b.pos).map_err(derr("uploading"))?],
            vel: [s.clone_htod(&b.vel).map_err(derr("uploading"))?, s.clone_htod(&b.vel).map_err(derr("uploading"))?],
            ref_pos: s.clone_htod(&b.ref_pos).map_err(derr("uploading"))?,
            nb_count: s.clone_htod(&b.nb_count).map_err(derr("uploading"))?,
            nb_split: s.clone_htod(&b.nb_split).map_err(derr("uploading"))?,
            nb_j: s.clone_htod(&b.nb_j).map_err(derr("uploading"))?,
            nb_canon: s.clone_htod(&b.nb_canon).map_err(derr("uploading"))?,
            bond_id: s.clone_htod(&b.bond_id).map_err(derr("uploading"))?,
            state: [
                s.clone_htod(&b.pair_state).map_err(derr("uploading"))?,
                s.clone_htod(&b.pair_state).map_err(derr("uploading"))?,
            ],
            new_count: s.alloc_zeros(n).map_err(derr("allocating"))?,
            new_split: s.alloc_zeros(n).map_err(derr("allocating"))?,
            new_j: s.alloc_zeros(slots).map_err(derr("allocating"))?,
            new_bond: s.alloc_zeros(slots).map_err(derr("allocating"))?,
            new_state: s.alloc_zeros(slots).map_err(derr("allocating"))?,
            cell_count: s.alloc_zeros(one(2 * b.cells)).map_err(derr("allocating cells"))?,
            cell_members: s.alloc_zeros(n).map_err(derr("allocating"))?,
            snap_pos: s.clone_htod(&b.pos).map_err(derr("uploading"))?,
            snap_vel: s.clone_htod(&b.vel).map_err(derr("uploading"))?,
            snap_acc: s.alloc_zeros(n).map_err(derr("allocating"))?,
            snap_force: s.alloc_zeros(n).map_err(derr("allocating"))?,
            contrib: s.alloc_zeros(n * CONTRIB).map_err(derr("allocating"))?,
            records: s.alloc_zeros(one(b.records)).map_err(derr("allocating records"))?,
            events: s.alloc_zeros(one(b.events)).map_err(derr("allocating events"))?,
        })
    }

    fn bytes(&self) -> usize {
        self.sp.num_bytes()
            + self.st.num_bytes()
            + self.sample_of.num_bytes()
            + self.flags.num_bytes()
            + 4 * self.radius.num_bytes()
            + 2 * self.pos[0].num_bytes()
            + 2 * self.vel[0].num_bytes()
            + self.ref_pos.num_bytes()
            + 4 * self.nb_count.num_bytes()
            + 5 * self.nb_j.num_bytes()
            + 3 * self.new_state.num_bytes()
            + self.cell_count.num_bytes()
            + self.cell_members.num_bytes()
            + 4 * self.snap_pos.num_bytes()
            + self.contrib.num_bytes()
            + self.records.num_bytes()
            + self.events.num_bytes()
    }

    fn pointers(&self, s: &CudaStream, n: usize, m: u32) -> BatchPointers {
        fn p<T>(x: &CudaSlice<T>, s: &CudaStream) -> u64 {
            let (ptr, _sync) = x.device_ptr(s);
            ptr
        }
        BatchPointers {
            sp: p(&self.sp, s),
            st: p(&self.st, s),
            sample_of: p(&self.sample_of, s),
            flags: p(&self.flags, s),
            radius: p(&self.radius, s),
            mass: p(&self.mass, s),
            inv_mass: p(&self.inv_mass, s),
            damping: p(&self.damping, s),
            pos: [p(&self.pos[0], s), p(&self.pos[1], s)],
            vel: [p(&self.vel[0], s), p(&self.vel[1], s)],
            ref_pos: p(&self.ref_pos, s),
            nb_count: p(&self.nb_count, s),
            nb_split: p(&self.nb_split, s),
            nb_j: p(&self.nb_j, s),
            nb_canon: p(&self.nb_canon, s),
            bond_id: p(&self.bond_id, s),
            state: [p(&self.state[0], s), p(&self.state[1], s)],
            new_count: p(&self.new_count, s),
            new_split: p(&self.new_split, s),
            new_j: p(&self.new_j, s),
            new_bond: p(&self.new_bond, s),
            new_state: p(&self.new_state, s),
            cell_count: p(&self.cell_count, s),
            cell_members: p(&self.cell_members, s),
            snap_pos: p(&self.snap_pos, s),
            snap_vel: p(&self.snap_vel, s),
            snap_acc: p(&self.snap_acc, s),
            snap_force: p(&self.snap_force, s),
            contrib: p(&self.contrib, s),
            records: p(&self.records, s),
            events: p(&self.events, s),
            n_particles: n as u32,
            m,
        }
    }
}

/// The setup of one compression for the device (deck values and watchdog limits).
fn setup_of(c: &Compression, deck: &Deck, opts: &GpuOptions) -> SampleSetup {
    let est = c.total_estimate(deck);
    SampleSetup {
        eps_max: deck.loading.eps_max,
        stop_fraction: deck.loading.stop_below_peak_fraction,
        stop_window: deck.loading.stop_window_strain,
        stress_wall: deck.measure.stress_source == StressSource::Wall,
        thickness: deck.sample.thickness(),
        limits: deck.watchdog().limits(),
        max_steps: opts
            .max_steps
            .unwrap_or(u64::MAX)
            .min(opts.pause_after.map_or(u64::MAX, |p| (p / c.interval.max(1)).max(1) * c.interval.max(1))),
        rec_capacity: (est / c.interval.max(1)) as usize + 16,
        y_top_pre: c.system.particles.pos[c.top].y,
    }
}

/// The host side of a batch run before the device takes over: every compression's
/// loop-top test and first half step done (the CPU's own code), the batch built.
pub struct BatchPlan {
    results: Vec<Option<Result<Compression, RunError>>>,
    running: Vec<(usize, Compression, u64, Real)>,
    /// The batch's arrays (None when no compression is left to run).
    pub batch: Option<HostBatch>,
}

/// What a run reads back from the device (or the host emulation) at its end.
pub struct Readback {
    /// Sample bookkeeping.
    pub state: Vec<SampleState>,
    /// Snapshot positions, velocities, accelerations, contact forces.
    pub snap: [Vec<Vec2>; 4],
    /// Positions at the last build.
    pub ref_pos: Vec<Vec2>,
    /// Neighbour counts, splits, lists, bond ids.
    pub lists: [Vec<u32>; 4],
    /// Both pair-history buffers.
    pub hist: [Vec<PairState>; 2],
    /// Records.
    pub records: Vec<DeviceRecord>,
    /// Break events.
    pub events: Vec<BreakEvent>,
}

/// Steps 1 of the device run on the host: for each compression the CPU loop's top (the
/// stop test, the strain of the break records) and the first half kick, drift and rebuild
/// ([`crate::system::System::begin_step`]); then the batch of those still going.
pub fn plan(comps: Vec<Compression>, decks: &[&Deck], opts: &GpuOptions) -> Result<BatchPlan, String> {
    assert_eq!(comps.len(), decks.len(), "one deck per compression");
    let mut results: Vec<Option<Result<Compression, RunError>>> = Vec::with_capacity(comps.len());
    let mut running: Vec<(usize, Compression, u64, Real)> = Vec::new();
    let mut setups = Vec::new();
    for (k, mut c) in comps.into_iter().enumerate() {
        let deck = decks[k];
        if c.done || c.should_stop(deck) {
            c.done = true;
            results.push(Some(Ok(c)));
            continue;
        }
        // The device counts steps from the batch's start and records every `interval` of
        // them: the CPU's record steps only if the run starts at one (a fresh compression,
        // or one paused at a record, as `pause_after` and the CPU's checkpoints do).
        if c.steps.compression % c.interval.max(1) != 0 {
            results.push(Some(Err(RunError::Gpu(format!(
                "a device run starts at a record step: compression step {} is not a multiple of the record \
                 interval {}",
                c.steps.compression, c.interval
            )))));
            continue;
        }
        let setup = setup_of(&c, deck, opts);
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
        let refs: Vec<&Compression> = running.iter().map(|r| &r.1).collect();
        Some(batch::build(&refs, &setups).map_err(|e| e.to_string())?)
    };
    Ok(BatchPlan { results, running, batch })
}

/// The last part of a run on the host: each sample's readback written into its
/// compression ([`Compression`] as `Compression::run` leaves it), one result per
/// compression handed to [`plan`], in order.
pub fn finish(plan: BatchPlan, rb: Readback, decks: &[&Deck]) -> Vec<Result<Compression, RunError>> {
    let BatchPlan { mut results, running, batch } = plan;
    if let Some(mut hb) = batch {
        hb.state = rb.state;
        let [pos, vel, acc, force] = rb.snap;
        hb.pos = pos;
        hb.vel = vel;
        hb.ref_pos = rb.ref_pos;
        let [count, split, nb_j, bond_id] = rb.lists;
        hb.nb_count = count;
        hb.nb_split = split;
        hb.nb_j = nb_j;
        hb.bond_id = bond_id;
        for (s, (k, c, step0, time0)) in running.into_iter().enumerate() {
            let r = assemble(&hb, s, c, step0, time0, &rb.hist, &acc, &force, &rb.records, &rb.events, decks[k]);
            results[k] = Some(r);
        }
    }
    results.into_iter().map(|r| r.expect("every sample has a result")).collect()
}

/// Runs the compression phase of every compression on the GPU; see the module docs.
///
/// `Err` (never a panic) when the device cannot be used at all (no driver, no NVRTC, a
/// kernel that does not compile, a failed launch); a problem of one sample (an
/// instability, a capacity exceeded) is that sample's `Err` in the outcome.
pub fn compress_batch(
    comps: Vec<Compression>,
    decks: &[&Deck],
    opts: &GpuOptions,
    obs: &mut dyn Observer,
) -> Result<BatchOutcome, String> {
    assert!(opts.graph_steps >= 2 && opts.graph_steps % 2 == 0, "graph_steps must be even and >= 2");
    let t_setup = Instant::now();
    let (ctx, info) = cuda::context_on(opts.device)?;
    let step_fn = cuda::load_function_on(opts.device, cuda::STEP_SOURCE, "bdem_step")?;
    let maint_fn = cuda::load_function_on(opts.device, cuda::MAINTAIN_SOURCE, "bdem_maintain")?;
    let plan = plan(comps, decks, opts)?;
    let mut stats = GpuRunStats { device: info.name.clone(), samples: plan.running.len(), ..Default::default() };
    let Some(hb) = &plan.batch else {
        let results = finish(plan, Readback::empty(), decks);
        return Ok(BatchOutcome { results, stats });
    };
    let n = hb.sample_of.len();
    let n_samples = hb.params.len();
    stats.particles = n;
    stats.slots = hb.m as usize;

    let stream = ctx.new_stream().map_err(derr("creating a stream"))?;
    let dev = DeviceBatch::upload(&stream, hb)?;
    stats.device_bytes = dev.bytes();
    let bp = dev.pointers(&stream, n, hb.m);
    stream.synchronize().map_err(derr("uploading the batch"))?;
    let step_cfg = LaunchConfig {
        grid_dim: ((n as u32).div_ceil(STEP_BLOCK), 1, 1),
        block_dim: (STEP_BLOCK, 1, 1),
        shared_mem_bytes: 0,
    };
    let maint_cfg =
        LaunchConfig { grid_dim: (n_samples as u32, 1, 1), block_dim: (MAINT_BLOCK, 1, 1), shared_mem_bytes: 0 };
    let launch_pair = |par: u32| -> Result<(), String> {
        let mut l = stream.launch_builder(&step_fn);
        l.arg(&bp).arg(&par);
        // SAFETY: bdem_step(const Batch, unsigned): `bp` holds the addresses of the live
        // arrays of `dev` with the sizes the kernels index (built by batch::build); the
        // arrays outlive every launch (dropped after the final synchronize).
        unsafe { l.launch(step_cfg) }.map_err(derr("launching bdem_step"))?;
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
    let graph = graph.ok_or("the captured step graph is empty")?;
    graph.upload().map_err(derr("uploading the step graph"))?;
    stream.synchronize().map_err(derr("preparing the step graph"))?;
    stats.setup_time = t_setup.elapsed();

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
            stream.clone_dtoh(&dev.snap_pos).map_err(rd("reading positions"))?,
            stream.clone_dtoh(&dev.snap_vel).map_err(rd("reading velocities"))?,
            stream.clone_dtoh(&dev.snap_acc).map_err(rd("reading accelerations"))?,
            stream.clone_dtoh(&dev.snap_force).map_err(rd("reading forces"))?,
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
    let results = finish(plan, rb, decks);
    stats.finish_time = t_fin.elapsed();
    Ok(BatchOutcome { results, stats })
}

/// The longest any sample of a batch may run (steps): its record reserve, or max_steps.
fn longest_run(hb: &HostBatch) -> u64 {
    hb.params.iter().map(|p| (p.rec_capacity as u64 * p.interval).min(p.max_steps)).max().unwrap_or(0)
}

impl Readback {
    fn empty() -> Readback {
        Readback {
            state: Vec::new(),
            snap: Default::default(),
            ref_pos: Vec::new(),
            lists: Default::default(),
            hist: Default::default(),
            records: Vec::new(),
            events: Vec::new(),
        }
    }
}

/// The kernels compiled for the host (`tests/emu/`): `step(batch, par, blocks, threads)`
/// runs `bdem_step` for every (block, thread), `maintain(batch, par, samples)` runs
/// `bdem_maintain` for every sample with one thread per block.
#[derive(Clone, Copy)]
pub struct HostKernels {
    /// `emu_step`.
    pub step: unsafe extern "C" fn(BatchPointers, u32, u32, u32),
    /// `emu_maintain`.
    pub maintain: unsafe extern "C" fn(BatchPointers, u32, u32),
}

/// Runs a planned batch with the CUDA kernels compiled as host C++ (the emulation that
/// lets the kernels' logic be tested on machines without a GPU, against the CPU engine):
/// the same arrays as on the device, in host memory, the same launch sequence.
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
    let slots = hb.nb_j.len();
    let mut a = HostArrays {
        sp: hb.params.clone(),
        st: hb.state.clone(),
        sample_of: hb.sample_of.clone(),
        flags: hb.flags.clone(),
        radius: hb.radius.clone(),
        mass: hb.mass.clone(),
        inv_mass: hb.inv_mass.clone(),
        damping: hb.damping.clone(),
        pos: [hb.pos.clone(), hb.pos.clone()],
        vel: [hb.vel.clone(), hb.vel.clone()],
        ref_pos: hb.ref_pos.clone(),
        nb_count: hb.nb_count.clone(),
        nb_split: hb.nb_split.clone(),
        nb_j: hb.nb_j.clone(),
        nb_canon: hb.nb_canon.clone(),
        bond_id: hb.bond_id.clone(),
        state: [hb.pair_state.clone(), hb.pair_state.clone()],
        new_count: vec![0; n],
        new_split: vec![0; n],
        new_j: vec![0; slots],
        new_bond: vec![0; slots],
        new_state: vec![PairState::default(); slots],
        cell_count: vec![0; (2 * hb.cells).max(1)],
        cell_members: vec![0; n],
        snap: [hb.pos.clone(), hb.vel.clone(), vec![Vec2::ZERO; n], vec![Vec2::ZERO; n]],
        contrib: vec![0.0; n * CONTRIB],
        records: vec![DeviceRecord::default(); hb.records.max(1)],
        events: vec![BreakEvent::default(); hb.events.max(1)],
    };
    let bp = a.pointers(hb.m);
    let blocks = (n as u32).div_ceil(STEP_BLOCK);
    let limit = longest_run(hb).min(max_steps);
    let mut par = 0u32;
    for step in 0..limit {
        (k.step)(bp, par, blocks, STEP_BLOCK);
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

/// Host memory for [`run_on_host`], field for field the device arrays.
struct HostArrays {
    sp: Vec<batch::SampleParams>,
    st: Vec<SampleState>,
    sample_of: Vec<u32>,
    flags: Vec<u32>,
    radius: Vec<Real>,
    mass: Vec<Real>,
    inv_mass: Vec<Real>,
    damping: Vec<Real>,
    pos: [Vec<Vec2>; 2],
    vel: [Vec<Vec2>; 2],
    ref_pos: Vec<Vec2>,
    nb_count: Vec<u32>,
    nb_split: Vec<u32>,
    nb_j: Vec<u32>,
    nb_canon: Vec<u32>,
    bond_id: Vec<u32>,
    state: [Vec<PairState>; 2],
    new_count: Vec<u32>,
    new_split: Vec<u32>,
    new_j: Vec<u32>,
    new_bond: Vec<u32>,
    new_state: Vec<PairState>,
    cell_count: Vec<u32>,
    cell_members: Vec<u32>,
    snap: [Vec<Vec2>; 4],
    contrib: Vec<Real>,
    records: Vec<DeviceRecord>,
    events: Vec<BreakEvent>,
}

impl HostArrays {
    fn pointers(&mut self, m: u32) -> BatchPointers {
        fn p<T>(v: &mut [T]) -> u64 {
            v.as_mut_ptr() as u64
        }
        BatchPointers {
            sp: p(&mut self.sp),
            st: p(&mut self.st),
            sample_of: p(&mut self.sample_of),
            flags: p(&mut self.flags),
            radius: p(&mut self.radius),
            mass: p(&mut self.mass),
            inv_mass: p(&mut self.inv_mass),
            damping: p(&mut self.damping),
            pos: [p(&mut self.pos[0]), p(&mut self.pos[1])],
            vel: [p(&mut self.vel[0]), p(&mut self.vel[1])],
            ref_pos: p(&mut self.ref_pos),
            nb_count: p(&mut self.nb_count),
            nb_split: p(&mut self.nb_split),
            nb_j: p(&mut self.nb_j),
            nb_canon: p(&mut self.nb_canon),
            bond_id: p(&mut self.bond_id),
            state: [p(&mut self.state[0]), p(&mut self.state[1])],
            new_count: p(&mut self.new_count),
            new_split: p(&mut self.new_split),
            new_j: p(&mut self.new_j),
            new_bond: p(&mut self.new_bond),
            new_state: p(&mut self.new_state),
            cell_count: p(&mut self.cell_count),
            cell_members: p(&mut self.cell_members),
            snap_pos: p(&mut self.snap[0]),
            snap_vel: p(&mut self.snap[1]),
            snap_acc: p(&mut self.snap[2]),
            snap_force: p(&mut self.snap[3]),
            contrib: p(&mut self.contrib),
            records: p(&mut self.records),
            events: p(&mut self.events),
            n_particles: self.sample_of.len() as u32,
            m,
        }
    }
}

/// Writes sample `s` of a finished device run back into its compression.
#[allow(clippy::too_many_arguments)]
fn assemble(
    hb: &HostBatch,
    s: usize,
    mut c: Compression,
    step0: u64,
    time0: Real,
    hist: &[Vec<PairState>; 2],
    acc: &[Vec2],
    force: &[Vec2],
    records: &[DeviceRecord],
    events: &[BreakEvent],
    deck: &Deck,
) -> Result<Compression, RunError> {
    let sp = &hb.params[s];
    let st = &hb.state[s];
    let (p0, p1) = (sp.p0 as usize, sp.p1 as usize);
    let tau = c.system.params.dt;
    // Times of steps by the CPU's own accumulation (time += tau each step), so that the
    // times of the records and breaks are the CPU's bit for bit.
    let time_at = {
        let mut marks: Vec<u64> =
            records[sp.rec_offset as usize..][..st.n_records as usize].iter().map(|r| r.step).collect();
        let evs = &events[sp.ev_offset as usize..][..(st.n_events.min(sp.ev_capacity)) as usize];
        marks.extend(evs.iter().map(|e| e.step));
        marks.push(st.step);
        marks.sort_unstable();
        marks.dedup();
        let mut out = std::collections::HashMap::with_capacity(marks.len());
        // begin_step already advanced the host's clock by the first step.
        let mut t = time0;
        let mut k = 0u64;
        for &m in &marks {
            while k < m {
                t += tau;
                k += 1;
            }
            out.insert(m, t);
        }
        out
    };
    // The system at the stop.
    {
        let sys = &mut c.system;
        let p = &mut sys.particles;
        p.pos.copy_from_slice(&hb.pos[p0..p1]);
        p.vel.copy_from_slice(&hb.vel[p0..p1]);
        p.acc.copy_from_slice(&acc[p0..p1]);
        p.contact_force.copy_from_slice(&force[p0..p1]);
        let pairs = batch::pairs_of(hb, s, &hist[st.final_par as usize & 1]);
        let n = p.len();
        sys.neighbors.set_pairs(pairs, n);
        sys.neighbors.ref_pos.copy_from_slice(&hb.ref_pos[p0..p1]);
        sys.neighbors.builds += st.builds as u64;
        sys.neighbors.lost_bonds += st.lost_bonds as u64;
        sys.step = step0 + st.step;
        sys.time = time_at[&st.step];
        sys.recompute_pair_forces();
        // Breaks in the CPU's order: by step, then by pair.
        let mut evs: Vec<BreakEvent> =
            events[sp.ev_offset as usize..][..(st.n_events.min(sp.ev_capacity)) as usize].to_vec();
        evs.sort_by_key(|e| (e.step, e.i, e.j));
        for e in &evs {
            let mode = if e.mode == 1 { BreakMode::Tension } else { BreakMode::Shear };
            sys.bonds.record_break(e.bond, mode, step0 + e.step, time_at[&e.step], e.mid, e.strain);
        }
        sys.current_strain = evs.last().map(|e| e.strain).unwrap_or(sys.current_strain);
    }
    let n_bonds = c.system.bonds.bonds.len();
    for r in &records[sp.rec_offset as usize..][..st.n_records as usize] {
        let broken = (r.broken_tension + r.broken_shear) as usize;
        c.records.push(Record {
            eps_yy: r.eps_yy,
            sigma_yy_contacts_pa: r.sigma_yy,
            sigma_yy_wall_pa: r.sigma_wall,
            sigma_xx_contacts_pa: r.sigma_xx,
            sigma_xy_contacts_pa: r.sigma_xy,
            bonds_intact: n_bonds - broken,
            broken_tension: r.broken_tension as usize,
            broken_shear: r.broken_shear as usize,
            kinetic_energy_j: r.kinetic_energy,
            step: step0 + r.step,
            time_s: time_at[&r.step],
        });
    }
    c.steps.compression += st.step;
    c.peak = st.peak;
    c.below_since = if st.has_below != 0 { Some(st.below_since) } else { None };
    c.done = st.stop == STOP_EPS_MAX || st.stop == STOP_SOFTENED;
    match st.stop {
        STOP_EPS_MAX | STOP_SOFTENED | STOP_MAX_STEPS => Ok(c),
        STOP_ERROR if st.error == ERR_UNSTABLE => {
            // The device checks at every record (the CPU every `watchdog.check_every`
            // steps): the failing record is the last one stored. The symptom is named by
            // the CPU's watchdog on the state at that record.
            let mut dog = deck.watchdog();
            dog.mark_checked();
            let what = match dog.check(&c.system) {
                Err(what) => what,
                Ok(()) => crate::watchdog::Instability {
                    symptom: crate::watchdog::Symptom::Runaway {
                        rms_speed: records[sp.rec_offset as usize..][..st.n_records as usize]
                            .last()
                            .map_or(0.0, |r| r.rms_speed),
                        growth: 1.0,
                    },
                    step: c.system.step,
                    cause: "a record exceeded the watchdog's overlap or rms-speed threshold on the GPU".to_string(),
                    validity_limit: false,
                },
            };
            // The last good state: the curve up to the record before the failing one
            // (the particles and bonds stay those of the failing record).
            c.records.pop();
            c.done = false;
            Err(RunError::Unstable { what, last_good: Some(Box::new(c)) })
        }
        STOP_ERROR => Err(RunError::Gpu(match st.error {
            ERR_NEIGHBOR_CAPACITY => format!(
                "a particle has {} neighbours, more than the {} slots reserved per particle",
                st.error_detail, hb.m
            ),
            ERR_CELL_CAPACITY => format!(
                "the sample spread over more than the {} cells reserved (particles far outside the box)",
                sp.cell_capacity
            ),
            ERR_RECORD_CAPACITY => format!("more than the {} records reserved", sp.rec_capacity),
            ERR_EVENT_CAPACITY => "more break events than bonds".to_string(),
            e => format!("device error code {e}"),
        })),
        _ => Err(RunError::Gpu(format!(
            "the sample was still running after {} steps (the launch budget of the batch)",
            st.step
        ))),
    }
}
