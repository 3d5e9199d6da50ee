//! The validation loop, one for every peer ([`Peer`]): per case, the state is set up
//! ([`setup::prepare`], when the cases are loaded), bdem's side runs ([`bdem::run`]), the
//! peer runs live ([`validate_live`]: its inputs written, its binary run, its outputs
//! parsed) or its stored outputs are read ([`compare_stored`]: the inputs bdem generates
//! now must equal the stored ones), the peer compares ([`Peer::compare`]) and the case's
//! report is written ([`report`]). [`write_references`] stores a live run as the peer's
//! reference folder.

use super::bdem;
use super::case::Case;
use super::error::{io_err, ValidateError};
use super::peer::Peer;
use super::references::{check_stored_input, write_peer_references, PeerInfo};
use super::report;
use super::result::{empty_run, failed_result, CaseResult};
use super::setup;
use std::path::{Path, PathBuf};

/// What to do when the cases folder is missing, in the command line's words (Python's
/// package words it as its own argument, `cases_dir=`).
pub const CASES_HINT: &str =
    "run from the repository root, or name the peer and its folder: bdem validate liggghts|yade --cases-dir DIR";

/// Loads the cases: with no names every `*.toml` of `dir` (sorted by name), otherwise
/// each name as `dir/NAME.toml`, or as a path when it ends in `.toml`; each case is
/// parsed, then its state built ([`setup::prepare`]).
pub fn load_cases(dir: &Path, names: &[String]) -> Result<Vec<Case>, ValidateError> {
    let mut paths: Vec<PathBuf> = Vec::new();
    if names.is_empty() {
        let rd = std::fs::read_dir(dir).map_err(|e| io_err(dir, format!("{e} ({CASES_HINT})")))?;
        for e in rd {
            let p = e.map_err(|e| io_err(dir, e))?.path();
            if p.extension().is_some_and(|x| x == "toml") {
                paths.push(p);
            }
        }
        paths.sort();
        if paths.is_empty() {
            return Err(io_err(dir, "no *.toml case files"));
        }
    } else {
        for n in names {
            let p = if n.ends_with(".toml") { PathBuf::from(n) } else { dir.join(format!("{n}.toml")) };
            if !p.is_file() {
                let known: Vec<String> = std::fs::read_dir(dir)
                    .map(|rd| {
                        let mut v: Vec<String> = rd
                            .filter_map(|e| e.ok())
                            .filter_map(|e| e.path().file_stem().map(|s| s.to_string_lossy().into_owned()))
                            .collect();
                        v.sort();
                        v
                    })
                    .unwrap_or_default();
                return Err(io_err(&p, format!("no such case; known: {}", known.join(", "))));
            }
            paths.push(p);
        }
    }
    paths
        .iter()
        .map(|p| {
            let case = Case::load(p)?;
            setup::prepare(case).map_err(|error| ValidateError::Setup { file: p.display().to_string(), error })
        })
        .collect()
}

/// bdem's side of a case for a loop over cases: `None` when the engine refused the case,
/// whose result (one failed check) is then pushed onto `results` for the loop to go on to
/// the next case; any other error ends the loop.
fn bdem_side_or_record_failure(
    case: &Case,
    results: &mut Vec<CaseResult>,
) -> Result<Option<bdem::BdemSide>, ValidateError> {
    match bdem::run(case) {
        Ok(r) => Ok(Some(r)),
        Err(e @ ValidateError::Engine { .. }) => {
            results.push(failed_result(case, empty_run(case), 0.0, e.to_string()));
            Ok(None)
        }
        Err(e) => Err(e),
    }
}

/// Runs every case in bdem and in the peer (`binary`, work folder `report_dir/<case>`),
/// compares them and writes each case's report files. A case whose bdem side cannot be
/// compared (the engine refused it, a bond broke) or whose peer run fails gets a failed
/// check; the others still run.
pub fn validate_live(
    peer: &dyn Peer,
    binary: &Path,
    cases: &[Case],
    report_dir: &Path,
) -> Result<Vec<CaseResult>, ValidateError> {
    let mut results = Vec::new();
    for case in cases {
        peer.accepts(case)?;
        let Some(bdem) = bdem_side_or_record_failure(case, &mut results)? else {
            continue;
        };
        let dir = report_dir.join(&case.name);
        std::fs::create_dir_all(&dir).map_err(|e| io_err(&dir, e))?;
        for (file, text) in peer.inputs(case, &bdem) {
            std::fs::write(dir.join(file), text).map_err(|e| io_err(&dir.join(file), e))?;
        }
        let r = match peer.run(binary, case, &dir) {
            Ok((out, seconds)) => {
                let comparison = peer.compare(case, &bdem, &out);
                CaseResult {
                    case: case.clone(),
                    bdem: bdem.run,
                    peer: out.trajectory,
                    comparison,
                    bdem_seconds: bdem.seconds,
                    peer_seconds: Some(seconds),
                }
            }
            Err(
                e @ (ValidateError::PeerFailed { .. } | ValidateError::Parse { .. } | ValidateError::PeerOutput { .. }),
            ) => failed_result(case, bdem.run, bdem.seconds, e.to_string()),
            Err(e) => return Err(e),
        };
        report::write_case(&dir, &r, peer.name())?;
        peer.write_extras(&dir, &r)?;
        results.push(r);
    }
    Ok(results)
}

/// Compares bdem against the peer's stored outputs in `ref_dir/<case>` (no peer needed).
/// The inputs bdem generates now must equal the stored ones byte for byte (otherwise the
/// references are stale: regenerate them); the stored outputs are then compared. With a
/// report folder, the report is written there (the stored files copied in).
pub fn compare_stored(
    peer: &dyn Peer,
    cases: &[Case],
    ref_dir: &Path,
    report_dir: Option<&Path>,
) -> Result<Vec<CaseResult>, ValidateError> {
    let mut results = Vec::new();
    for case in cases {
        peer.accepts(case)?;
        let Some(bdem) = bdem_side_or_record_failure(case, &mut results)? else {
            continue;
        };
        let dir = ref_dir.join(&case.name);
        for (file, now) in peer.inputs(case, &bdem) {
            check_stored_input(&dir, file, &now, &case.name, peer.name(), peer.subcommand())?;
        }
        let out = peer.parse_stored(case, &dir)?;
        let comparison = peer.compare(case, &bdem, &out);
        let r = CaseResult {
            case: case.clone(),
            bdem: bdem.run,
            peer: out.trajectory,
            comparison,
            bdem_seconds: bdem.seconds,
            peer_seconds: None,
        };
        if let Some(rd) = report_dir {
            let o = report::write_stored_case(rd.join(&case.name), &dir, peer.reference_files(), &r, peer.name())?;
            peer.write_extras(&o, &r)?;
        }
        results.push(r);
    }
    Ok(results)
}

/// Copies each case's reference files from `run_dir/<case>` into `ref_dir/<case>` and
/// writes `ref_dir/PROVENANCE.md` ([`write_peer_references`] with the peer's text). Cases
/// not run are kept, and listed again.
pub fn write_references(
    peer: &dyn Peer,
    results: &[CaseResult],
    run_dir: &Path,
    ref_dir: &Path,
    cases_dir: &Path,
    info: &PeerInfo,
) -> Result<(), ValidateError> {
    std::fs::create_dir_all(ref_dir).map_err(|e| io_err(ref_dir, e))?;
    write_peer_references(results, run_dir, ref_dir, cases_dir, info, &peer.provenance())
}
