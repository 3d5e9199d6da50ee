//! `bdem calibrate`: the micro-parameters whose runs meet a material's measured strength
//! and stiffness (issue 30), through the study's runner.
//!
//! * [`spec`]: the calibration file (targets, free parameters, fixed keys, realizations,
//!   budget, backend), the embedded example, the deck of a point;
//! * [`quantity`]: what a target may name (summary.json's scalars, the broken-bond
//!   fraction at the peak, the stress at a strain);
//! * [`curve`]: a measured curve as the target, reduced to stresses at strains;
//! * [`lhs`]: the first batch, a seeded maximin Latin hypercube;
//! * [`surrogate`]: per target, least squares of ln(quantity) in the unit coordinates
//!   (the study's OLS), with residual standard error and prediction interval;
//! * [`invert`]: the surrogates inverted for the targets, the family, the recommended
//!   point and the rule that chose it;
//! * [`design`]: the later batches, around the prediction and where least certain;
//! * [`store`]: the resumable folder, every run stored as it finishes;
//! * [`engine`]: the seam to the engines ([`engine::Evaluator`]; the study's runner);
//! * [`driver`]: the loop and `calibration.json`;
//! * [`report`]: `report.md`, the convergence and family figures;
//! * [`cli`]: the subcommand.
//!
//! docs/calibrate/README.md explains the method and its limits.

pub mod cli;
pub mod curve;
pub mod design;
pub mod driver;
pub mod engine;
pub mod error;
pub mod invert;
pub mod lhs;
pub mod quantity;
pub mod report;
pub mod spec;
pub mod store;
pub mod surrogate;

#[cfg(test)]
mod tests;
