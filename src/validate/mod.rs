//! Cross-code validation: bdem against peer codes on cases defined once.
//!
//! A case (a TOML file under `validation/cases/<peer>/`, [`case`]) gives particles, law,
//! time step and the comparisons with their tolerances. bdem runs it through the library
//! ([`engine`]); for LIGGGHTS ([`liggghts`]) our code writes the input deck and the data
//! file, runs `liggghts` in a work folder and parses its dump; [`compare`] holds the one
//! comparison helper (relative error, tolerance, report line) used by every check, and
//! [`report`] writes the report folder (both outputs, the decks, a plot per pair of
//! curves).
//!
//! Reference outputs (`reference_inputs/liggghts/`, written by
//! `bdem validate liggghts --write-references DIR`) hold, per case, the deck, the data
//! file and LIGGGHTS' dump and log, with `PROVENANCE.md` (versions, command, date and the
//! sha256 of every file). [`compare_with_references`] checks bdem against them without
//! LIGGGHTS installed: this is the regression guard that runs everywhere.

pub mod case;
pub mod compare;
pub mod engine;
pub mod liggghts;
pub mod network;
pub mod peer_bench;
pub mod report;
pub mod sample;
pub mod setup;
pub mod stability;
pub mod yade;
pub mod yade_sample;

use crate::law::RotationRule;
use crate::math::{Real, Vec2};
use case::{Case, CaseError, Quantity};
use compare::{compare_case, CaseComparison, Check};
use engine::{run_bdem, BdemRun};
use liggghts::{Liggghts, DATA_FILE, DECK_FILE, DUMP_FILE, LOG_FILE};
use sha2::{Digest, Sha256};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Where the LIGGGHTS cases live, relative to the repository root.
pub const DEFAULT_CASES_DIR: &str = "validation/cases/liggghts";
/// Where the LIGGGHTS reference outputs live, relative to the repository root.
pub const DEFAULT_REFERENCES_DIR: &str = "reference_inputs/liggghts";
/// Name of the provenance file of a reference folder.
pub const PROVENANCE_FILE: &str = "PROVENANCE.md";
/// The files stored per case in a reference folder.
pub const REFERENCE_FILES: [&str; 4] = [DECK_FILE, DATA_FILE, DUMP_FILE, LOG_FILE];
/// Name of the peer in tables and file names.
pub const LIGGGHTS: &str = "LIGGGHTS";

/// The state of every particle at one output step.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Step number (0 = the initial state, forces evaluated without advancing history).
    pub step: u64,
    /// Centres (m).
    pub pos: Vec<Vec2>,
    /// Velocities (m/s) at the end of the step.
    pub vel: Vec<Vec2>,
    /// Net contact and bond force of the step (N).
    pub force: Vec<Vec2>,
    /// Scalar outputs of the step of a sample case, named by [`sample::SERIES`] (wall
    /// force sums, contact virial, kinetic energy); empty for particle cases. In a sample
    /// case `pos`, `vel` and `force` are filled at the first and last step only.
    pub series: Vec<Real>,
}

/// The frames of one code for one case.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trajectory {
    /// Frames in step order.
    pub frames: Vec<Frame>,
    /// Why the run stopped early, if it did (only diverging cases may).
    pub stopped: Option<String>,
}

/// Errors of a validation run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ValidateError {
    /// A case file is unreadable or wrong.
    #[error(transparent)]
    Case(#[from] CaseError),
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        message: String,
    },
    /// A peer output could not be parsed.
    #[error("cannot parse {path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// The peer's binary is not installed.
    #[error("{peer} binary `{binary}` not found: {hint}")]
    PeerMissing {
        /// The peer.
        peer: String,
        /// The binary looked for.
        binary: String,
        /// How to install it.
        hint: String,
    },
    /// The peer ran and failed.
    #[error("case {case}: {message}")]
    PeerFailed {
        /// The case.
        case: String,
        /// What happened (its ERROR lines).
        message: String,
    },
    /// bdem's side of a case cannot be compared (engine error, a bond broke).
    #[error("case {case}: {message}")]
    Engine {
        /// The case.
        case: String,
        /// What happened.
        message: String,
    },
    /// A reference folder is incomplete, stale or altered.
    #[error("reference outputs: {0}")]
    Reference(String),
}

fn io_err(p: &Path, e: impl std::fmt::Display) -> ValidateError {
    ValidateError::Io { path: p.display().to_string(), message: e.to_string() }
}

/// One case compared.
#[derive(Clone, Debug)]
pub struct CaseResult {
    /// The case.
    pub case: Case,
    /// bdem's run.
    pub bdem: BdemRun,
    /// The peer's frames.
    pub peer: Trajectory,
    /// The checks, plots and notes.
    pub comparison: CaseComparison,
    /// Wall time of bdem's run(s) (s).
    pub bdem_seconds: f64,
    /// Wall time of the peer's run (s), when it ran live.
    pub peer_seconds: Option<f64>,
}

/// The first check of case `case` in `results` whose quantity (the table's line label)
/// starts with `quantity`; how the tests read the issues' statements from a comparison.
pub fn find_check<'a>(results: &'a [CaseResult], case: &str, quantity: &str) -> Option<&'a Check> {
    results.iter().find(|r| r.case.name == case)?.comparison.checks.iter().find(|c| c.quantity.starts_with(quantity))
}

impl CaseResult {
    /// True when every check passed.
    pub fn passed(&self) -> bool {
        self.comparison.checks.iter().all(|c| c.pass)
    }
}

/// Loads the cases: with no names every `*.toml` of `dir` (sorted by name), otherwise
/// each name as `dir/NAME.toml`, or as a path when it ends in `.toml`; each case is
/// parsed, then its state built ([`setup::prepare`]).
pub fn load_cases(dir: &Path, names: &[String]) -> Result<Vec<Case>, ValidateError> {
    let mut paths: Vec<PathBuf> = Vec::new();
    if names.is_empty() {
        let rd = std::fs::read_dir(dir)
            .map_err(|e| io_err(dir, format!("{e} (run from the repository root or give --cases DIR)")))?;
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
            setup::prepare(case).map_err(|e| CaseError { file: p.display().to_string(), message: e.to_string() }.into())
        })
        .collect()
}

/// bdem's runs of a case: with the case's rule and, for `rotation_rule_difference`, with
/// the other rule (keep-norm). Returns them and the wall time.
pub fn run_bdem_side(case: &Case) -> Result<(BdemRun, Option<BdemRun>, f64), ValidateError> {
    let t0 = std::time::Instant::now();
    if case.sample.is_some() {
        let run = sample::run_bdem_sample(case)?;
        return Ok((run, None, t0.elapsed().as_secs_f64()));
    }
    let main = run_bdem(case, case.law.tangential_rotation)?;
    let other = if case.compares.iter().any(|c| c.quantity == Quantity::RotationRuleDifference) {
        let rule = match case.law.tangential_rotation {
            RotationRule::Project => RotationRule::KeepNorm,
            RotationRule::KeepNorm => RotationRule::Project,
        };
        Some(run_bdem(case, rule)?)
    } else {
        None
    };
    Ok((main, other, t0.elapsed().as_secs_f64()))
}

/// Shortest round-trip text of a number (Rust's `{:e}`, e.g. `6.486909896090743e-10`), the
/// form every generated peer input uses: LIGGGHTS and Python (YADE) both read it back to
/// the same double.
pub(crate) fn num(v: Real) -> String {
    format!("{v:e}")
}

/// [`run_bdem_side`] for a loop over cases: `None` when the engine refused the case, whose
/// result (one failed check) is then pushed onto `results` for the loop to go on to the
/// next case; any other error ends the loop.
fn bdem_side_or_record_failure(
    case: &Case,
    results: &mut Vec<CaseResult>,
) -> Result<Option<(BdemRun, Option<BdemRun>, f64)>, ValidateError> {
    match run_bdem_side(case) {
        Ok(r) => Ok(Some(r)),
        Err(e @ ValidateError::Engine { .. }) => {
            results.push(failed_result(case, empty_run(case), 0.0, e.to_string()));
            Ok(None)
        }
        Err(e) => Err(e),
    }
}

/// A bdem run with no frames, for a case whose bdem side could not run.
pub(crate) fn empty_run(case: &Case) -> BdemRun {
    BdemRun {
        trajectory: Trajectory::default(),
        bonds: Vec::new(),
        rule: case.law.tangential_rotation,
        models_part_at: None,
    }
}

/// The result of a case that could not be compared: one failed check with the message.
pub(crate) fn failed_result(case: &Case, bdem: BdemRun, secs: f64, message: String) -> CaseResult {
    let mut comparison = CaseComparison::default();
    comparison.checks.push(Check::failed(&case.name, format!("run failed: {message}")));
    CaseResult {
        case: case.clone(),
        bdem,
        peer: Trajectory::default(),
        comparison,
        bdem_seconds: secs,
        peer_seconds: None,
    }
}

/// Runs every case in bdem and in LIGGGHTS (work folder `report_dir/<case>`), compares
/// them and writes the report folder. A case whose bdem side cannot be compared (a bond
/// broke) or whose peer run fails gets a failed check; the others still run.
pub fn validate_liggghts(cases: &[Case], lig: &Liggghts, report_dir: &Path) -> Result<Vec<CaseResult>, ValidateError> {
    let mut results = Vec::new();
    for case in cases {
        let Some((bdem, other, secs)) = bdem_side_or_record_failure(case, &mut results)? else {
            continue;
        };
        let dir = report_dir.join(&case.name);
        let r = match lig.run_case(case, &bdem.bonds, &dir) {
            Ok(run) => {
                let comparison = compare_case(case, &bdem, &run.trajectory, LIGGGHTS, other.as_ref());
                CaseResult {
                    case: case.clone(),
                    bdem,
                    peer: run.trajectory,
                    comparison,
                    bdem_seconds: secs,
                    peer_seconds: Some(run.seconds),
                }
            }
            Err(e @ (ValidateError::PeerFailed { .. } | ValidateError::Parse { .. })) => {
                failed_result(case, bdem, secs, e.to_string())
            }
            Err(e) => return Err(e),
        };
        report::write_case(&dir, &r, LIGGGHTS)?;
        results.push(r);
    }
    Ok(results)
}

/// Compares bdem against stored LIGGGHTS outputs (no LIGGGHTS needed). The deck and data
/// file bdem generates now must equal the stored ones byte for byte (otherwise the
/// references are stale: regenerate them); the stored dump is then compared. With a
/// report folder, the report is written there (the stored files copied in).
pub fn compare_with_references(
    cases: &[Case],
    ref_dir: &Path,
    report_dir: Option<&Path>,
) -> Result<Vec<CaseResult>, ValidateError> {
    let mut results = Vec::new();
    for case in cases {
        let Some((bdem, other, secs)) = bdem_side_or_record_failure(case, &mut results)? else {
            continue;
        };
        let dir = ref_dir.join(&case.name);
        let read = |f: &str| std::fs::read_to_string(dir.join(f)).map_err(|e| io_err(&dir.join(f), e));
        let (deck, data) = (read(DECK_FILE)?, read(DATA_FILE)?);
        for (name, stored, now) in [
            (DECK_FILE, &deck, liggghts::deck(case, &bdem.bonds)),
            (DATA_FILE, &data, liggghts::data_file(case, &bdem.bonds)),
        ] {
            if *stored != now {
                return Err(ValidateError::Reference(format!(
                    "{} differs from what bdem generates for case {} now: the references are stale \
                     (run scripts/regenerate-references.sh with LIGGGHTS installed)",
                    dir.join(name).display(),
                    case.name
                )));
            }
        }
        let dump_path = dir.join(DUMP_FILE);
        let dump = read(DUMP_FILE)?;
        let log = read(LOG_FILE).unwrap_or_default();
        let mut peer = liggghts::parse_outputs(case, &dump, &log)
            .map_err(|message| ValidateError::Parse { path: dump_path.display().to_string(), message })?;
        if let Some(l) = log.lines().find(|l| l.contains("ERROR")) {
            peer.stopped = Some(format!("LIGGGHTS stopped: {l}"));
        }
        let comparison = compare_case(case, &bdem, &peer, LIGGGHTS, other.as_ref());
        let r = CaseResult { case: case.clone(), bdem, peer, comparison, bdem_seconds: secs, peer_seconds: None };
        if let Some(rd) = report_dir {
            report::write_stored_case(rd.join(&case.name), &dir, &REFERENCE_FILES, &r, LIGGGHTS)?;
        }
        results.push(r);
    }
    Ok(results)
}

/// sha256 of bytes, lower-case hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// UTC date and time of now, `YYYY-MM-DDTHH:MM:SSZ`.
pub fn utc_now() -> String {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    let (days, rem) = ((secs / 86400) as i64, secs % 86400);
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z", rem / 3600, rem / 60 % 60, rem % 60)
}

/// What the provenance file records about the peer.
#[derive(Clone, Debug)]
pub struct PeerInfo {
    /// The version banner of the binary.
    pub banner: String,
    /// The Debian package version, if the binary comes from one.
    pub package: Option<String>,
    /// Path of the binary.
    pub binary: PathBuf,
}

/// What a peer code's `PROVENANCE.md` says besides the versions, date and hashes
/// (`write_peer_references`): the peer's name, its files, how it was run.
#[derive(Clone, Debug)]
pub struct ProvenanceText<'a> {
    /// The peer's name in the title, e.g. "LIGGGHTS".
    pub peer: &'a str,
    /// The `bdem validate` subcommand, which is also the folder of its cases under
    /// `validation/cases/`, e.g. "liggghts".
    pub subcommand: &'a str,
    /// The files of each case folder, copied from the run folder and hashed.
    pub files: &'a [&'a str],
    /// What a case folder holds (markdown lines).
    pub contents: String,
    /// The test that compares bdem against the folder, e.g. "tests/liggghts_reference.rs".
    pub test: &'a str,
    /// The Debian package the binary comes from.
    pub debian_package: &'a str,
    /// How the peer was run in each case folder (the text after "Command, in each case folder: ").
    pub command: String,
    /// Which case file is what the test compares (the text of the case table's heading note).
    pub compared: &'a str,
}

/// Copies each case's files (`text.files`) from `run_dir/<case>` into `ref_dir/<case>` and
/// writes `ref_dir/PROVENANCE.md` with the peer's version, package, binary and command,
/// the date, bdem's version and commit, and the sha256 of every case file and reference
/// file. Cases not run are left as they are, but their files are listed again.
pub fn write_peer_references(
    results: &[CaseResult],
    run_dir: &Path,
    ref_dir: &Path,
    cases_dir: &Path,
    info: &PeerInfo,
    text: &ProvenanceText,
) -> Result<(), ValidateError> {
    for r in results {
        let (src, dst) = (run_dir.join(&r.case.name), ref_dir.join(&r.case.name));
        std::fs::create_dir_all(&dst).map_err(|e| io_err(&dst, e))?;
        for f in text.files {
            std::fs::copy(src.join(f), dst.join(f)).map_err(|e| io_err(&src.join(f), e))?;
        }
    }
    let mut case_dirs: Vec<String> = std::fs::read_dir(ref_dir)
        .map_err(|e| io_err(ref_dir, e))?
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    case_dirs.sort();
    let (peer, sub) = (text.peer, text.subcommand);
    let mut s = String::new();
    let _ = writeln!(s, "# Provenance of the {peer} reference outputs\n");
    let _ = writeln!(
        s,
        "Written by `bdem validate {sub} --write-references` (`scripts/regenerate-references.sh`); do not edit by hand."
    );
    let _ = writeln!(s, "{}", text.contents);
    let _ = writeln!(s, "`{}` compares bdem against them and checks every sha256 below.\n", text.test);
    let _ = writeln!(s, "- {peer} version: `{}`", info.banner);
    let _ = writeln!(
        s,
        "- Debian package: `{} {}`",
        text.debian_package,
        info.package.as_deref().unwrap_or("(not installed from a Debian package)")
    );
    let _ = writeln!(s, "- Binary: `{}`", info.binary.display());
    let _ = writeln!(s, "- Command, in each case folder: {}", text.command);
    let _ = writeln!(s, "- Date (UTC): {}", utc_now());
    let run: Vec<&str> = results.iter().map(|r| r.case.name.as_str()).collect();
    let _ = writeln!(
        s,
        "- Cases run at that date: {} (a partial run keeps the other folders as they were)",
        run.join(", ")
    );
    let commit = option_env!("BDEM_GIT_COMMIT").filter(|c| !c.is_empty()).unwrap_or("unknown");
    let _ = writeln!(
        s,
        "- bdem: version {}, git commit {commit} (the working tree may have had changes)",
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(s, "\n## Case files (informative: {} what the test compares)\n", text.compared);
    let _ = writeln!(s, "| case file | sha256 |\n|---|---|");
    for c in &case_dirs {
        if let Ok(b) = std::fs::read(cases_dir.join(format!("{c}.toml"))) {
            let _ = writeln!(s, "| `validation/cases/{sub}/{c}.toml` | `{}` |", sha256_hex(&b));
        }
    }
    let _ = writeln!(s, "\n## Files\n");
    let _ = writeln!(s, "| file | sha256 |\n|---|---|");
    for c in &case_dirs {
        for f in text.files {
            let p = ref_dir.join(c).join(f);
            let b = std::fs::read(&p).map_err(|e| io_err(&p, e))?;
            let _ = writeln!(s, "| `{c}/{f}` | `{}` |", sha256_hex(&b));
        }
    }
    std::fs::write(ref_dir.join(PROVENANCE_FILE), s).map_err(|e| io_err(&ref_dir.join(PROVENANCE_FILE), e))
}

/// Copies each case's deck, data file, dump and log from `run_dir/<case>` into
/// `ref_dir/<case>` and writes `ref_dir/PROVENANCE.md` with the versions, the command,
/// the date and the sha256 of every file (`write_peer_references`). Cases not run are
/// left as they are, but their files are listed again.
pub fn write_references(
    results: &[CaseResult],
    run_dir: &Path,
    ref_dir: &Path,
    cases_dir: &Path,
    info: &PeerInfo,
) -> Result<(), ValidateError> {
    let text = ProvenanceText {
        peer: "LIGGGHTS",
        subcommand: "liggghts",
        files: &REFERENCE_FILES,
        contents: format!(
            "Each folder holds, for one case of `validation/cases/liggghts/`, the input deck and data file generated by\n\
             bdem (`{DECK_FILE}`, `{DATA_FILE}`) and LIGGGHTS' outputs (`{DUMP_FILE}`, `{LOG_FILE}`)."
        ),
        test: "tests/liggghts_reference.rs",
        debian_package: liggghts::DEBIAN_PACKAGE,
        command: format!(
            "`liggghts {}` (under `stdbuf -oL -eL` where coreutils has it, so that an ERROR before an MPI abort \
             reaches the captured screen output)",
            liggghts::ARGS.join(" ")
        ),
        compared: "the deck and data file are",
    };
    write_peer_references(results, run_dir, ref_dir, cases_dir, info, &text)
}

/// Checks `ref_dir/PROVENANCE.md`: every file of its `## Files` table exists with the
/// listed sha256, and every file of every case folder is listed. Returns the number of
/// files checked.
pub fn verify_provenance(ref_dir: &Path) -> Result<usize, ValidateError> {
    let p = ref_dir.join(PROVENANCE_FILE);
    let text = std::fs::read_to_string(&p).map_err(|e| io_err(&p, e))?;
    let files = text
        .split("\n## Files\n")
        .nth(1)
        .ok_or_else(|| ValidateError::Reference(format!("{} has no `## Files` table", p.display())))?;
    let mut listed = Vec::new();
    for line in files.lines().filter(|l| l.starts_with("| `")) {
        let cells: Vec<&str> = line.split('|').map(|c| c.trim().trim_matches('`')).collect();
        let (file, hash) = (cells[1], cells[2]);
        let fp = ref_dir.join(file);
        let b = std::fs::read(&fp).map_err(|e| io_err(&fp, e))?;
        if sha256_hex(&b) != hash {
            return Err(ValidateError::Reference(format!(
                "{} does not match its sha256 in {PROVENANCE_FILE}",
                fp.display()
            )));
        }
        listed.push(file.to_string());
    }
    for e in
        std::fs::read_dir(ref_dir).map_err(|e| io_err(ref_dir, e))?.filter_map(|e| e.ok()).filter(|e| e.path().is_dir())
    {
        for f in std::fs::read_dir(e.path()).map_err(|er| io_err(&e.path(), er))?.filter_map(|x| x.ok()) {
            let rel = format!("{}/{}", e.file_name().to_string_lossy(), f.file_name().to_string_lossy());
            if !listed.contains(&rel) {
                return Err(ValidateError::Reference(format!("{rel} is not listed in {PROVENANCE_FILE}")));
            }
        }
    }
    Ok(listed.len())
}

/// The table header block of a report: peer version, binary and date.
pub fn report_header(peer_line: &str) -> String {
    format!("bdem validate: bdem {} against {peer_line}, {}\n", env!("CARGO_PKG_VERSION"), utc_now())
}
