//! `bdem bench`: particle-steps per second of the compression step on a prepared sample.
//!
//! The sample is prepared once (deposition, settling, bonding, relaxation, top wall at
//! the packing, moving at the deck's speed); then the same state is stepped `steps` times
//! with each requested thread count. Reported: material particle-steps/s, the share of
//! the time spent in neighbour rebuilds, and memory (the engine's arrays per particle and
//! the process's peak resident set).

pub mod cli;

use crate::deck::Deck;
use crate::physics::particles::Group;
use crate::physics::system::System;
use crate::protocol::{Observer, RunError, RunOptions};
use serde::Serialize;
use std::time::Instant;

/// One benchmark measurement.
#[derive(Clone, Debug, Serialize)]
pub struct BenchRow {
    /// Threads of the rayon pool.
    pub threads: usize,
    /// Steps timed.
    pub steps: u64,
    /// Wall time (s).
    pub seconds: f64,
    /// Material particles.
    pub particles: usize,
    /// All particles including walls.
    pub particles_with_walls: usize,
    /// Material particle-steps per second.
    pub particle_steps_per_s: f64,
    /// Material particle-steps per second per thread.
    pub particle_steps_per_s_per_thread: f64,
    /// Fraction of the time spent in neighbour rebuilds.
    pub rebuild_share: f64,
    /// Neighbour rebuilds during the timed steps.
    pub rebuilds: u64,
    /// Listed pairs at the end.
    pub pairs: usize,
    /// Intact bonds at the end.
    pub bonds_intact: usize,
}

/// Bytes held by the engine's arrays per material particle ([`System::memory_bytes`]
/// over the material count; walls are included in the numerator).
pub fn engine_bytes_per_particle(s: &System) -> f64 {
    let n = (0..s.particles.len()).filter(|&i| s.particles.group[i] == Group::Material).count().max(1);
    s.memory_bytes() as f64 / n as f64
}

/// Peak resident set size of this process (bytes), from /proc/self/status (Linux).
pub fn peak_rss_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Prepares the deck's sample with the top wall on the packing and moving.
pub fn prepared_system(deck: &Deck, obs: &mut dyn Observer) -> Result<System, RunError> {
    Ok(crate::protocol::start(deck, &RunOptions::default(), obs)?.system)
}

/// Times `steps` steps of `base` (cloned) on a pool of `threads` threads.
pub fn time_steps(base: &System, steps: u64, threads: usize) -> Result<BenchRow, RunError> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("thread pool");
    pool.install(|| {
        let mut s = base.clone();
        s.run(steps.min(200))?; // warm-up
        let b0 = s.neighbors.builds;
        let r0 = s.times.rebuild;
        let t0 = Instant::now();
        s.run(steps)?;
        let secs = t0.elapsed().as_secs_f64();
        let n = (0..s.particles.len()).filter(|&i| s.particles.group[i] == Group::Material).count();
        let pss = n as f64 * steps as f64 / secs;
        Ok(BenchRow {
            threads,
            steps,
            seconds: secs,
            particles: n,
            particles_with_walls: s.particles.len(),
            particle_steps_per_s: pss,
            particle_steps_per_s_per_thread: pss / threads as f64,
            rebuild_share: (s.times.rebuild - r0).as_secs_f64() / secs,
            rebuilds: s.neighbors.builds - b0,
            pairs: s.neighbors.pairs.len(),
            bonds_intact: s.bonds.intact(),
        })
    })
}
