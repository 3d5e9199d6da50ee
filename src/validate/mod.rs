//! Cross-code validation: bdem against peer codes on cases defined once.
//!
//! A case (a TOML file under `validation/cases/<peer>/`, [`case`]) gives particles or a
//! sample to generate, the law, the time step and the comparisons with their tolerances;
//! it is parsed without running anything. [`setup`] builds its initial state through
//! bdem's protocol, [`bdem`] runs bdem's side ([`engine`], [`sample`], [`yade_sample`]),
//! and a peer ([`peer::Peer`]: [`peer::liggghts`], [`peer::yade`]) writes its inputs with
//! our own code, runs and parses its outputs into a [`Trajectory`]. [`compare`] holds the
//! comparison helpers used by every check, [`report`] writes the report folder, and
//! [`driver`] is the one loop over cases for every peer, live or against its stored
//! outputs ([`references`]: `reference_inputs/<peer>/` with `PROVENANCE.md`, the
//! regression guard that runs without any peer installed).
//!
//! No module of `validate/` names this one: every item lives in the module that defines
//! it (re-exported here for the callers), so the modules form no import cycle through
//! their parent (`scripts/module-cycles.py`).

pub mod bdem;
pub mod case;
pub mod cli;
pub mod compare;
pub mod driver;
pub mod engine;
pub mod error;
pub mod network;
pub mod pair;
pub mod peer;
pub mod peer_bench;
pub mod references;
pub mod report;
pub mod result;
pub mod sample;
pub mod setup;
pub mod stability;
pub mod trajectory;
pub mod verification;
pub mod yade_sample;

pub use driver::{compare_stored, load_cases, validate_live, write_references};
pub use error::ValidateError;
pub use references::{sha256_hex, utc_now, verify_provenance, PeerInfo, ProvenanceText, PROVENANCE_FILE};
pub use report::report_header;
pub use result::{find_check, CaseResult};
pub use trajectory::{Frame, Trajectory};
pub use verification::{read_closed_forms, write_verification, ClosedForm, PeerRecord, VERIFICATION_FILE};
