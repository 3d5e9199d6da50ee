//! The numerical experiment of docs/model.md §8, step by step, for any laboratory test.
//!
//! 1. draw radii uniform in [R_min, R_max] ([`generate`]);
//! 2. place them densely by sequential drop-and-roll deposition ([`deposition`]), put them
//!    in the memory order the deck asks for ([`order`]), then let them settle dynamically
//!    under gravity and damping;
//! 3. cut the specimen's shape (the diametral test's disc), form the bonds, free the sides
//!    (the unconfined uniaxial test and the diametral test), relax, seat on the bottom row
//!    ([`specimen`]);
//! 4. bring the top platen down to the top of the specimen: that is eps = 0;
//! 5. load at constant platen speed ([`loading`]: the uniaxial or the diametral test, as
//!    `loading.test` says) until the plan's stop rule ends it.
//!
//! Downhill: [`specimen`] knows nothing of the test that loads it; [`loading`] takes a
//! [`specimen::Prepared`] and knows no backend (its [`loading::engine::LoadingEngine`] is
//! implemented by the CPU here and by the CUDA backend in `crate::backend`).

pub mod deposition;
pub mod error;
pub mod generate;
pub mod loading;
pub mod observer;
pub mod order;
pub mod outcome;
pub mod specimen;

pub use error::{EngineFailure, RunError};
pub use loading::{LoadingPhase, LoadingPlan};
pub use observer::{Observer, Quiet};
pub use outcome::{PhaseSteps, Record, RunResult, Summary};
pub use specimen::{prepare, relax, Prepared, RunOptions};

use crate::deck::Deck;

/// Protocol steps (4)-(5): the top platen to the specimen, loading at constant speed to
/// the plan's end.
pub fn compress(prep: Prepared, deck: &Deck, obs: &mut dyn Observer) -> Result<RunResult, RunError> {
    let mut c = LoadingPhase::start(prep, deck)?;
    c.run(obs, &mut |_| Ok(true))?;
    Ok(c.finish())
}

/// Protocol steps (1)-(4): [`prepare`], then [`LoadingPhase::start`]: the loading phase
/// ready to run (what the benchmarks time and the GPU backend takes over).
pub fn start(deck: &Deck, opts: &RunOptions, obs: &mut dyn Observer) -> Result<LoadingPhase, RunError> {
    let prep = prepare(deck, opts, obs)?;
    LoadingPhase::start(prep, deck)
}

/// The whole test: [`prepare`] then [`compress`].
pub fn run(deck: &Deck, opts: &RunOptions, obs: &mut dyn Observer) -> Result<RunResult, RunError> {
    let prep = prepare(deck, opts, obs)?;
    compress(prep, deck, obs)
}
