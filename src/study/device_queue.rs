//! The study's GPU scheduler: runs go through a device as a stream, not as fixed batches.
//!
//! One thread prepares the runs on the CPU cores (deposition, settling, bonding,
//! relaxation, seating: [`super::job::start_or_resume`]), [`DEFAULT_GPU_CHUNK`] at a
//! time in job order, while the devices run. Each device has one worker that runs its
//! compressions in **segments** of about [`super::job::checkpoint_every`] of device time
//! (the first [`FIRST_SEGMENT_STEPS`] steps, each next one sized by [`segment_steps`] from
//! the time per sample-step of the one before and the samples it will hold; while the
//! device is not yet full and chunks are still coming, a segment lasts about one chunk's
//! preparation, so that the device fills as fast as the CPU prepares). Between two
//! segments the worker
//!
//! 1. hands every run that ended to `on_done` at once (its wall time: its chunk's
//!    preparation plus the time from its first segment to its last),
//! 2. writes a checkpoint for every run still going (a killed study goes on from there),
//! 3. takes prepared chunks from the queue while it holds fewer than `capacity`
//!    compressions ([`DEFAULT_GPU_CAPACITY`], `BDEM_GPU_BATCH`), so the device stays full
//!    as samples end: a run that ends early is replaced at the next segment, and no batch
//!    waits for its longest sample with the rest of the device idle.
//!
//! A worker with nothing to run waits for the next chunk; with several devices the chunks
//! go to whichever worker asks first, and a chunk is at most jobs / devices (rounded up)
//! so that each device gets work. A run's result does not depend on which compressions
//! share its segments, nor on where the segments fall (a sample in a batch runs as alone,
//! tests/gpu_step_parity.rs; pausing at a record and going on is exact,
//! tests/gpu_emulation.rs), so the result files are those of the CPU and of any other
//! capacity, chunk or device count.

use super::job::{write_checkpoint, BatchTiming, Job, OnBatch, OnDone};
use crate::backend::error::CudaError;
use crate::protocol::loading::engine::{LoadingEngine, Until};
use crate::protocol::EngineFailure;
use crate::protocol::{LoadingPhase, Quiet, RunError};
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Condvar, Mutex};
use std::time::{Duration, Instant};

/// Compressions a device holds at once in a study (`BDEM_GPU_BATCH` overrides; a soft
/// bound: a chunk is taken while fewer are held, so up to capacity + chunk - 1): 400
/// samples of the paper's 4000 particles run 12 % faster per particle-step than 100 on an
/// H200 (docs/performance.md) and take about 6 GB of device memory.
pub const DEFAULT_GPU_CAPACITY: usize = 400;

/// Runs prepared together on the CPU cores and handed to a device as one chunk: small
/// enough that the first segment starts soon (50 paper samples take about 15 s on 16
/// cores) and that a device tops up finely.
pub const DEFAULT_GPU_CHUNK: usize = 50;

/// Steps of a worker's first segment, before any rate is known: about 2 s for 50 paper
/// samples on an H100.
pub const FIRST_SEGMENT_STEPS: u64 = 20_000;

/// Steps of the next segment so that it lasts about `target` on the device:
/// `target / (per_sample_step * samples)`, with `per_sample_step` the device time of one
/// step of one sample measured on the segment before (seconds), clamped to 1,000 ..
/// 100,000,000 steps. The time of a step grows less than in proportion to the samples (a
/// fuller device runs faster per sample), so a segment that gained samples lasts at most
/// `target`, one that lost samples a little longer. Zero `target`: one step (the caller
/// pauses at the next record).
pub fn segment_steps(target: Duration, per_sample_step: f64, samples: usize) -> u64 {
    if target.is_zero() {
        return 1;
    }
    let per_step = per_sample_step * samples.max(1) as f64;
    if !(per_step.is_finite() && per_step > 0.0) {
        return FIRST_SEGMENT_STEPS;
    }
    ((target.as_secs_f64() / per_step) as u64).clamp(1_000, 100_000_000)
}

/// How a worker's device is kept busy: compressions held at once, runs per prepared
/// chunk, target device time of a segment (zero: one record interval per segment).
#[derive(Clone, Copy, Debug)]
pub struct QueueShape {
    /// Compressions a worker holds at once (soft bound, see [`DEFAULT_GPU_CAPACITY`]).
    pub capacity: usize,
    /// Runs prepared and handed over together.
    pub chunk: usize,
    /// Target device time of one segment.
    pub every: Duration,
}

/// A prepared chunk: its jobs, their compressions (fresh or from a checkpoint, with the
/// step it resumed from), and how long the preparation took.
struct Chunk<'j> {
    jobs: Vec<&'j Job>,
    comps: Vec<(LoadingPhase, Option<u64>)>,
    prep: Duration,
}

/// The queue between the preparing thread and the workers: chunks in job order, bounded so
/// that preparation stays at most about one device's capacity ahead.
struct Queue<'j> {
    state: Mutex<(VecDeque<Chunk<'j>>, bool)>,
    changed: Condvar,
    bound: usize,
}

impl<'j> Queue<'j> {
    fn push(&self, c: Chunk<'j>) {
        let mut g = self.state.lock().unwrap_or_else(|e| e.into_inner());
        while g.0.len() >= self.bound && !g.1 {
            g = self.changed.wait(g).unwrap_or_else(|e| e.into_inner());
        }
        g.0.push_back(c);
        self.changed.notify_all();
    }

    fn close(&self) {
        self.state.lock().unwrap_or_else(|e| e.into_inner()).1 = true;
        self.changed.notify_all();
    }

    /// Whether more chunks may come: one is queued, or the preparing thread goes on.
    fn more_coming(&self) -> bool {
        let g = self.state.lock().unwrap_or_else(|e| e.into_inner());
        !g.0.is_empty() || !g.1
    }

    /// The next chunk; with `wait`, blocks until there is one or the queue is closed.
    fn pop(&self, wait: bool) -> Option<Chunk<'j>> {
        let mut g = self.state.lock().unwrap_or_else(|e| e.into_inner());
        loop {
            if let Some(c) = g.0.pop_front() {
                self.changed.notify_all();
                return Some(c);
            }
            if !wait || g.1 {
                return None;
            }
            g = self.changed.wait(g).unwrap_or_else(|e| e.into_inner());
        }
    }
}

/// A compression a worker holds: its job, where it resumed from, when its chunk's
/// preparation ended and how long it took.
struct Held<'j> {
    job: &'j Job,
    comp: LoadingPhase,
    resumed: Option<u64>,
    since: Instant,
    prep: Duration,
}

/// Runs `jobs` through one worker per engine of `engines` (one per device; each segment
/// an [`LoadingEngine::advance`] of the compressions it holds, paused at their first
/// record `segment` steps on; the engine's name labels the results and the timings) as
/// described in the module docs; the job
/// with `frames` (the Fig. 2 run) runs on the CPU beside them (on cores / 4 threads, 1 to
/// 4: [`super::job::run_job_cpu`]). `on_batch` gets each segment's timing (its
/// compressions, their material particle-steps, the preparation of the chunks it took
/// up, the device's setup, run and finish, the checkpoints' writing).
pub fn run_jobs_queued(
    jobs: &[Job],
    engines: &[&dyn LoadingEngine],
    shape: QueueShape,
    on_done: &OnDone,
    on_batch: &OnBatch,
    stop: &AtomicBool,
) {
    use rayon::prelude::*;
    let (framed, plain): (Vec<&Job>, Vec<&Job>) = jobs.iter().partition(|j| j.frames.is_some());
    let capacity = shape.capacity.max(1);
    let chunk = shape.chunk.max(1).min(capacity).min(plain.len().div_ceil(engines.len().max(1)).max(1));
    let queue =
        Queue { state: Mutex::new((VecDeque::new(), false)), changed: Condvar::new(), bound: capacity.div_ceil(chunk) };
    std::thread::scope(|s| {
        s.spawn(|| {
            // The frames need host stops, so this run stays on the CPU; a few threads keep
            // it from outlasting the device (its result is the same whatever the count).
            let threads = std::thread::available_parallelism().map(|n| n.get() / 4).unwrap_or(1).clamp(1, 4);
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("a rayon pool");
            for job in &framed {
                let t0 = Instant::now();
                let r = pool.install(|| super::job::run_job_cpu(job));
                on_done(job, r, t0.elapsed());
            }
        });
        let (plain, queue) = (&plain, &queue);
        s.spawn(move || {
            for part in plain.chunks(chunk) {
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                let t0 = Instant::now();
                let started: Vec<_> = part.par_iter().map(|job| super::job::start_or_resume(job)).collect();
                let mut c = Chunk { jobs: Vec::new(), comps: Vec::new(), prep: Duration::ZERO };
                for (job, r) in part.iter().zip(started) {
                    match r {
                        Ok(x) => {
                            c.jobs.push(*job);
                            c.comps.push(x);
                        }
                        Err(e) => on_done(job, Err(e), t0.elapsed()),
                    }
                }
                c.prep = t0.elapsed();
                queue.push(c);
            }
            queue.close();
        });
        for &engine in engines {
            s.spawn(move || work(engine, capacity, shape.every, queue, on_done, on_batch, stop));
        }
    });
}

/// One device's worker: segments until the queue is closed and nothing is held.
fn work<'j>(
    engine: &dyn LoadingEngine,
    capacity: usize,
    every: Duration,
    queue: &Queue<'j>,
    on_done: &OnDone,
    on_batch: &OnBatch,
    stop: &AtomicBool,
) {
    let label = engine.name();
    let mut held: Vec<Held<'j>> = Vec::new();
    // Device seconds per step of one sample, from the last segment (None before the first).
    let mut per_sample_step: Option<f64> = None;
    // How long the last chunk took to prepare: the time until the next one is likely ready.
    let mut last_prep = every;
    loop {
        // Stopped: the runs held were checkpointed after the last segment; closing the
        // queue wakes the preparing thread if it waits to hand over a chunk.
        if stop.load(Ordering::Relaxed) {
            queue.close();
            return;
        }
        // Top up: wait only when nothing is held.
        let mut prep = Duration::ZERO;
        while held.len() < capacity {
            let Some(c) = queue.pop(held.is_empty()) else { break };
            prep += c.prep;
            last_prep = c.prep;
            let since = Instant::now();
            for (job, (comp, resumed)) in c.jobs.into_iter().zip(c.comps) {
                held.push(Held { job, comp, resumed, since, prep: c.prep });
            }
        }
        if held.is_empty() {
            return;
        }
        let samples = held.len();
        // Not yet full and chunks still coming: come back for them after about one chunk's
        // preparation instead of a whole checkpoint interval.
        let target = if samples < capacity && queue.more_coming() { every.min(last_prep) } else { every };
        let segment = match per_sample_step {
            _ if every.is_zero() => 1,
            None => FIRST_SEGMENT_STEPS,
            Some(t) => segment_steps(target, t, samples),
        };
        let mut meta = Vec::with_capacity(samples);
        let mut comps = Vec::with_capacity(samples);
        for h in held.drain(..) {
            comps.push(h.comp);
            meta.push((h.job, h.resumed, h.since, h.prep));
        }
        let before: Vec<(u64, u64)> = comps.iter().map(|c| (c.steps.compression, material_particles(c))).collect();
        let (out, t) = match engine.advance(comps, Until::Steps(segment), &mut Quiet) {
            Ok(x) => (x.results, x.timing),
            Err(e) => {
                for (job, _, since, p) in meta {
                    on_done(job, Err(e.clone().into()), p + since.elapsed());
                }
                continue;
            }
        };
        let mut timing = BatchTiming {
            worker: label.clone(),
            samples,
            particles: t.particles,
            prep_s: prep.as_secs_f64(),
            setup_s: t.setup_s,
            setup_split: t.setup_split,
            run_s: t.run_s,
            finish_s: t.finish_s,
            device_bytes: t.device_bytes,
            ..BatchTiming::default()
        };
        let t_ck = Instant::now();
        for ((r, (job, resumed, since, p)), &(step0, material)) in out.into_iter().zip(meta).zip(&before) {
            let reached = match &r {
                Ok(c) => c.steps.compression,
                Err(RunError::Unstable { last_good: Some(g), .. }) => g.steps.compression,
                Err(_) => step0,
            };
            timing.material_particle_steps += reached.saturating_sub(step0) * material;
            let done = |r: Result<LoadingPhase, RunError>| {
                let r = r.map(|c| {
                    let mut rr = c.finish();
                    rr.summary.backend = label.clone();
                    rr.summary.resumed_from_step = resumed;
                    rr
                });
                on_done(job, r, p + since.elapsed());
            };
            match r {
                Ok(c) if !c.done && c.steps.compression <= step0 => {
                    done(Err(RunError::Gpu(EngineFailure::new(CudaError::NoProgress { step: c.steps.compression }))))
                }
                Ok(c) if !c.done => match write_checkpoint(job, &c) {
                    Ok(()) => held.push(Held { job, comp: c, resumed, since, prep: p }),
                    Err(e) => done(Err(e)),
                },
                other => done(other),
            }
        }
        timing.checkpoint_s = t_ck.elapsed().as_secs_f64();
        if timing.run_s > 0.0 {
            per_sample_step = Some(timing.run_s / (segment as f64 * samples as f64));
        }
        on_batch(timing);
    }
}

/// Material particles of a compression (the count of particle-steps excludes the walls).
fn material_particles(c: &LoadingPhase) -> u64 {
    c.system.particles.group.iter().filter(|&&g| g == crate::physics::particles::Group::Material).count() as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_segment_is_sized_for_the_samples_it_will_hold() {
        let t = Duration::from_secs(120);
        // 84 us per step for 50 samples: 1.68 us per sample-step.
        let per = 84e-6 / 50.0;
        assert_eq!(segment_steps(t, per, 50), (120.0 / 84e-6) as u64);
        // Eight times the samples, an eighth of the steps (the same device time if the
        // step's cost grew in proportion; less when a fuller device runs faster).
        let full = segment_steps(t, per, 400);
        assert!((full as f64 - 120.0 / (8.0 * 84e-6)).abs() <= 1.0, "{full}");
    }

    #[test]
    fn segment_sizes_are_clamped_and_zero_means_one_step() {
        assert_eq!(segment_steps(Duration::ZERO, 1e-6, 10), 1);
        assert_eq!(segment_steps(Duration::from_secs(1), 1.0, 10), 1_000);
        assert_eq!(segment_steps(Duration::from_secs(1_000_000), 1e-12, 1), 100_000_000);
        assert_eq!(segment_steps(Duration::from_secs(1), f64::NAN, 1), FIRST_SEGMENT_STEPS);
        assert_eq!(segment_steps(Duration::from_secs(1), 0.0, 1), FIRST_SEGMENT_STEPS);
    }
}
