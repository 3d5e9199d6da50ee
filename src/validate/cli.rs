//! `bdem validate`: the subcommand's arguments (clap) and what it prints; the work is the
//! driver's ([`super::driver`]: the cases, the live runs or the stored outputs, the
//! report) and the verification record's ([`super::verification`]).

use crate::cli::exit::Ending;
use anyhow::Result;
use clap::{Args, Subcommand};
use std::path::PathBuf;

/// `bdem validate [PEER]`: bdem against its peer codes on the cases of `validation/cases/`.
#[derive(Args)]
pub struct ValidateArgs {
    /// One peer (default: every peer, each with all its cases).
    #[command(subcommand)]
    pub peer: Option<PeerCommand>,
    /// Report folder (each peer writes into DIR/PEER/; DIR/VERIFICATION.md records every
    /// check of the run).
    #[arg(long, global = true, value_name = "DIR", default_value = "out/validate")]
    pub report: PathBuf,
    /// The closed-form table the test suite writes (`scripts/test.sh`, BDEM_CLOSED_FORMS), to
    /// include in VERIFICATION.md.
    #[arg(long, global = true, value_name = "FILE")]
    pub closed_forms: Option<PathBuf>,
}

/// The peer codes.
#[derive(Subcommand)]
pub enum PeerCommand {
    /// LIGGGHTS-PUBLIC 3.8.0 (Debian `liggghts`): the cases of validation/cases/liggghts/.
    Liggghts(LiggghtsArgs),
    /// YADE 2023.02a (Debian `yade`): the cases of validation/cases/yade/.
    Yade(YadeArgs),
}

/// `bdem validate yade`.
#[derive(Args)]
pub struct YadeArgs {
    /// Cases to run: names in the cases folder or paths to .toml files (default: all).
    pub cases: Vec<String>,
    /// Folder of the case files.
    #[arg(long, value_name = "DIR", default_value = crate::validate::peer::yade::CASES_DIR)]
    pub cases_dir: PathBuf,
    /// The YADE binary (default: env BDEM_YADE, else `yade` on PATH).
    #[arg(long, value_name = "PATH")]
    pub yade: Option<PathBuf>,
    /// After the run, store each case's script, output and log in DIR with
    /// PROVENANCE.md (what scripts/regenerate-references.sh does).
    #[arg(long, value_name = "DIR")]
    pub write_references: Option<PathBuf>,
    /// Compare against the stored outputs in DIR instead of running YADE.
    #[arg(long, value_name = "DIR", conflicts_with = "write_references")]
    pub references: Option<PathBuf>,
}

impl Default for YadeArgs {
    fn default() -> Self {
        YadeArgs {
            cases: Vec::new(),
            cases_dir: crate::validate::peer::yade::CASES_DIR.into(),
            yade: None,
            write_references: None,
            references: None,
        }
    }
}

/// `bdem validate liggghts`.
#[derive(Args, Default)]
pub struct LiggghtsArgs {
    /// Cases to run: names in the cases folder or paths to .toml files (default: all).
    pub cases: Vec<String>,
    /// Folder of the case files.
    #[arg(long, value_name = "DIR", default_value = crate::validate::peer::liggghts::CASES_DIR)]
    pub cases_dir: PathBuf,
    /// The LIGGGHTS binary (default: env BDEM_LIGGGHTS, else `liggghts` on PATH).
    #[arg(long, value_name = "PATH")]
    pub liggghts: Option<PathBuf>,
    /// After the run, store each case's deck, data file, dump and log in DIR with
    /// PROVENANCE.md (what scripts/regenerate-references.sh does).
    #[arg(long, value_name = "DIR")]
    pub write_references: Option<PathBuf>,
    /// Compare against the stored outputs in DIR instead of running LIGGGHTS.
    #[arg(long, value_name = "DIR", conflicts_with = "write_references")]
    pub references: Option<PathBuf>,
}

/// What `bdem validate <peer>` is given, the same for every peer.
struct PeerArgs<'a> {
    cases: &'a [String],
    cases_dir: &'a std::path::Path,
    binary: Option<&'a std::path::Path>,
    write_references: Option<&'a std::path::Path>,
    references: Option<&'a std::path::Path>,
}

impl<'a> From<&'a LiggghtsArgs> for PeerArgs<'a> {
    fn from(a: &'a LiggghtsArgs) -> Self {
        PeerArgs {
            cases: &a.cases,
            cases_dir: &a.cases_dir,
            binary: a.liggghts.as_deref(),
            write_references: a.write_references.as_deref(),
            references: a.references.as_deref(),
        }
    }
}

impl<'a> From<&'a YadeArgs> for PeerArgs<'a> {
    fn from(a: &'a YadeArgs) -> Self {
        PeerArgs {
            cases: &a.cases,
            cases_dir: &a.cases_dir,
            binary: a.yade.as_deref(),
            write_references: a.write_references.as_deref(),
            references: a.references.as_deref(),
        }
    }
}

/// The cases folder to read: `dir` as given when it exists, or is not the peer's default;
/// else the default under the repository the running binary was built in
/// (`ROOT/target/PROFILE/bdem`), so that `bdem validate` works from any folder. Where
/// neither exists, `dir` as given (its refusal says what to do).
fn cases_dir(dir: &std::path::Path, default: &str) -> PathBuf {
    if dir.exists() || dir != std::path::Path::new(default) {
        return dir.to_path_buf();
    }
    let root = std::env::current_exe().ok().and_then(|exe| exe.ancestors().nth(3).map(|r| r.to_path_buf()));
    match root.map(|r| r.join(default)) {
        Some(d) if d.is_dir() => d,
        _ => dir.to_path_buf(),
    }
}

/// `bdem validate <peer>`: Ok(true) when every check passed.
/// One peer's validation: the report folder DIR/<peer>/, the table on stdout; whether
/// every check held, and the peer's part of VERIFICATION.md.
fn cmd_validate_peer(
    peer: &dyn crate::validate::peer::Peer,
    a: PeerArgs,
    report: &std::path::Path,
) -> Result<(bool, crate::validate::PeerRecord)> {
    use crate::validate as v;
    let cases_dir = cases_dir(a.cases_dir, peer.cases_dir());
    let a = PeerArgs { cases_dir: &cases_dir, ..a };
    let cases = v::load_cases(a.cases_dir, a.cases)?;
    let dir = report.join(peer.subcommand());
    let (results, peer_line) = match a.references {
        Some(refs) => {
            let n = v::verify_provenance(refs)?;
            let results = v::compare_stored(peer, &cases, refs, Some(&dir))?;
            (results, format!("stored {} outputs in {} ({n} files, sha256 checked)", peer.name(), refs.display()))
        }
        None => {
            let binary = peer.find(a.binary).map_err(|e| {
                let ci = std::env::var_os("CI").is_some();
                anyhow::anyhow!(
                    "{e}{}",
                    if ci { " (CI is set: a missing peer is a failure, never a skip)" } else { "" }
                )
            })?;
            let banner = peer.version(&binary)?;
            let results = v::validate_live(peer, &binary, &cases, &dir)?;
            if let Some(refs) = a.write_references {
                let info =
                    v::PeerInfo { banner: banner.clone(), package: peer.package_version(), binary: binary.clone() };
                v::write_references(peer, &results, &dir, refs, a.cases_dir, &info)?;
                eprintln!("references written to {}", refs.display());
            }
            (results, format!("{banner} ({})", binary.display()))
        }
    };
    let text = v::report::write_summary(&dir, &results, peer.name(), &v::report_header(&peer_line))?;
    print!("{text}");
    let record = v::PeerRecord::new(peer.name(), &peer_line, a.cases_dir, &results);
    Ok((results.iter().all(|r| r.passed()), record))
}

/// `bdem validate`: every peer asked for, then VERIFICATION.md; [`Ending::Failed`] when a
/// check failed.
pub fn run(a: ValidateArgs) -> Result<Ending> {
    use crate::validate::peer::{
        liggghts::{self, Liggghts},
        yade::Yade,
    };
    // Read first: a bad table is refused before any peer runs.
    let closed = match &a.closed_forms {
        Some(p) => crate::validate::read_closed_forms(p)?,
        None => Vec::new(),
    };
    let parts = match &a.peer {
        Some(PeerCommand::Liggghts(l)) => vec![cmd_validate_peer(&Liggghts, l.into(), &a.report)?],
        Some(PeerCommand::Yade(y)) => vec![cmd_validate_peer(&Yade, y.into(), &a.report)?],
        // Every peer bdem knows (LIGGGHTS, then YADE), each with all its cases.
        None => {
            let all = LiggghtsArgs { cases_dir: liggghts::CASES_DIR.into(), ..Default::default() };
            vec![
                cmd_validate_peer(&Liggghts, (&all).into(), &a.report)?,
                cmd_validate_peer(&Yade, (&YadeArgs::default()).into(), &a.report)?,
            ]
        }
    };
    let ok = parts.iter().all(|(ok, _)| *ok) && closed.iter().all(|c| c.pass());
    let records: Vec<_> = parts.into_iter().map(|(_, r)| r).collect();
    crate::validate::write_verification(&a.report, &records, &closed)?;
    eprintln!("verification record: {}", a.report.join(crate::validate::VERIFICATION_FILE).display());
    Ok(if ok { Ending::Done } else { Ending::Failed })
}
