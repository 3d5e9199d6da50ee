//! `bdem bench --backend cuda`: particle-steps per second of the GPU step pipeline, for a
//! single sample and for batches of copies of it.
//!
//! The deck's sample is prepared once on the CPU (as `bdem bench` does), the compression
//! started, and B copies of that state go into one batch that runs `steps` steps
//! ([`super::gpu_batch::GpuOptions::max_steps`]). Timed: the graph launches from the
//! first to the last step (the upload, compilation and capture are reported apart).
//! Counted: material particle-steps, as the CPU benchmark counts them.
//!
//! # Bytes per particle-step
//!
//! What `bdem_step` moves from memory per particle and step, at the 2D paper sample's
//! ~5-6 neighbours (about 3 below and 3 above): its own position, velocity, flags, radius,
//! mass, 1/m, damping and build position (~80 B), the neighbour indices and canonical
//! slots (~40 B), the neighbours' positions, velocities, radii and flags (mostly cache
//! hits), the histories of its ~6 pairs read and its ~3 written (~220 B), and the new
//! position and velocity (32 B): about 370 B, so the H100's ~3.3 TB/s bound this kernel at
//! roughly 9e9 particle-steps/s. [`GpuBenchRow::roofline_fraction`] uses that count.

use super::error::CudaError;
use super::gpu_batch::{compress_batch, GpuOptions};
use crate::physics::particles::Group;
use crate::protocol::{LoadingPhase, Quiet, RunError};
use serde::Serialize;

/// Bytes moved per particle-step by `bdem_step` (see the module docs).
pub const BYTES_PER_PARTICLE_STEP: f64 = 370.0;

/// Memory bandwidth of an H100 SXM (bytes/s), for the roofline fraction.
pub const H100_BANDWIDTH: f64 = 3.35e12;

/// One GPU benchmark measurement.
#[derive(Clone, Debug, Serialize)]
pub struct GpuBenchRow {
    /// The device.
    pub device: String,
    /// Samples in the batch.
    pub samples: usize,
    /// Steps timed.
    pub steps: u64,
    /// Wall time of the steps (s).
    pub seconds: f64,
    /// Material particles per sample.
    pub particles: usize,
    /// All particles of the batch, walls included.
    pub particles_with_walls: usize,
    /// Material particle-steps per second, all samples together.
    pub particle_steps_per_s: f64,
    /// Device memory of the batch (bytes).
    pub device_bytes: usize,
    /// Device memory per material particle (bytes).
    pub device_bytes_per_particle: f64,
    /// Neighbour slots per particle.
    pub slots: usize,
    /// The steps ran as the pair pass (`GpuOptions::pair_pass`), not fused.
    pub pair_pass: bool,
    /// Upload, compilation and capture time (s).
    pub setup_seconds: f64,
    /// particle_steps_per_s x BYTES_PER_PARTICLE_STEP (all particles) / H100_BANDWIDTH: the
    /// fraction of the model's bandwidth roofline reached. The count is the fused step's
    /// for the pair pass too (which moves more bytes: the forces stored and read back), so
    /// the rows of both forms compare the same work against the same bound.
    pub roofline_fraction: f64,
}

/// Why a GPU benchmark row could not be measured.
#[derive(Debug, thiserror::Error)]
pub enum GpuBenchError {
    /// The device run failed as a whole.
    #[error(transparent)]
    Device(#[from] CudaError),
    /// One of the batch's samples failed (its error is part of the message).
    #[error("a benchmark sample failed: {0}")]
    Sample(RunError),
}

/// Times `steps` GPU steps of `samples` copies of the started compression `base`.
pub fn time_batch(base: &LoadingPhase, samples: usize, steps: u64) -> Result<GpuBenchRow, GpuBenchError> {
    let comps: Vec<LoadingPhase> = (0..samples).map(|_| base.clone()).collect();
    let opts = GpuOptions { max_steps: Some(steps), ..GpuOptions::default() };
    let out = compress_batch(comps, &opts, &mut Quiet)?;
    if let Some(Err(e)) = out.results.into_iter().find(|r| r.is_err()) {
        return Err(GpuBenchError::Sample(e));
    }
    let p = &base.system.particles;
    let n = (0..p.len()).filter(|&i| p.group[i] == Group::Material).count();
    let secs = out.stats.run_time.as_secs_f64();
    let pss = (n * samples) as f64 * steps as f64 / secs;
    let all = out.stats.particles as f64 * steps as f64 / secs;
    Ok(GpuBenchRow {
        device: out.stats.device.clone(),
        samples,
        steps,
        seconds: secs,
        particles: n,
        particles_with_walls: out.stats.particles,
        particle_steps_per_s: pss,
        device_bytes: out.stats.device_bytes,
        device_bytes_per_particle: out.stats.device_bytes as f64 / (n * samples) as f64,
        slots: out.stats.slots,
        pair_pass: out.stats.pair_pass,
        setup_seconds: out.stats.setup_time.as_secs_f64(),
        roofline_fraction: all * BYTES_PER_PARTICLE_STEP / H100_BANDWIDTH,
    })
}
