//! Why a run failed ([`RunError`]): one error type for the preparation and the loading
//! phase, whatever the engine.

use super::deposition::DepositionError;
use super::loading::state::LoadingPhase;
use crate::deck::DeckError;
use crate::physics::system::EngineError;

/// A device engine's own error (`backend::error::CudaError` for CUDA), held behind a
/// shared pointer so that the protocol names no backend type and a batch's one failure can
/// be reported for each of its samples. Displays as the error it holds; two are equal when
/// their messages are.
#[derive(Clone, Debug)]
pub struct EngineFailure(std::sync::Arc<dyn std::error::Error + Send + Sync>);

impl EngineFailure {
    /// Wraps the engine's error `e`.
    pub fn new(e: impl std::error::Error + Send + Sync + 'static) -> EngineFailure {
        EngineFailure(std::sync::Arc::new(e))
    }
}

impl std::fmt::Display for EngineFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

impl PartialEq for EngineFailure {
    fn eq(&self, other: &EngineFailure) -> bool {
        self.0.to_string() == other.0.to_string()
    }
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The deck was refused.
    #[error(transparent)]
    Deck(#[from] DeckError),
    /// The particles could not be placed.
    #[error("packing failed: {0}")]
    Deposition(#[from] DepositionError),
    /// The dynamics failed.
    #[error(transparent)]
    Engine(#[from] EngineError),
    /// The run became unstable; `last_good` is the state at the last record that passed
    /// the checks (compression phase only), saved by the caller. From the CUDA backend
    /// only its curve, breaks and compression step count are those of the last good
    /// record; its particles, pairs, `system.step` and `system.time` are those of the
    /// failing record (the device keeps no earlier snapshot), so it is written out as a
    /// curve but never as a checkpoint to resume from (`crate::run`).
    #[error("{what}")]
    Unstable {
        /// What was detected and the likely cause.
        what: crate::physics::watchdog::Instability,
        /// The last good state of the compression, if the instability happened there.
        last_good: Option<Box<LoadingPhase>>,
    },
    /// The GPU backend failed for this sample (a reserve exceeded, or the device); the
    /// message is the error's own (part of this one's, not its `source`). The protocol
    /// names no backend type: the error is the backend's own (`backend::error::CudaError`
    /// for CUDA), boxed.
    #[error("GPU backend: {0}")]
    Gpu(EngineFailure),
    /// The observer asked for the run to stop ([`super::Observer::stop_requested`]) during a
    /// phase that cannot pause (the preparation, a device segment): nothing of it is kept.
    #[error("interrupted during {phase} at step {step}")]
    Interrupted {
        /// The phase ("settle", "relax", "compression (cuda)").
        phase: String,
        /// Steps of that phase done.
        step: u64,
    },
    /// The diametral test's disc does not fit under the settled packing's top surface
    /// ([`super::specimen::Shape::cut`]); the deck's check ([`crate::deck::Deck::validate`])
    /// allows a disc as high as the densest packing could be, a real packing is less dense.
    #[error(
        "loading.diameter_m = {diameter_m}: the disc reaches above the settled packing; allowed at most {allowed_m:.4e} m \
         here (the packing's height less R_max: give more particles or a smaller disc)"
    )]
    DiscAbovePacking {
        /// The disc diameter D (m).
        diameter_m: f64,
        /// The largest diameter this packing allows (m).
        allowed_m: f64,
    },
    /// A checkpoint (or another output written during the run) could not be written.
    #[error("cannot write {path}: {source}")]
    Checkpoint {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
}
