//! Running a study's runs: the seam between the study (which decides what to run and
//! stores what finished) and the engines (which run decks).
//!
//! [`run_jobs`] takes the jobs and a backend and calls `on_done` once per job, as soon as
//! that job has finished (from any thread), with its result and wall time; the caller
//! stores it at once. The CPU backend runs jobs in parallel over the cores
//! ([`run_jobs_cpu`]); the CUDA backend ([`run_jobs_cuda`]) is where the batched GPU
//! runner goes.

pub use super::job::{checkpoint_every, run_job_cpu, start_or_resume, BatchTiming, FrameRequest, Job, OnBatch, OnDone};
use crate::backend::{BackendError, Device};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

/// Which engine runs the jobs.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum StudyBackend {
    /// The CPU engine: jobs in parallel over `threads` worker threads, each run on its
    /// own rayon pool of `threads / workers` threads (1 when there are at least as many
    /// jobs as threads).
    Cpu {
        /// Threads in all (>= 1).
        threads: usize,
    },
    /// The CUDA engine: batches of compressions on these devices (one worker per device,
    /// [`run_jobs_cuda`]), as [`crate::backend::select`] found them usable. `--gpus` picks
    /// them; device 0 without it.
    Cuda {
        /// The devices, distinct ordinals.
        devices: Vec<Device>,
    },
}

impl StudyBackend {
    /// Name recorded in `results.csv`: "cpu" or "cuda".
    pub fn name(&self) -> &'static str {
        match self {
            StudyBackend::Cpu { .. } => "cpu",
            StudyBackend::Cuda { .. } => "cuda",
        }
    }

    /// The device, in words: the CPU model and thread count, or the GPUs' names
    /// ("NVIDIA H100 80GB HBM3 (compute 9.0)"; "4 x NVIDIA H100 80GB HBM3 (compute 9.0)
    /// (devices 0,1,2,3)" for several of one kind).
    pub fn device(&self) -> String {
        match self {
            StudyBackend::Cpu { threads } => format!("{} ({threads} threads)", cpu_model()),
            StudyBackend::Cuda { devices } => {
                let each: Vec<String> = devices
                    .iter()
                    .map(|d| d.ordinal)
                    .map(|k| match crate::backend::cuda::device_on(k) {
                        Ok(d) => format!("{} (compute {}.{})", d.name, d.compute_capability.0, d.compute_capability.1),
                        Err(e) => format!("no CUDA device {k} ({e})"),
                    })
                    .collect();
                if devices.len() == 1 && devices[0].ordinal == 0 {
                    return each.join("");
                }
                let list = devices.iter().map(|d| d.ordinal.to_string()).collect::<Vec<_>>().join(",");
                if each.iter().all(|e| *e == each[0]) {
                    format!("{} x {} (devices {list})", each.len(), each[0])
                } else {
                    format!("{} (devices {list})", each.join(", "))
                }
            }
        }
    }
}

/// The CPU model from /proc/cpuinfo ("unknown CPU" elsewhere).
pub fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into())
}

/// Runs every job on `backend`, calling `on_done` as each finishes (in any order, from
/// any thread) and, on a batched backend, `on_batch` as each batch ends. Errors of single
/// runs go to `on_done`; `Err` here means the backend could not run at all (and then no
/// job was started).
pub fn run_jobs(
    jobs: &[Job],
    backend: &StudyBackend,
    on_done: &OnDone,
    on_batch: &OnBatch,
) -> Result<(), BackendError> {
    run_jobs_until(jobs, backend, on_done, on_batch, &AtomicBool::new(false)).map(|_| ())
}

/// [`run_jobs`] that stops once `stop` is set (from another thread: Ctrl-C in Python):
/// on the CPU no job is started after it is seen and the jobs under way finish; on CUDA
/// no chunk is prepared or taken up after it, and each device's worker returns after its
/// segment under way, whose unfinished runs are checkpointed as after every segment (a
/// later session goes on from there). True when it stopped before every job had
/// reached `on_done`.
pub fn run_jobs_until(
    jobs: &[Job],
    backend: &StudyBackend,
    on_done: &OnDone,
    on_batch: &OnBatch,
    stop: &AtomicBool,
) -> Result<bool, BackendError> {
    let reported = AtomicUsize::new(0);
    let counted = |job: &Job, r, wall| {
        reported.fetch_add(1, Ordering::Relaxed);
        on_done(job, r, wall)
    };
    match backend {
        StudyBackend::Cpu { threads } => run_jobs_cpu_until(jobs, *threads, &counted, stop),
        StudyBackend::Cuda { devices } => run_jobs_cuda_until(jobs, devices, &counted, on_batch, stop)?,
    }
    Ok(reported.load(Ordering::Relaxed) < jobs.len())
}

/// The CUDA runner: the jobs stream through the devices in segments, topped up from the
/// runs prepared on the CPU cores as samples end (the study's device queue,
/// [`super::device_queue`]); `BDEM_GPU_BATCH` compressions held at once per device (default
/// [`super::device_queue::DEFAULT_GPU_CAPACITY`]), segments of about
/// [`checkpoint_every`] of device time with every run still going checkpointed between
/// them. Each run's result goes to `on_done` as soon as its segment ends. The job with
/// `frames` (the Fig. 2 run) runs on the CPU beside them ([`run_job_cpu`]).
///
/// With several `devices`, one worker per device takes the next prepared chunk (in job
/// order). A run is deterministic whatever its companions, segments and device
/// (tests/gpu_step_parity.rs: a sample in a batch runs as alone), so the result files are
/// the same as on one device and as on the CPU.
///
/// The devices are those [`crate::backend::select`] opened and loaded the step kernels
/// on. `Err` only when there is none (then no job was started); a device failure during a
/// segment is reported as each of its jobs' `Err(RunError::Gpu)`.
pub fn run_jobs_cuda(
    jobs: &[Job],
    devices: &[Device],
    on_done: &OnDone,
    on_batch: &OnBatch,
) -> Result<(), BackendError> {
    run_jobs_cuda_until(jobs, devices, on_done, on_batch, &AtomicBool::new(false))
}

/// [`run_jobs_cuda`] with the stop of [`run_jobs_until`].
fn run_jobs_cuda_until(
    jobs: &[Job],
    devices: &[Device],
    on_done: &OnDone,
    on_batch: &OnBatch,
    stop: &AtomicBool,
) -> Result<(), BackendError> {
    use super::device_queue::{run_jobs_queued, QueueShape, DEFAULT_GPU_CAPACITY, DEFAULT_GPU_CHUNK};
    use crate::backend::engine::CudaEngine;
    use crate::protocol::loading::engine::LoadingEngine;
    if devices.is_empty() {
        return Err(BackendError::NoDeviceGiven);
    }
    let capacity = std::env::var("BDEM_GPU_BATCH")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
        .filter(|&b| b > 0)
        .unwrap_or(DEFAULT_GPU_CAPACITY);
    let engines: Vec<CudaEngine> = devices.iter().map(|d| CudaEngine::on(d.clone())).collect();
    let engines: Vec<&dyn LoadingEngine> = engines.iter().map(|e| e as &dyn LoadingEngine).collect();
    let shape = QueueShape { capacity, chunk: DEFAULT_GPU_CHUNK, every: checkpoint_every() };
    run_jobs_queued(jobs, &engines, shape, on_done, on_batch, stop);
    Ok(())
}

/// Runs jobs in parallel on the CPU: `threads` threads in all, split into
/// min(threads, jobs) workers that take jobs in order from a shared counter; each run is
/// deterministic whatever its thread count.
pub fn run_jobs_cpu(jobs: &[Job], threads: usize, on_done: &OnDone) {
    run_jobs_cpu_until(jobs, threads, on_done, &AtomicBool::new(false))
}

/// [`run_jobs_cpu`] whose workers take no job once `stop` is set.
fn run_jobs_cpu_until(jobs: &[Job], threads: usize, on_done: &OnDone, stop: &AtomicBool) {
    if jobs.is_empty() {
        return;
    }
    let threads = threads.max(1);
    let workers = threads.min(jobs.len());
    let inner = (threads / workers).max(1);
    let next = AtomicUsize::new(0);
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(inner).build().expect("a rayon pool");
                while !stop.load(Ordering::Relaxed) {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(job) = jobs.get(k) else { break };
                    let t0 = Instant::now();
                    let r = pool.install(|| run_job_cpu(job));
                    on_done(job, r, t0.elapsed());
                }
            });
        }
    });
}
