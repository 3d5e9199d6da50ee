//! bdem against the stored LIGGGHTS-PUBLIC 3.8.0 outputs in `reference_inputs/liggghts/`,
//! with no LIGGGHTS installed: the regression guard of the cross-code validation that runs
//! everywhere.
//!
//! Every case of `validation/cases/liggghts/` is run through the library and compared with
//! LIGGGHTS' stored dump by the same comparison code as `bdem validate liggghts`, each
//! check with the tolerance its case file states and justifies (1e-9 relative on forces
//! and velocities for the contact and bond cases). The deck and data file bdem generates
//! now must equal the stored ones byte for byte (else the references are stale), and
//! every stored file must match its sha256 in `PROVENANCE.md`. Beside those references,
//! the deck and data file generated for each two-particle and cluster case are insta
//! snapshots (`tests/snapshots/liggghts_reference__*.snap`, README "Snapshots"), so that a
//! change of the generator shows as a reviewable diff; the granular samples' inputs
//! (30-90 kB each) are checked by the byte comparison with the references only.

use bdem::validate::peer::liggghts::{Liggghts, CASES_DIR, LIGGGHTS, REFERENCES_DIR, REFERENCE_FILES};
use bdem::validate::{compare_stored, find_check, load_cases, report, verify_provenance};
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// PROVENANCE.md lists every stored file with its sha256, and every case has its four
/// files (deck, data, dump, log).
#[test]
fn references_are_complete_and_match_their_sha256() {
    let refs = root().join(REFERENCES_DIR);
    let n = verify_provenance(&refs).expect("provenance");
    let cases = load_cases(&root().join(CASES_DIR), &[]).expect("cases");
    assert_eq!(n, cases.len() * REFERENCE_FILES.len(), "every case has its {} files", REFERENCE_FILES.len());
    let prov = std::fs::read_to_string(refs.join("PROVENANCE.md")).unwrap();
    assert!(prov.contains("LIGGGHTS-PUBLIC 3.8.0"), "the provenance names the LIGGGHTS version");
    assert!(prov.contains("Debian package: `liggghts 3.8.0"), "and the Debian package version");
}

/// Every check of every case passes against the stored LIGGGHTS outputs.
#[test]
fn bdem_matches_the_stored_liggghts_outputs() {
    let cases = load_cases(&root().join(CASES_DIR), &[]).expect("cases");
    let results = compare_stored(&Liggghts, &cases, &root().join(REFERENCES_DIR), None).expect("references");
    let checks: Vec<_> = results.iter().flat_map(|r| r.comparison.checks.iter().cloned()).collect();
    let failed: Vec<_> = checks.iter().filter(|c| !c.pass).cloned().collect();
    assert!(failed.is_empty(), "failed checks:\n{}", report::table(&failed, LIGGGHTS));
    for r in &results {
        let asserted =
            r.comparison.checks.iter().filter(|c| c.criterion != bdem::validate::compare::Criterion::Info).count();
        assert!(asserted > 0, "case {} asserts nothing", r.case.name);
    }
    // The generated inputs of the small cases, as snapshots (the byte comparison with
    // reference_inputs/ above stays the check against what LIGGGHTS ran).
    let mut snapshots = 0;
    for r in results.iter().filter(|r| r.case.sample.is_none()) {
        let name = &r.case.name;
        insta::assert_snapshot!(
            format!("{name}_in_liggghts"),
            bdem::validate::peer::liggghts::deck(&r.case, &r.bdem.bonds)
        );
        insta::assert_snapshot!(
            format!("{name}_data_liggghts"),
            bdem::validate::peer::liggghts::data_file(&r.case, &r.bdem.bonds)
        );
        snapshots += 1;
    }
    assert!(snapshots >= 12, "only {snapshots} cases have snapshots of their inputs");
}

/// The statements, read from the comparison: the orbit with the projection rule
/// matches LIGGGHTS to 1e-9 while keep-norm differs by the closed-form amount (0.37 % at
/// step 150); the pair at 5x the bound stays bounded, the cluster at 5x diverges, both
/// in both codes.
#[test]
fn rotation_rules_and_time_step_statements_hold() {
    let names: Vec<String> = ["orbit", "pair_dt_5x", "cluster_dt_5x"].iter().map(|s| s.to_string()).collect();
    let cases = load_cases(&root().join(CASES_DIR), &names).unwrap();
    let results = compare_stored(&Liggghts, &cases, &root().join(REFERENCES_DIR), None).unwrap();
    let find =
        |case: &str, q: &str| find_check(&results, case, q).unwrap_or_else(|| panic!("{case}: no check `{q}`")).clone();
    let ft = find("orbit", "tangential force");
    assert!(ft.pass && ft.error <= 1e-9, "{}", ft.line());
    let keep = find("orbit", "f_t keep-norm vs");
    assert!(keep.error > 3e-3 && keep.error < 4e-3, "keep-norm differs by ~0.37 %: {}", keep.line());
    let pair = find("pair_dt_5x", "max E/E0");
    assert!(pair.pass && pair.bdem < 23.0 && pair.peer < 23.0, "{}", pair.line());
    let cluster = find("cluster_dt_5x", "max E/E0");
    assert!(cluster.pass && cluster.bdem >= 1e6 && cluster.peer >= 1e6, "{}", cluster.line());
}

/// The granular sample statements of the issue, read from the comparison against the
/// stored outputs: over the first 1000 steps the wall-row sums and the contact virial agree
/// to rounding (<= 1e-12 of their peaks, measured <= 1.6e-15) with every particle still
/// bit-identical at step 1000; to eps = 0.02 the curve (mean over each 1000-step record)
/// is within the 2 % of the peak, the peak and the plateau within 5 %.
#[test]
fn granular_sample_statements_hold() {
    let names: Vec<String> = ["sample_early", "sample_curve"].iter().map(|s| s.to_string()).collect();
    let cases = load_cases(&root().join(CASES_DIR), &names).unwrap();
    let results = compare_stored(&Liggghts, &cases, &root().join(REFERENCES_DIR), None).unwrap();
    let find =
        |case: &str, q: &str| find_check(&results, case, q).unwrap_or_else(|| panic!("{case}: no check `{q}`")).clone();
    for q in ["top row force", "bottom row force", "contact virial"] {
        let c = find("sample_early", q);
        assert!(c.pass && c.error <= 1e-12, "{}", c.line());
    }
    let same = find("sample_early", "max |r_bdem - r_peer|");
    assert!(same.quantity.contains("(750 of 750 bit-equal)") && same.bdem == 0.0, "{}", same.line());
    let curve = find("sample_curve", "sigma_yy(eps), mean over each 1000 steps");
    assert!(curve.pass && curve.error <= 0.02 && curve.quantity.contains("up to eps 0.0201"), "{}", curve.line());
    let peak = find("sample_curve", "peak of the mean sigma_yy");
    assert!(peak.pass && peak.error <= 0.05, "{}", peak.line());
    let plateau = find("sample_curve", "plateau: mean sigma_yy");
    assert!(plateau.pass && plateau.error <= 0.05, "{}", plateau.line());
}

fn bdem(args: &[&str], env: &[(&str, &str)]) -> std::process::Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_bdem"));
    c.args(args).current_dir(root());
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("bdem runs")
}

/// `bdem validate liggghts --references DIR` runs without LIGGGHTS: it prints the table,
/// writes the report folder (both outputs, the decks, the plots) and exits 0.
#[test]
fn cli_compares_against_the_references_and_writes_the_report() {
    let d = tempfile::tempdir().unwrap();
    let rep = d.path().join("rep");
    let o = bdem(
        &[
            "validate",
            "liggghts",
            "head_on",
            "orbit",
            "--references",
            REFERENCES_DIR,
            "--report",
            rep.to_str().unwrap(),
        ],
        &[],
    );
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out}\n{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains("case") && out.contains("tolerance") && out.contains("pass"), "{out}");
    assert!(out.contains("head_on") && out.contains("orbit") && out.contains("0 failed"), "{out}");
    let dir = rep.join("liggghts");
    for f in ["report.txt", "results.csv"] {
        assert!(dir.join(f).metadata().unwrap().len() > 0, "{f}");
    }
    let case = dir.join("head_on");
    for f in [
        "in.liggghts",
        "data.liggghts",
        "dump.liggghts",
        "bdem.csv",
        "liggghts.csv",
        "checks.txt",
        "normal_force_vs_overlap.png",
    ] {
        assert!(case.join(f).metadata().unwrap().len() > 0, "head_on/{f}");
    }
    assert!(dir.join("orbit/tangential_force_rules.png").is_file());
    // The verification record: both cases with their files' sha256, every check of the
    // table, and the counts.
    let rec = std::fs::read_to_string(rep.join("VERIFICATION.md")).unwrap();
    let head_on = std::fs::read(root().join("validation/cases/liggghts/head_on.toml")).unwrap();
    assert!(rec.contains(&format!("| `head_on` | `{}` |", bdem::validate::sha256_hex(&head_on))), "{rec}");
    assert!(rec.contains("stored LIGGGHTS outputs in"), "{rec}");
    let table = std::fs::read_to_string(dir.join("report.txt")).unwrap();
    let checks = table.lines().filter(|l| l.starts_with("head_on ") || l.starts_with("orbit ")).count();
    let rows = rec.lines().filter(|l| l.starts_with("| `head_on` | ") || l.starts_with("| `orbit` | ")).count();
    assert_eq!(rows, checks + 2, "a row per check and per case file:\n{rec}");
    assert!(rec.contains("| LIGGGHTS |"), "{rec}");
}

/// `--closed-forms FILE` adds the test suite's closed-form checks to VERIFICATION.md, and
/// one that failed makes the run fail; a malformed table is refused before any case runs.
#[test]
fn closed_forms_join_the_verification_record() {
    let d = tempfile::tempdir().unwrap();
    let rep = d.path().join("rep");
    let cf = d.path().join("closed-forms.csv");
    let run = |cf_text: &str| {
        std::fs::write(&cf, cf_text).unwrap();
        bdem(
            &[
                "validate",
                "--closed-forms",
                cf.to_str().unwrap(),
                "--report",
                rep.to_str().unwrap(),
                "liggghts",
                "head_on",
                "--references",
                REFERENCES_DIR,
            ],
            &[],
        )
    };
    let o = run("\"analytic::period\",\"period, T = 2 pi sqrt(m / k)\",1.0001e0,1e0,1e-4,1e-3\n");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rec = std::fs::read_to_string(rep.join("VERIFICATION.md")).unwrap();
    assert!(rec.contains("| closed forms | 1 | 1 |"), "{rec}");
    assert!(rec.contains("| `analytic::period` | period, T = 2 pi sqrt(m / k) |"), "{rec}");
    let o = run("\"analytic::period\",\"period\",1.1e0,1e0,1e-1,1e-3\n");
    assert!(!o.status.success(), "a failed closed form fails the run");
    let rec = std::fs::read_to_string(rep.join("VERIFICATION.md")).unwrap();
    assert!(rec.contains("| closed forms | 1 | 0 |"), "{rec}");
    let o = run("not,a,closed,form\n");
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("line 1"), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A missing LIGGGHTS binary is a clear error (exit 2, the install hint), never a skip;
/// with CI set the message says it is a failure there.
#[test]
fn missing_liggghts_binary_is_an_error() {
    let d = tempfile::tempdir().unwrap();
    let rep = d.path().join("rep");
    let args =
        ["validate", "liggghts", "head_on", "--liggghts", "/nonexistent/liggghts", "--report", rep.to_str().unwrap()];
    let o = bdem(&args, &[]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("LIGGGHTS binary `/nonexistent/liggghts` not found") && e.contains("apt-get install liggghts"),
        "{e}"
    );
    let o = bdem(&args, &[("CI", "true")]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("CI is set: a missing peer is a failure"));
    assert!(!Path::new(&rep).join("liggghts/head_on/dump.liggghts").exists());
}

/// A case file with an unknown key is refused before anything runs, naming the key.
#[test]
fn bad_case_file_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let src = std::fs::read_to_string(root().join(CASES_DIR).join("head_on.toml")).unwrap();
    let bad = d.path().join("bad.toml");
    std::fs::write(&bad, src.replace("steps = 40", "steps = 40\nstep_count = 3")).unwrap();
    let rep = d.path().join("rep");
    let o = bdem(
        &[
            "validate",
            "liggghts",
            bad.to_str().unwrap(),
            "--references",
            REFERENCES_DIR,
            "--report",
            rep.to_str().unwrap(),
        ],
        &[],
    );
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("unknown field `step_count`"), "{e}");
}

/// The live loop (`validate_live`: inputs written, binary run, outputs parsed, report
/// written), with a stand-in binary that replays the stored dump and log: every check
/// passes, as against the stored outputs, and the inputs it wrote are the stored ones.
#[test]
fn live_loop_with_a_replaying_binary_matches_the_references() {
    use bdem::validate::peer::Peer;
    let d = tempfile::tempdir().unwrap();
    let refs = root().join(REFERENCES_DIR);
    let fake = d.path().join("liggghts");
    std::fs::write(
        &fake,
        format!(
            "#!/bin/sh\ncase \"$*\" in *\" -h\"*) echo 'LIGGGHTS (stand-in)'; exit 0;; esac\n\
             c=$(basename \"$PWD\"); cp '{0}'/$c/dump.liggghts '{0}'/$c/log.liggghts .\n",
            refs.display()
        ),
    )
    .unwrap();
    std::fs::set_permissions(&fake, std::os::unix::fs::PermissionsExt::from_mode(0o755)).unwrap();
    let binary = Liggghts.find(Some(&fake)).unwrap();
    assert_eq!(Liggghts.version(&binary).unwrap(), "LIGGGHTS (stand-in)");
    let names: Vec<String> = ["head_on", "orbit", "bond_oscillation"].iter().map(|s| s.to_string()).collect();
    let cases = load_cases(&root().join(CASES_DIR), &names).unwrap();
    let work = d.path().join("work");
    let results = bdem::validate::validate_live(&Liggghts, &binary, &cases, &work).unwrap();
    let stored = compare_stored(&Liggghts, &cases, &refs, None).unwrap();
    assert_eq!(results.len(), 3);
    for (live, st) in results.iter().zip(&stored) {
        assert!(live.passed() && live.peer_seconds.is_some(), "{}", report::table(&live.comparison.checks, LIGGGHTS));
        let lines = |r: &bdem::validate::CaseResult| r.comparison.checks.iter().map(|c| c.line()).collect::<Vec<_>>();
        assert_eq!(lines(live), lines(st), "{}", live.case.name);
        for f in ["in.liggghts", "data.liggghts"] {
            let (a, b) = (work.join(&live.case.name).join(f), refs.join(&live.case.name).join(f));
            assert_eq!(std::fs::read(a).unwrap(), std::fs::read(b).unwrap(), "{}/{f}", live.case.name);
        }
        assert!(work.join(&live.case.name).join("checks.txt").is_file());
    }
}
