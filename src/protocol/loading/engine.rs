//! One interface for the compression phase on any backend: a [`LoadingEngine`]
//! advances compressions ([`LoadingPhase`], protocol step 5) by a segment, and hands each
//! back paused at a record, finished, or failed. The CPU engine ([`CpuEngine`]) is
//! [`LoadingPhase::run_records`]; the CUDA engine (`backend::engine::CudaEngine`) runs a
//! batch of compressions on one device. The callers never ask which one they hold: the
//! run folder's loop (`run::compress_to_folder`, which `bdem run` and the Python package
//! call through `run::run_to_folder`), the study's CPU runner (`study::job::run_job_cpu`)
//! and its device queue all go through this trait, and a third backend is one new
//! implementation.
//!
//! What every engine guarantees, and what the tests check (tests/gpu_step_parity.rs,
//! tests/gpu_emulation.rs, tests/run_segments.rs): a compression advanced in any number of
//! segments ends with the same records, breaks and state, bit for bit, as one advanced to
//! its end in one call; the pause falls at a record, so the compression can be
//! checkpointed there ([`crate::checkpoint`]) and taken on by any engine.

use super::super::error::EngineFailure;
use super::state::LoadingPhase;
use crate::protocol::error::RunError;
use crate::protocol::observer::Observer;
use serde::{Deserialize, Serialize};

/// Where [`LoadingEngine::advance`] pauses a compression.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Until {
    /// Not before its end (eps_max or the early stop of
    /// [`LoadingPhase::should_stop`]).
    End,
    /// At its first record at least this many compression steps (>= 1) after where the
    /// segment started, or at its end if that comes first.
    Steps(u64),
}

impl Until {
    /// True when a compression whose segment started at compression step `start` pauses
    /// at a record it has just taken at step `now`.
    pub fn pauses_at(self, start: u64, now: u64) -> bool {
        match self {
            Until::End => false,
            Until::Steps(n) => now - start >= n.max(1),
        }
    }

    /// The shorter of two (`End` is the longest).
    pub fn min(self, other: Until) -> Until {
        match (self, other) {
            (Until::End, o) | (o, Until::End) => o,
            (Until::Steps(a), Until::Steps(b)) => Until::Steps(a.min(b)),
        }
    }
}

/// The parts of a device engine's setup of a segment (s), in their order in
/// `backend::gpu_batch::compress_batch`: a segment whose setup is slow says where. Zero on
/// the CPU.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SetupSplit {
    /// The device's context (created once per process, then retained).
    pub context_s: f64,
    /// The host plan: the batch's arrays built from the compressions on the CPU.
    pub plan_s: f64,
    /// The step and maintenance modules: NVRTC or the PTX cache, then the driver's load
    /// (its JIT from PTX, or its own cache).
    pub load_s: f64,
    /// Device allocation and upload of the batch's arrays.
    pub upload_s: f64,
    /// Capture, instantiation and upload of the step graph.
    pub graph_s: f64,
}

impl SetupSplit {
    /// Part by part sum (a run in segments sums its segments' setups).
    pub fn add(&mut self, o: &SetupSplit) {
        self.context_s += o.context_s;
        self.plan_s += o.plan_s;
        self.load_s += o.load_s;
        self.upload_s += o.upload_s;
        self.graph_s += o.graph_s;
    }
}

/// Where one segment's time went (s) and its size.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SegmentTiming {
    /// Particles advanced together, walls included (0 on the CPU, which advances one
    /// compression after the other).
    pub particles: usize,
    /// Setting up the segment (device engines: build, upload, compile or cache, graph).
    pub setup_s: f64,
    /// The setup's parts.
    pub setup_split: SetupSplit,
    /// Advancing (from the first step to the last compression's pause or end).
    pub run_s: f64,
    /// Reading the results back into the compressions.
    pub finish_s: f64,
    /// Device memory of the segment's arrays (bytes; 0 on the CPU).
    pub device_bytes: usize,
}

/// What [`LoadingEngine::advance`] hands back.
pub struct Segment {
    /// One result per compression given, in order: the compression paused at a record
    /// (`done` unset) or finished (`done` set), or why it failed
    /// ([`RunError::Unstable`] with its last good state, a device reserve exceeded, ...).
    pub results: Vec<Result<LoadingPhase, RunError>>,
    /// Where the time went.
    pub timing: SegmentTiming,
}

/// Why an engine could not run a segment at all (then no compression of it advanced).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SegmentError {
    /// The CUDA backend: no usable device, a kernel that does not load, a failed launch.
    #[error("GPU backend: {0}")]
    Gpu(EngineFailure),
}

impl From<SegmentError> for RunError {
    fn from(e: SegmentError) -> RunError {
        match e {
            SegmentError::Gpu(e) => RunError::Gpu(e),
        }
    }
}

/// An engine for the compression phase; see the module docs.
pub trait LoadingEngine: Sync {
    /// The name recorded as `summary.backend` and in a study's `results.csv`: `"cpu"`,
    /// `"cuda (NVIDIA H100 80GB HBM3, device 0)"`.
    fn name(&self) -> String;

    /// The segment this engine takes when its caller needs no pause of its own: the CPU
    /// pauses at every record (a pause costs it nothing, and a Ctrl-C or a checkpoint is
    /// then never more than a record away); a device engine runs to the end (each segment
    /// pays its setup, about a second).
    fn natural_segment(&self) -> Until;

    /// Whether the `last_good` state of a compression the watchdog stopped
    /// ([`RunError::Unstable`]) is a whole state, to checkpoint and resume (the CPU's), or
    /// only its curve, breaks and step count (a device's, which keeps no snapshot of the
    /// particles before the failing record).
    fn last_good_is_whole(&self) -> bool;

    /// Advances every compression of `comps` until `until` or its end; `obs` receives
    /// progress (compression steps, counted from the start of the phase) and may ask for
    /// a stop ([`Observer::stop_requested`]), but no phase start or end: the caller
    /// reports the phase once, however many segments it takes. `Err` when the engine
    /// could not run at all (no device, a kernel that does not load): then no
    /// compression was advanced.
    fn advance(&self, comps: Vec<LoadingPhase>, until: Until, obs: &mut dyn Observer) -> Result<Segment, SegmentError>;
}

/// The CPU engine: each compression advanced in turn, in the caller's rayon pool (the
/// step's loops run in parallel over the pool's threads; results do not depend on their
/// number).
#[derive(Clone, Copy, Debug, Default)]
pub struct CpuEngine;

impl LoadingEngine for CpuEngine {
    fn name(&self) -> String {
        "cpu".to_string()
    }

    fn natural_segment(&self) -> Until {
        Until::Steps(1)
    }

    fn last_good_is_whole(&self) -> bool {
        true
    }

    fn advance(&self, comps: Vec<LoadingPhase>, until: Until, obs: &mut dyn Observer) -> Result<Segment, SegmentError> {
        let t0 = std::time::Instant::now();
        let results = comps
            .into_iter()
            .map(|mut c| {
                let start = c.steps.compression;
                c.run_records(obs, &mut |c| Ok(!until.pauses_at(start, c.steps.compression)))?;
                Ok(c)
            })
            .collect();
        let timing = SegmentTiming { run_s: t0.elapsed().as_secs_f64(), ..SegmentTiming::default() };
        Ok(Segment { results, timing })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A segment of n steps pauses at the first record n or more steps on (so two pause
    /// rules take the sooner); `End` never pauses.
    #[test]
    fn until_pauses_at_the_first_record_past_its_steps() {
        assert!(!Until::End.pauses_at(0, u64::MAX));
        assert!(!Until::Steps(100).pauses_at(50, 149));
        assert!(Until::Steps(100).pauses_at(50, 150));
        assert!(Until::Steps(100).pauses_at(50, 170));
        assert!(Until::Steps(0).pauses_at(7, 8), "a segment is at least one step");
        assert_eq!(Until::Steps(5).min(Until::End), Until::Steps(5));
        assert_eq!(Until::End.min(Until::Steps(9)), Until::Steps(9));
        assert_eq!(Until::Steps(5).min(Until::Steps(3)), Until::Steps(3));
        assert_eq!(Until::End.min(Until::End), Until::End);
    }
}
