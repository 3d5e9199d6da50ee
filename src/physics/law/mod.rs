//! The contact and bond law of docs/model.md §3, as pure functions over plain parameters.
//!
//! * [`normal`]: the normal force f_n(delta) with k_r, k_a and the bond length d_crit.
//! * [`tangential`]: the tangential spring xi, its rotation into the new contact plane and
//!   the Coulomb limit with the spring reset.
//! * [`pair`]: the evaluator that combines them for one pair and one time step; it is the
//!   function the CPU backend calls and the CUDA kernel mirrors (`kernels/law.cuh`).
//!
//! Every function here is pure: it reads plain numbers and returns plain numbers, so the
//! same law can be checked against a closed form, against the CUDA twin and against YADE
//! and LIGGGHTS without building a whole simulation.

pub mod normal;
pub mod pair;
pub mod tangential;

pub use pair::{evaluate_pair, BreakMode, ContactParams, PairOutcome, PairState, RotationRule};
