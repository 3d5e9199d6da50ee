//! # bdem: a verification-first bonded discrete-element engine
//!
//! bdem simulates laboratory tests (uniaxial compression, the diametral test) of porous
//! granular materials represented as bonded spherical particles moving in a plane, as
//! specified in `docs/model.md` (the project's restatement of Chepelenkova & Lisitsa
//! 2024). See ARCHITECTURE.md for the layers and the flow of one run.
//!
//! The crate root, by layer, each depending only on those below it:
//!
//! * the command line's helpers: [`cli`] (and each subcommand's `cli.rs` beside its code);
//! * the applications: [`study`], [`calibrate`], [`validate`], [`mod@bench`];
//! * a run to its folder: [`run`];
//! * the engines: [`backend`] (CUDA), implementing the loading engine of [`protocol`];
//! * output: [`output`] (files, figures, progress), [`checkpoint`];
//! * the numerical experiment: [`protocol`] (the specimen, the loading phase, its outcome);
//! * input: [`deck`], and the typed errors of files ([`file_error`], [`io_error`]);
//! * the physics core: [`physics`] (particles, the force law, bonds, neighbours, the
//!   system and its step, measures).
#![deny(missing_docs)] // every public item carries its `///` doc (equation, units, default)

pub mod backend;
pub mod bench;
pub mod calibrate;
pub mod checkpoint;
pub mod cli;
pub mod deck;
pub mod file_error;
pub mod io_error;
pub mod output;
pub mod physics;
pub mod protocol;
pub mod run;
pub mod study;
pub mod validate;
