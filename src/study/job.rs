//! One run of a study: what to run ([`Job`], its [`FrameRequest`]), its checkpoint
//! ([`checkpoint_every`], [`start_or_resume`]), the callbacks that store what finished
//! ([`OnDone`], [`OnBatch`] with a device segment's [`BatchTiming`]), and one job run on the
//! CPU ([`run_job_cpu`]). The base of the two runners: [`super::runner`] (CPU, and the
//! dispatch) and [`super::device_queue`] (GPU); it depends on neither.

use crate::deck::Deck;
use crate::output::vtk::VtkSeries;
use crate::protocol::loading::engine::{CpuEngine, LoadingEngine};
use crate::protocol::{LoadingPhase, Quiet, RunError, RunOptions, RunResult};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::time::{Duration, Instant};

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
pub fn start_or_resume(job: &Job) -> Result<(LoadingPhase, Option<u64>), RunError> {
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
    Ok((crate::protocol::start(&job.deck, &RunOptions::default(), &mut Quiet)?, None))
}

/// Writes `c` as the job's checkpoint (when it has a path).
pub(crate) fn write_checkpoint(job: &Job, c: &LoadingPhase) -> Result<(), RunError> {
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
    pub setup_split: crate::protocol::loading::engine::SetupSplit,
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

/// Runs one job on the CPU (in the current rayon pool) through the loading interface,
/// as the device queue does on a device ([`LoadingEngine::advance`] of [`CpuEngine`], a
/// segment per record): from its checkpoint or from the deck ([`start_or_resume`]), a
/// checkpoint every [`checkpoint_every`] of wall time, the frames of `job.frames` (a job
/// with frames has no checkpoint and starts from the deck).
pub fn run_job_cpu(job: &Job) -> Result<RunResult, RunError> {
    let engine = CpuEngine;
    let (mut comp, resumed) = match &job.frames {
        None => start_or_resume(job)?,
        Some(_) => (crate::protocol::start(&job.deck, &RunOptions::default(), &mut Quiet)?, None),
    };
    let mut frames = match &job.frames {
        Some(fr) => Some(Frames::start(fr, &comp)?),
        None => None,
    };
    let every = checkpoint_every();
    let mut last = Instant::now();
    loop {
        let mut seg = engine.advance(vec![comp], engine.natural_segment(), &mut Quiet)?;
        comp = seg.results.pop().expect("one result per loading phase given")?;
        if let Some(f) = frames.as_mut() {
            f.after_record(&comp)?;
        }
        if comp.done {
            break;
        }
        if last.elapsed() >= every {
            write_checkpoint(job, &comp)?;
            last = Instant::now();
        }
    }
    if let Some(f) = frames {
        f.finish(&comp)?;
    }
    let mut r = comp.finish();
    r.summary.resumed_from_step = resumed;
    Ok(r)
}

/// The VTK frames of a [`FrameRequest`] as its run goes: one at the first record at or
/// past each strain asked for, and one at the end for any strain not reached.
struct Frames<'a> {
    request: &'a FrameRequest,
    series: VtkSeries,
    pending: Vec<f64>,
    written_at: Option<u64>,
}

impl<'a> Frames<'a> {
    /// Empties the folder and writes the frames already due at the phase's first record.
    fn start(request: &'a FrameRequest, c: &LoadingPhase) -> Result<Frames<'a>, RunError> {
        let _ = std::fs::remove_dir_all(&request.dir);
        let mut pending = request.strains.clone();
        pending.sort_by(f64::total_cmp);
        let mut f = Frames { request, series: VtkSeries::new(), pending, written_at: None };
        f.after_record(c)?;
        Ok(f)
    }

    fn write(&mut self, c: &LoadingPhase) -> Result<(), RunError> {
        let dir = &self.request.dir;
        self.series
            .write_frame(dir, &c.system)
            .map_err(|source| RunError::Checkpoint { path: dir.display().to_string(), source })?;
        self.written_at = Some(c.system.step);
        Ok(())
    }

    /// A frame when the last record reached the next strain asked for.
    fn after_record(&mut self, c: &LoadingPhase) -> Result<(), RunError> {
        let eps = c.records.last().map(|r| r.eps_yy).unwrap_or(0.0);
        if self.pending.first().is_some_and(|&e| e <= eps) {
            self.write(c)?;
            self.pending.retain(|&e| e > eps);
        }
        Ok(())
    }

    /// The last frame, for strains the run did not reach (unless written at this step).
    fn finish(mut self, c: &LoadingPhase) -> Result<(), RunError> {
        if !self.pending.is_empty() && self.written_at != Some(c.system.step) {
            self.write(c)?;
        }
        Ok(())
    }
}
