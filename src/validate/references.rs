//! Stored peer outputs and their provenance, the same for every peer: a reference folder
//! (`reference_inputs/<peer>/`) holds one folder per case with the peer's input files as
//! bdem generated them and the peer's outputs, and `PROVENANCE.md` (the peer's version and
//! package, the command, the date, bdem's version and commit, the sha256 of every case
//! file and stored file). [`write_peer_references`] writes a folder after a live run,
//! [`verify_provenance`] checks every sha256 and [`check_stored_input`] that an input bdem
//! generates now is the stored one (else the references are stale).

use super::error::{io_err, ValidateError};
use super::result::CaseResult;
use sha2::{Digest, Sha256};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Name of the provenance file of a reference folder.
pub const PROVENANCE_FILE: &str = "PROVENANCE.md";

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

/// Checks that the stored input `file` of a case folder `dir` is `now`, what bdem generates
/// for the case now: otherwise the references are stale (`peer`: the peer's name,
/// `subcommand`: its `bdem validate` subcommand, for the hint).
pub fn check_stored_input(
    dir: &Path,
    file: &str,
    now: &str,
    case: &str,
    peer: &str,
    subcommand: &str,
) -> Result<(), ValidateError> {
    let path = dir.join(file);
    let stored = std::fs::read_to_string(&path).map_err(|e| io_err(&path, e))?;
    if stored != now {
        return Err(ValidateError::Reference(format!(
            "{} differs from what bdem generates for case {case} now: the references are stale \
             (run scripts/regenerate-references.sh {subcommand} with {peer} installed)",
            path.display()
        )));
    }
    Ok(())
}
