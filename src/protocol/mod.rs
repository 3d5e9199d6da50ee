//! The numerical experiment of docs/model.md §8, step by step.
//!
//! 1. draw radii uniform in [R_min, R_max] ([`generate`]);
//! 2. place them densely by sequential drop-and-roll deposition ([`deposition`]), put them
//!    in the memory order the deck asks for ([`order`]), then let them settle dynamically
//!    under gravity and damping;
//! 3. form the bonds;
//! 4. (unconfined test) remove the side walls, relax, bring the top wall down to the top
//!    of the packing: that is eps = 0;
//! 5. compress at constant wall speed ([`uniaxial`]).

pub mod deposition;
pub mod engine;
pub mod generate;
pub mod order;
pub mod outcome;
pub mod uniaxial;
