//! Running a study's runs: the seam between the study (which decides what to run and
//! stores what finished) and the engines (which run decks).
//!
//! [`run_jobs`] takes the jobs and a backend and calls `on_done` once per job, as soon as
//! that job has finished (from any thread), with its result and wall time; the caller
//! stores it at once. The CPU backend runs jobs in parallel over the cores
//! ([`run_jobs_cpu`]); the CUDA backend ([`run_jobs_cuda`]) is where the batched GPU
//! runner goes.

use crate::deck::Deck;
use crate::output::vtk::VtkSeries;
use crate::protocol::uniaxial::{prepare, Compression, Quiet, RunError, RunOptions, RunResult};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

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
    /// The CUDA engine: batches of compressions on these devices (ordinals; one worker
    /// per device, [`run_jobs_cuda`]). `--gpus` picks them; `[0]` without it.
    Cuda {
        /// Device ordinals, distinct.
        devices: Vec<usize>,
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
                    .map(|&k| match crate::backend::cuda::device_on(k) {
                        Ok(d) => format!("{} (compute {}.{})", d.name, d.compute_capability.0, d.compute_capability.1),
                        Err(e) => format!("no CUDA device {k} ({e})"),
                    })
                    .collect();
                if devices == &[0] {
                    return each.join("");
                }
                let list = devices.iter().map(|k| k.to_string()).collect::<Vec<_>>().join(",");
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

/// Record VTK frames of a run at some strains (for the paper's Fig. 2).
#[derive(Clone, Debug, PartialEq)]
pub struct FrameRequest {
    /// Folder of the frames (`frame_STEP.vtu`, `series.pvd`); emptied when the run starts.
    pub dir: PathBuf,
    /// Strains eps_yy: a frame is written at the first record at or past each (at most
    /// one record, `loading.record_every_strain`, later), and one at the end of the run
    /// for any strain the run did not reach.
    pub strains: Vec<f64>,
}

/// One run to do.
#[derive(Clone, Debug)]
pub struct Job {
    /// Run id (the study's; its folder name).
    pub id: String,
    /// Position in the study's expansion.
    pub index: usize,
    /// The resolved deck (sample.seed set).
    pub deck: Deck,
    /// Frames to record, for the one run of Fig. 2; None for every other run.
    pub frames: Option<FrameRequest>,
    /// Where the run keeps its checkpoint while it runs (`runs/<id>/checkpoint.bin`):
    /// written atomically every [`checkpoint_every`] on the CPU and at the end of every
    /// device segment ([`super::device_queue`]); a job whose checkpoint is there, of the same
    /// deck, goes on from it instead of starting again ([`start_or_resume`]). None: no
    /// checkpoints (the Fig. 2 run, whose frames are not in a checkpoint).
    pub checkpoint: Option<PathBuf>,
}

/// Seconds between two checkpoints of a study run on the CPU, and the target length of a
/// device segment (`BDEM_STUDY_CHECKPOINT_S`, default 120 s; 0: at every record on the
/// CPU, one interval per device segment).
pub fn checkpoint_every() -> Duration {
    let s = std::env::var("BDEM_STUDY_CHECKPOINT_S").ok().and_then(|v| v.parse::<f64>().ok());
    Duration::from_secs_f64(s.filter(|s| s.is_finite() && *s >= 0.0).unwrap_or(120.0))
}

/// The job's compression: from its checkpoint when there is one of the same deck (a study
/// killed while the run ran), else prepared from the deck (protocol steps 1-4). An
/// unreadable checkpoint, or one of another deck, is set aside (renamed `.stale`) and the
/// run starts again: a checkpoint only ever saves time, it never decides a result.
/// Returns the compression and, when it came from the checkpoint, its compression step.
pub fn start_or_resume(job: &Job) -> Result<(Compression, Option<u64>), RunError> {
    if let Some(path) = job.checkpoint.as_deref().filter(|p| p.is_file()) {
        match crate::checkpoint::read(path) {
            Ok((deck, c)) if deck.hash() == job.deck.hash() => {
                let at = c.steps.compression;
                return Ok((c, Some(at)));
            }
            _ => {
                let _ = std::fs::rename(path, path.with_extension("bin.stale"));
            }
        }
    }
    Ok((crate::protocol::uniaxial::start(&job.deck, &RunOptions::default(), &mut Quiet)?, None))
}

/// Writes `c` as the job's checkpoint (when it has a path).
pub(crate) fn write_checkpoint(job: &Job, c: &Compression) -> Result<(), RunError> {
    let Some(p) = &job.checkpoint else { return Ok(()) };
    let err = |source| RunError::Checkpoint { path: p.display().to_string(), source };
    if let Some(dir) = p.parent() {
        std::fs::create_dir_all(dir).map_err(err)?;
    }
    crate::checkpoint::write(p, &job.deck, c).map_err(err)
}

/// What `on_done` receives: the job, its result, its wall time.
pub type OnDone<'a> = dyn Fn(&Job, Result<RunResult, RunError>, Duration) + Sync + 'a;

/// Where one batch's time went (batched backends only): the study stores them in its
/// session records and the report sums them ("Where the time goes").
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BatchTiming {
    /// The worker's label (backend and device).
    pub worker: String,
    /// Samples in the batch.
    pub samples: usize,
    /// Particles in the batch, walls included.
    pub particles: usize,
    /// Material particle-steps done (every sample's material particles times its steps).
    pub material_particle_steps: u64,
    /// Preparation of the batch's samples on the CPU cores (s): deposition, settling,
    /// bonding, relaxation, seating; overlaps the previous batch's device time.
    pub prep_s: f64,
    /// Device setup (s): build, upload, compile (or PTX cache), graph capture.
    pub setup_s: f64,
    /// The setup's parts (s; absent in sessions written before 2026-12-23).
    #[serde(default)]
    pub setup_split: crate::backend::gpu_batch::SetupSplit,
    /// Device run (s): from the first graph launch to the last sample's stop.
    pub run_s: f64,
    /// Download and assembly of the results (s).
    pub finish_s: f64,
    /// Writing the checkpoints of the runs still going after a segment (s; absent in
    /// sessions written before 2026-12-23).
    #[serde(default)]
    pub checkpoint_s: f64,
    /// Device memory of the batch's arrays (bytes).
    pub device_bytes: usize,
}

/// Called once per finished batch with its timing.
pub type OnBatch<'a> = dyn Fn(BatchTiming) + Sync + 'a;

/// Runs every job on `backend`, calling `on_done` as each finishes (in any order, from
/// any thread) and, on a batched backend, `on_batch` as each batch ends. Errors of single
/// runs go to `on_done`; `Err` here means the backend could not run at all (and then no
/// job was started).
pub fn run_jobs(jobs: &[Job], backend: &StudyBackend, on_done: &OnDone, on_batch: &OnBatch) -> Result<(), String> {
    match backend {
        StudyBackend::Cpu { threads } => {
            run_jobs_cpu(jobs, *threads, on_done);
            Ok(())
        }
        StudyBackend::Cuda { devices } => run_jobs_cuda(jobs, devices, on_done, on_batch),
    }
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
/// `Err` only when a device is not usable (then no job was started); a device failure
/// during a segment is reported as each of its jobs' `Err(RunError::Gpu)`.
pub fn run_jobs_cuda(jobs: &[Job], devices: &[usize], on_done: &OnDone, on_batch: &OnBatch) -> Result<(), String> {
    use super::device_queue::{run_jobs_queued, QueueShape, DEFAULT_GPU_CAPACITY, DEFAULT_GPU_CHUNK};
    use crate::backend::gpu_batch::{compress_batch, GpuOptions};
    if devices.is_empty() {
        return Err("no CUDA device given".to_string());
    }
    let names: Vec<String> = devices
        .iter()
        .map(|&d| {
            crate::backend::probe_device(d).map_err(|e| format!("--backend cuda: no usable CUDA device {d}: {e}"))
        })
        .collect::<Result<_, _>>()?;
    let capacity = std::env::var("BDEM_GPU_BATCH")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
        .filter(|&b| b > 0)
        .unwrap_or(DEFAULT_GPU_CAPACITY);
    let labels: Vec<String> = devices.iter().zip(&names).map(|(d, n)| format!("cuda ({n}, device {d})")).collect();
    let shape = QueueShape { capacity, chunk: DEFAULT_GPU_CHUNK, every: checkpoint_every() };
    run_jobs_queued(jobs, &labels, shape, on_done, on_batch, &|w, comps, pause_after| {
        let opts = GpuOptions { device: devices[w], pause_after, ..GpuOptions::default() };
        compress_batch(comps, &opts, &mut Quiet)
            .map(|out| {
                let st = &out.stats;
                let timing = BatchTiming {
                    particles: st.particles,
                    setup_s: st.setup_time.as_secs_f64(),
                    setup_split: st.setup_split,
                    run_s: st.run_time.as_secs_f64(),
                    finish_s: st.finish_time.as_secs_f64(),
                    device_bytes: st.device_bytes,
                    ..BatchTiming::default()
                };
                (out.results, timing)
            })
            .map_err(|e| format!("device {}: {e}", devices[w]))
    });
    Ok(())
}

/// Runs jobs in parallel on the CPU: `threads` threads in all, split into
/// min(threads, jobs) workers that take jobs in order from a shared counter; each run is
/// deterministic whatever its thread count.
pub fn run_jobs_cpu(jobs: &[Job], threads: usize, on_done: &OnDone) {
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
                loop {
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

/// Runs one job on the CPU (in the current rayon pool): [`crate::protocol::uniaxial::run`],
/// plus the frames of `job.frames`.
pub fn run_job_cpu(job: &Job) -> Result<RunResult, RunError> {
    let opts = RunOptions::default();
    let deck = &job.deck;
    let Some(fr) = &job.frames else {
        let (mut comp, resumed) = start_or_resume(job)?;
        let every = checkpoint_every();
        let mut last = Instant::now();
        comp.run(&mut Quiet, &mut |c| {
            if last.elapsed() >= every {
                write_checkpoint(job, c)?;
                last = Instant::now();
            }
            Ok(true)
        })?;
        let mut r = comp.finish();
        r.summary.resumed_from_step = resumed;
        return Ok(r);
    };
    let prep = prepare(deck, &opts, &mut Quiet)?;
    let mut comp = Compression::start(prep, deck)?;
    let werr = |source: std::io::Error| RunError::Checkpoint { path: fr.dir.display().to_string(), source };
    let _ = std::fs::remove_dir_all(&fr.dir);
    let mut series = VtkSeries::new();
    let mut pending: Vec<f64> = fr.strains.clone();
    pending.sort_by(f64::total_cmp);
    let mut written_at = None;
    let eps0 = comp.records.last().map(|r| r.eps_yy).unwrap_or(0.0);
    if pending.first().is_some_and(|&e| e <= eps0) {
        series.write_frame(&fr.dir, &comp.system).map_err(werr)?;
        written_at = Some(comp.system.step);
        pending.retain(|&e| e > eps0);
    }
    comp.run(&mut Quiet, &mut |c| {
        let eps = c.records.last().map(|r| r.eps_yy).unwrap_or(0.0);
        if pending.first().is_some_and(|&e| e <= eps) {
            series.write_frame(&fr.dir, &c.system).map_err(werr)?;
            written_at = Some(c.system.step);
            pending.retain(|&e| e > eps);
        }
        Ok(true)
    })?;
    if !pending.is_empty() && written_at != Some(comp.system.step) {
        series.write_frame(&fr.dir, &comp.system).map_err(werr)?;
    }
    Ok(comp.finish())
}
