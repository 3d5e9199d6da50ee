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

use super::batch::{
    self, BatchPointers, BreakEvent, DeviceRecord, HostBatch, PairGeom, SampleSetup, SampleState, CONTRIB,
    ERR_CELL_CAPACITY, ERR_EVENT_CAPACITY, ERR_NEIGHBOR_CAPACITY, ERR_RECORD_CAPACITY, ERR_UNSTABLE, STOP_EPS_MAX,
    STOP_ERROR, STOP_MAX_STEPS, STOP_RUNNING, STOP_SOFTENED,
};
use super::cuda;
use super::error::CudaError;
use crate::deck::StressSource;
use crate::law::{BreakMode, PairState};
use crate::math::{Real, Vec2};
pub use crate::protocol::engine::SetupSplit;
use crate::protocol::uniaxial::{Compression, Observer, Record, RunError};
use cudarc::driver::{
    CudaSlice, CudaStream, DevicePtr, DeviceRepr, DriverError, LaunchConfig, PushKernelArg, ValidAsZeroBits,
};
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
// SAFETY: #[repr(C)] Vec2 and f64 (kernels/batch.cuh PairGeom, size checked).
unsafe impl DeviceRepr for PairGeom {}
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
// SAFETY: as above.
unsafe impl ValidAsZeroBits for PairGeom {}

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
    /// its record interval, at least one interval; `protocol::engine::Until::Steps`), so
    /// that the compression handed back can go on from there exactly as if it had not
    /// stopped: on the device again or on the CPU, after a checkpoint (`study::device_queue`,
    /// `run::drive`). `None`: no pause.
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
    pub results: Vec<Result<Compression, RunError>>,
    /// Statistics.
    pub stats: GpuRunStats,
}

fn derr(call: &'static str) -> impl Fn(DriverError) -> CudaError {
    move |e| CudaError::driver(call, e)
}

/// Where a batch's arrays live: on a device ([`OnDevice`], `CudaSlice`) or in host memory
/// ([`OnHost`], `Vec`, for the emulation of `run_on_host`). [`BatchArrays`] is written
/// once over either, so that the arrays, their sizes and the kernels' pointer block are
/// the same in the device run and in the emulation that tests it.
trait ArrayKind {
    /// An array of `T`.
    type Arr<T>;
    /// An array holding a copy of `v`.
    fn copy<T: DeviceRepr + Clone>(&self, v: &[T]) -> Result<Self::Arr<T>, CudaError>;
    /// An array of `n` zeros (`T::default()`, all zero bits for every type here).
    fn zeros<T: DeviceRepr + ValidAsZeroBits + Default + Clone>(&self, n: usize) -> Result<Self::Arr<T>, CudaError>;
    /// The address the kernels use.
    fn ptr<T>(&self, a: &mut Self::Arr<T>) -> u64;
    /// Size in bytes.
    fn bytes<T>(a: &Self::Arr<T>) -> usize;
}

/// Arrays on a device, allocated and filled through a stream.
struct OnDevice<'s>(&'s Arc<CudaStream>);

impl ArrayKind for OnDevice<'_> {
    type Arr<T> = CudaSlice<T>;
    fn copy<T: DeviceRepr + Clone>(&self, v: &[T]) -> Result<CudaSlice<T>, CudaError> {
        self.0.clone_htod(v).map_err(derr("uploading the batch"))
    }
    fn zeros<T: DeviceRepr + ValidAsZeroBits + Default + Clone>(&self, n: usize) -> Result<CudaSlice<T>, CudaError> {
        self.0.alloc_zeros(n).map_err(derr("allocating the batch"))
    }
    fn ptr<T>(&self, a: &mut CudaSlice<T>) -> u64 {
        let (ptr, _sync) = a.device_ptr(self.0);
        ptr
    }
    fn bytes<T>(a: &CudaSlice<T>) -> usize {
        a.num_bytes()
    }
}

/// Arrays in host memory (the emulation).
struct OnHost;

impl ArrayKind for OnHost {
    type Arr<T> = Vec<T>;
    fn copy<T: DeviceRepr + Clone>(&self, v: &[T]) -> Result<Vec<T>, CudaError> {
        Ok(v.to_vec())
    }
    fn zeros<T: DeviceRepr + ValidAsZeroBits + Default + Clone>(&self, n: usize) -> Result<Vec<T>, CudaError> {
        Ok(vec![T::default(); n])
    }
    fn ptr<T>(&self, a: &mut Vec<T>) -> u64 {
        a.as_mut_ptr() as u64
    }
    fn bytes<T>(a: &Vec<T>) -> usize {
        std::mem::size_of_val(a.as_slice())
    }
}

/// Every array of a batch, field for field the `Batch` of kernels/batch.cuh (kept alive
/// while the kernels run).
struct BatchArrays<K: ArrayKind> {
    sp: K::Arr<batch::SampleParams>,
    st: K::Arr<SampleState>,
    sample_of: K::Arr<u32>,
    flags: K::Arr<u32>,
    radius: K::Arr<Real>,
    mass: K::Arr<Real>,
    inv_mass: K::Arr<Real>,
    damping: K::Arr<Real>,
    pos: [K::Arr<Vec2>; 2],
    vel: [K::Arr<Vec2>; 2],
    ref_pos: K::Arr<Vec2>,
    nb_count: K::Arr<u32>,
    nb_split: K::Arr<u32>,
    nb_j: K::Arr<u32>,
    nb_twin: K::Arr<u32>,
    bond_id: K::Arr<u32>,
    state: [K::Arr<PairState>; 2],
    new_count: K::Arr<u32>,
    new_split: K::Arr<u32>,
    new_j: K::Arr<u32>,
    new_bond: K::Arr<u32>,
    new_state: K::Arr<PairState>,
    cell_count: K::Arr<u32>,
    cell_members: K::Arr<u32>,
    /// Positions, velocities, accelerations, contact forces at the last record or stop.
    snap: [K::Arr<Vec2>; 4],
    contrib: K::Arr<Real>,
    records: K::Arr<DeviceRecord>,
    events: K::Arr<BreakEvent>,
    /// The pair pass's per-slot forces and record geometry (one element each when fused).
    pair_force: K::Arr<Vec2>,
    pair_geom: K::Arr<PairGeom>,
}

impl<K: ArrayKind> BatchArrays<K> {
    /// The arrays of host batch `b`: its contents, both buffers of the double-buffered
    /// ones from the same values, the rebuild's scratch, the record and event reserves,
    /// and with `pair_pass` the per-slot forces and geometry of the pair pass.
    fn new(k: &K, b: &HostBatch, pair_pass: bool) -> Result<Self, CudaError> {
        let n = b.sample_of.len();
        let slots = b.nb_j.len();
        let one = |v: usize| v.max(1);
        Ok(BatchArrays {
            sp: k.copy(&b.params)?,
            st: k.copy(&b.state)?,
            sample_of: k.copy(&b.sample_of)?,
            flags: k.copy(&b.flags)?,
            radius: k.copy(&b.radius)?,
            mass: k.copy(&b.mass)?,
            inv_mass: k.copy(&b.inv_mass)?,
            damping: k.copy(&b.damping)?,
            pos: [k.copy(&b.pos)?, k.copy(&b.pos)?],
            vel: [k.copy(&b.vel)?, k.copy(&b.vel)?],
            ref_pos: k.copy(&b.ref_pos)?,
            nb_count: k.copy(&b.nb_count)?,
            nb_split: k.copy(&b.nb_split)?,
            nb_j: k.copy(&b.nb_j)?,
            nb_twin: k.copy(&b.nb_twin)?,
            bond_id: k.copy(&b.bond_id)?,
            state: [k.copy(&b.pair_state)?, k.copy(&b.pair_state)?],
            new_count: k.zeros(n)?,
            new_split: k.zeros(n)?,
            new_j: k.zeros(slots)?,
            new_bond: k.zeros(slots)?,
            new_state: k.zeros(slots)?,
            cell_count: k.zeros(one(2 * b.cells))?,
            cell_members: k.zeros(n)?,
            snap: [k.copy(&b.pos)?, k.copy(&b.vel)?, k.zeros(n)?, k.zeros(n)?],
            contrib: k.zeros(n * CONTRIB)?,
            records: k.zeros(one(b.records))?,
            events: k.zeros(one(b.events))?,
            pair_force: k.zeros(if pair_pass { slots } else { 1 })?,
            pair_geom: k.zeros(if pair_pass { slots } else { 1 })?,
        })
    }

    /// Bytes of all the arrays.
    fn bytes(&self) -> usize {
        let pairs = |a: &[K::Arr<Vec2>]| a.iter().map(K::bytes).sum::<usize>();
        K::bytes(&self.sp)
            + K::bytes(&self.st)
            + K::bytes(&self.sample_of)
            + K::bytes(&self.flags)
            + K::bytes(&self.radius)
            + K::bytes(&self.mass)
            + K::bytes(&self.inv_mass)
            + K::bytes(&self.damping)
            + pairs(&self.pos)
            + pairs(&self.vel)
            + K::bytes(&self.ref_pos)
            + K::bytes(&self.nb_count)
            + K::bytes(&self.nb_split)
            + K::bytes(&self.nb_j)
            + K::bytes(&self.nb_twin)
            + K::bytes(&self.bond_id)
            + self.state.iter().map(K::bytes).sum::<usize>()
            + K::bytes(&self.new_count)
            + K::bytes(&self.new_split)
            + K::bytes(&self.new_j)
            + K::bytes(&self.new_bond)
            + K::bytes(&self.new_state)
            + K::bytes(&self.cell_count)
            + K::bytes(&self.cell_members)
            + pairs(&self.snap)
            + K::bytes(&self.contrib)
            + K::bytes(&self.records)
            + K::bytes(&self.events)
            + K::bytes(&self.pair_force)
            + K::bytes(&self.pair_geom)
    }

    /// The kernels' pointer block (`Batch`).
    fn pointers(&mut self, k: &K, n: usize, m: u32) -> BatchPointers {
        let [snap_pos, snap_vel, snap_acc, snap_force] = &mut self.snap;
        BatchPointers {
            sp: k.ptr(&mut self.sp),
            st: k.ptr(&mut self.st),
            sample_of: k.ptr(&mut self.sample_of),
            flags: k.ptr(&mut self.flags),
            radius: k.ptr(&mut self.radius),
            mass: k.ptr(&mut self.mass),
            inv_mass: k.ptr(&mut self.inv_mass),
            damping: k.ptr(&mut self.damping),
            pos: {
                let [a, b] = &mut self.pos;
                [k.ptr(a), k.ptr(b)]
            },
            vel: {
                let [a, b] = &mut self.vel;
                [k.ptr(a), k.ptr(b)]
            },
            ref_pos: k.ptr(&mut self.ref_pos),
            nb_count: k.ptr(&mut self.nb_count),
            nb_split: k.ptr(&mut self.nb_split),
            nb_j: k.ptr(&mut self.nb_j),
            nb_twin: k.ptr(&mut self.nb_twin),
            bond_id: k.ptr(&mut self.bond_id),
            state: {
                let [a, b] = &mut self.state;
                [k.ptr(a), k.ptr(b)]
            },
            new_count: k.ptr(&mut self.new_count),
            new_split: k.ptr(&mut self.new_split),
            new_j: k.ptr(&mut self.new_j),
            new_bond: k.ptr(&mut self.new_bond),
            new_state: k.ptr(&mut self.new_state),
            cell_count: k.ptr(&mut self.cell_count),
            cell_members: k.ptr(&mut self.cell_members),
            snap_pos: k.ptr(snap_pos),
            snap_vel: k.ptr(snap_vel),
            snap_acc: k.ptr(snap_acc),
            snap_force: k.ptr(snap_force),
            contrib: k.ptr(&mut self.contrib),
            records: k.ptr(&mut self.records),
            events: k.ptr(&mut self.events),
            pair_force: k.ptr(&mut self.pair_force),
            pair_geom: k.ptr(&mut self.pair_geom),
            n_particles: n as u32,
            m,
        }
    }
}

/// The setup of one compression for the device (its loading plan and watchdog limits).
fn setup_of(c: &Compression, opts: &GpuOptions) -> SampleSetup {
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

/// The host side of a batch run before the device takes over: every compression's
/// loop-top test and first half step done (the CPU's own code), the batch built.
pub struct BatchPlan {
    results: Vec<Option<Result<Compression, RunError>>>,
    running: Vec<(usize, Compression, u64, Real)>,
    /// The batch's arrays (None when no compression is left to run).
    pub batch: Option<HostBatch>,
    /// Each step runs as the pair pass ([`GpuOptions::pair_pass`], resolved).
    pub pair_pass: bool,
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
///
/// Whether the kernels can run a compression's deck is decided where the backend is
/// chosen ([`super::Selected::for_deck`], [`super::cuda_supports`]), not here: this code reads only
/// each compression's [`crate::protocol::uniaxial::LoadingPlan`].
pub fn plan(comps: Vec<Compression>, opts: &GpuOptions) -> Result<BatchPlan, CudaError> {
    let pair_pass = pair_pass(opts)?;
    let mut results: Vec<Option<Result<Compression, RunError>>> = Vec::with_capacity(comps.len());
    let mut running: Vec<(usize, Compression, u64, Real)> = Vec::new();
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
            results.push(Some(Err(RunError::Gpu(CudaError::NotAtRecordStep {
                step: c.steps.compression,
                interval: c.interval,
            }))));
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
        let refs: Vec<&Compression> = running.iter().map(|r| &r.1).collect();
        Some(batch::build(&refs, &setups)?)
    };
    Ok(BatchPlan { results, running, batch, pair_pass })
}

/// The last part of a run on the host: each sample's readback written into its
/// compression ([`Compression`] as `Compression::run` leaves it), one result per
/// compression handed to [`plan`], in order.
pub fn finish(plan: BatchPlan, rb: Readback) -> Vec<Result<Compression, RunError>> {
    let BatchPlan { mut results, running, batch, .. } = plan;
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
            let r = assemble(&hb, s, c, step0, time0, &rb.hist, &acc, &force, &rb.records, &rb.events);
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
    // The device step (relative) of the last good record of a sample the watchdog
    // stopped: the record before the failing one (0: the start).
    let unstable_cut = (st.stop == STOP_ERROR && st.error == ERR_UNSTABLE).then(|| {
        let recs = &records[sp.rec_offset as usize..][..st.n_records as usize];
        recs.len().checked_sub(2).map_or(0, |k| recs[k].step)
    });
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
        // Breaks in the CPU's order: by step, then by pair. A sample stopped by the
        // watchdog keeps the curve up to the record before the failing one (below), and
        // so the breaks up to that record: the CPU's last good state has those.
        let mut evs: Vec<BreakEvent> =
            events[sp.ev_offset as usize..][..(st.n_events.min(sp.ev_capacity)) as usize].to_vec();
        if let Some(cut) = unstable_cut {
            evs.retain(|e| e.step <= cut);
        }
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
            sigma_yy_bottom_wall_pa: r.sigma_bottom,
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
            let mut dog = c.plan.watchdog.clone();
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
            // The last good state: the curve, the breaks and the step count up to the
            // record before the failing one, as the CPU's last good state has them (the
            // particles, pairs, system.step and system.time stay those of the failing
            // record: the device keeps no earlier snapshot; so it is never checkpointed,
            // RunError::Unstable).
            c.records.pop();
            let cut = unstable_cut.unwrap_or(0);
            c.steps.compression -= st.step - cut;
            c.done = false;
            Err(RunError::Unstable { what, last_good: Some(Box::new(c)) })
        }
        STOP_ERROR => Err(RunError::Gpu(match st.error {
            ERR_NEIGHBOR_CAPACITY => CudaError::NeighbourCapacity { neighbours: st.error_detail, slots: hb.m },
            ERR_CELL_CAPACITY => CudaError::CellCapacity { cells: sp.cell_capacity },
            ERR_RECORD_CAPACITY => CudaError::RecordCapacity { records: sp.rec_capacity },
            ERR_EVENT_CAPACITY => CudaError::EventCapacity,
            e => CudaError::DeviceCode(e),
        })),
        _ => Err(RunError::Gpu(CudaError::LaunchBudget { steps: st.step })),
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
