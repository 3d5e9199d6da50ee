//! # bdem: a verification-first bonded discrete-element engine
//!
//! bdem simulates the uniaxial compression of porous granular materials represented as
//! bonded spherical particles moving in a plane, as specified in `docs/model.md` (the
//! project's restatement of Chepelenkova & Lisitsa 2024). See ARCHITECTURE.md for the
//! modules and the data flow of one step.
#![deny(missing_docs)] // every public item carries its `///` doc (equation, units, default)

pub mod args;
pub mod backend;
pub mod bench;
pub mod bond;
pub mod boundary;
pub mod calibrate;
pub mod checkpoint;
pub mod damping;
pub mod deck;
pub mod error_chain;
pub mod exit;
pub mod file_error;
pub mod integrate;
pub mod io_error;
pub mod law;
pub mod math;
pub mod measure;
pub mod neighbor;
pub mod output;
pub mod particles;
pub mod protocol;
pub mod run;
pub mod study;
pub mod system;
pub mod timestep;
pub mod validate;
pub mod watchdog;
