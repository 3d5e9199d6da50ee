//! The peer codes bdem is compared with, behind one interface ([`Peer`]): what a peer is
//! called, where its cases and stored outputs live, how its binary is found and asked
//! for its version, the input files it runs for a case (written by bdem's own code), how
//! it is run, and how its outputs are parsed into a [`Trajectory`] (with the bond breaks
//! it reports). The driver ([`crate::validate::driver`]) does the rest the same for every
//! peer; adding a peer is one new module here (ARCHITECTURE.md, "Adding a peer").

pub mod error;
pub mod liggghts;
pub mod yade;

pub use error::PeerParseError;

use super::bdem::BdemSide;
use super::case::Case;
use super::compare::CaseComparison;
use super::engine::BreakEvent;
use super::error::ValidateError;
use super::references::ProvenanceText;
use super::result::CaseResult;
use super::trajectory::Trajectory;
use std::path::{Path, PathBuf};

/// What a peer's run of a case gives: its frames and the bonds it broke.
#[derive(Clone, Debug, Default)]
pub struct PeerOutput {
    /// The frames.
    pub trajectory: Trajectory,
    /// The bond breaks, in the order reported (empty if the peer reports none).
    pub breaks: Vec<BreakEvent>,
}

/// A peer code, as the validation driver sees it. Every method but [`Peer::run`] works
/// without the peer installed (the stored-reference comparison needs no binary).
pub trait Peer {
    /// Name in tables, labels and report file names, e.g. "LIGGGHTS".
    fn name(&self) -> &'static str;
    /// The `bdem validate` subcommand, also the folder of its cases under
    /// `validation/cases/` and of its report, e.g. "liggghts".
    fn subcommand(&self) -> &'static str;
    /// Where its cases live, relative to the repository root.
    fn cases_dir(&self) -> &'static str;
    /// Where its stored outputs live, relative to the repository root.
    fn references_dir(&self) -> &'static str;
    /// The files stored per case in a reference folder (inputs first, then outputs).
    fn reference_files(&self) -> &'static [&'static str];
    /// What its `PROVENANCE.md` says besides the versions, the date and the hashes.
    fn provenance(&self) -> ProvenanceText<'static>;
    /// The installed package version of the binary, if it comes from one.
    fn package_version(&self) -> Option<String>;
    /// The binary: `explicit` (a path or a name), else the peer's environment variable,
    /// else its name on PATH; missing: [`ValidateError::PeerMissing`] with the install hint.
    fn find(&self, explicit: Option<&Path>) -> Result<PathBuf, ValidateError>;
    /// The version line the binary prints.
    fn version(&self, binary: &Path) -> Result<String, ValidateError>;
    /// Refuses a case not written for this peer (default: every case is).
    fn accepts(&self, _case: &Case) -> Result<(), ValidateError> {
        Ok(())
    }
    /// The input files of a case, (file name, text), from the case and bdem's side (its
    /// bond list, its energy at step 0).
    fn inputs(&self, case: &Case, bdem: &BdemSide) -> Vec<(&'static str, String)>;
    /// Runs `binary` in `dir`, where [`Peer::inputs`] are written, and parses its
    /// outputs; returns them and the wall time (s). A run that fails is
    /// [`ValidateError::PeerFailed`] (or [`ValidateError::PeerOutput`]).
    fn run(&self, binary: &Path, case: &Case, dir: &Path) -> Result<(PeerOutput, f64), ValidateError>;
    /// Parses the outputs stored in a reference folder of a case.
    fn parse_stored(&self, case: &Case, dir: &Path) -> Result<PeerOutput, ValidateError>;
    /// The checks of a case between bdem's side and the peer's output.
    fn compare(&self, case: &Case, bdem: &BdemSide, peer: &PeerOutput) -> CaseComparison;
    /// Report files of a case besides the common ones (default none).
    fn write_extras(&self, _dir: &Path, _r: &CaseResult) -> Result<(), ValidateError> {
        Ok(())
    }
}

/// A peer code's binary: `explicit` (a path or a name), else env `env_var`, else
/// `default_name`, looked up with [`find_on_path`]. Not found: [`ValidateError::PeerMissing`]
/// naming the peer, the binary looked for and `hint` (how to install it or point to it).
pub fn find_peer(
    explicit: Option<&Path>,
    env_var: &str,
    default_name: &str,
    peer: &str,
    hint: &str,
) -> Result<PathBuf, ValidateError> {
    let wanted: PathBuf = match explicit {
        Some(p) => p.to_path_buf(),
        None => std::env::var_os(env_var).map(PathBuf::from).unwrap_or_else(|| PathBuf::from(default_name)),
    };
    find_on_path(&wanted).ok_or_else(|| ValidateError::PeerMissing {
        peer: peer.into(),
        binary: wanted.display().to_string(),
        hint: hint.into(),
    })
}

/// `name` itself when it is a path to a file, else the first `PATH` entry holding it.
pub fn find_on_path(name: &Path) -> Option<PathBuf> {
    if name.components().count() > 1 {
        return name.is_file().then(|| name.to_path_buf());
    }
    std::env::var_os("PATH").and_then(|path| std::env::split_paths(&path).map(|d| d.join(name)).find(|p| p.is_file()))
}

/// The installed Debian package version of `package` (`dpkg-query`), if any.
pub fn debian_package_version(package: &str) -> Option<String> {
    let o = std::process::Command::new("dpkg-query").args(["-W", "-f=${Version}", package]).output().ok()?;
    let v = String::from_utf8_lossy(&o.stdout).trim().to_string();
    (o.status.success() && !v.is_empty()).then_some(v)
}
