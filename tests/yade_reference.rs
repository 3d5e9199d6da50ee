//! bdem against the stored YADE 2023.02a outputs in `reference_inputs/yade/`, with no YADE
//! installed: the regression guard of the YADE half of the cross-code validation, which
//! runs everywhere.
//!
//! Every case of `validation/cases/yade/` is run through the library and compared with
//! YADE's stored output by the same comparison code as `bdem validate yade`, each check
//! with the tolerance its case file states and justifies. The script bdem generates now
//! must equal the stored one byte for byte (else the references are stale), and every
//! stored file must match its sha256 in `PROVENANCE.md`. Beside those references, the
//! script generated for each two-particle case is an insta snapshot
//! (`tests/snapshots/yade_reference__*.snap`, README "Snapshots"), so that a change of the
//! generator shows as a reviewable diff; the bonded samples' scripts (130 kB each) are
//! checked by the byte comparison with the references only.

use bdem::validate::compare::Criterion;
use bdem::validate::peer::yade::{Yade, CASES_DIR, REFERENCES_DIR, REFERENCE_FILES, YADE};
use bdem::validate::{compare_stored, find_check, load_cases, report, verify_provenance};
use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// PROVENANCE.md lists every stored file with its sha256, names the YADE and Debian
/// package versions, and every case has its three files (script, output, log).
#[test]
fn yade_references_are_complete_and_match_their_sha256() {
    let refs = root().join(REFERENCES_DIR);
    let n = verify_provenance(&refs).expect("provenance");
    let cases = load_cases(&root().join(CASES_DIR), &[]).expect("cases");
    assert_eq!(n, cases.len() * REFERENCE_FILES.len(), "every case has its {} files", REFERENCE_FILES.len());
    let prov = std::fs::read_to_string(refs.join("PROVENANCE.md")).unwrap();
    assert!(prov.contains("Yade version: 2023.02a"), "the provenance names the YADE version");
    assert!(prov.contains("Debian package: `yade 2023.02a"), "and the Debian package version");
}

/// Every check of every case passes against the stored YADE outputs, and every case
/// asserts something.
#[test]
fn bdem_matches_the_stored_yade_outputs() {
    let cases = load_cases(&root().join(CASES_DIR), &[]).expect("cases");
    let results = compare_stored(&Yade, &cases, &root().join(REFERENCES_DIR), None).expect("references");
    let checks: Vec<_> = results.iter().flat_map(|r| r.comparison.checks.iter().cloned()).collect();
    let failed: Vec<_> = checks.iter().filter(|c| !c.pass).cloned().collect();
    assert!(failed.is_empty(), "failed checks:\n{}", report::table(&failed, YADE));
    for r in &results {
        let asserted = r.comparison.checks.iter().filter(|c| c.criterion != Criterion::Info).count();
        assert!(asserted > 0, "case {} asserts nothing", r.case.name);
    }
    // The generated scripts of the two-particle cases, as snapshots (the byte comparison
    // with reference_inputs/ above stays the check against what YADE ran).
    let mut snapshots = 0;
    for r in results.iter().filter(|r| r.case.bonded_sample.is_none()) {
        let name = &r.case.name;
        insta::assert_snapshot!(
            format!("{name}_script_py"),
            bdem::validate::peer::yade::script(&r.case, &r.bdem.bonds)
        );
        snapshots += 1;
    }
    assert!(snapshots >= 6, "only {snapshots} cases have snapshots of their scripts");
}

/// The statements, read from the comparison: the tension cases break on the same
/// step (401 from the overlap, 101 from the gap) with forces within 1e-9; the shear case
/// breaks in shear on step 1001 in both codes, its force differs by less than the
/// first-order rotation bound (8.1e-9 <= 1e-8), and it slides afterwards.
#[test]
fn break_steps_and_rotation_bound_hold() {
    let names: Vec<String> =
        ["bond_tension_overlap", "bond_tension_gap", "bond_shear"].iter().map(|s| s.to_string()).collect();
    let cases = load_cases(&root().join(CASES_DIR), &names).unwrap();
    let results = compare_stored(&Yade, &cases, &root().join(REFERENCES_DIR), None).unwrap();
    let find =
        |case: &str, q: &str| find_check(&results, case, q).unwrap_or_else(|| panic!("{case}: no check `{q}`")).clone();
    for (case, step) in [("bond_tension_overlap", 401.0), ("bond_tension_gap", 101.0), ("bond_shear", 1001.0)] {
        let b = find(case, "break step");
        assert!(b.pass && b.bdem == step && b.peer == step, "{}", b.line());
        let f = find(case, "force p1");
        assert!(f.pass && f.error <= 1e-8, "{}", f.line());
    }
    let mode = find("bond_shear", "break mode");
    assert!(mode.bdem == 2.0 && mode.peer == 2.0, "shear break: {}", mode.line());
    let ft = find("bond_shear", "tangential force");
    let bound = find("bond_shear", "YADE rotation bound");
    // bound.bdem = sum theta^2/2 over the tolerance 1e-8.
    assert!(bound.pass && ft.error <= bound.bdem * 1e-8, "{} / {}", ft.line(), bound.line());
    let tension = find("bond_tension_overlap", "normal force");
    assert!(tension.error <= 1e-9, "{}", tension.line());
}

/// `bdem validate yade --references DIR` runs without YADE: it prints the table, writes
/// the report folder (both outputs, the scripts, the plots) and exits 0.
#[test]
fn cli_compares_against_the_yade_references_and_writes_the_report() {
    let d = tempfile::tempdir().unwrap();
    let rep = d.path().join("rep");
    let o = Command::new(env!("CARGO_BIN_EXE_bdem"))
        .args([
            "validate",
            "yade",
            "bond_tension_gap",
            "--references",
            REFERENCES_DIR,
            "--report",
            rep.to_str().unwrap(),
        ])
        .current_dir(root())
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out}\n{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains("bond_tension_gap") && out.contains("0 failed") && out.contains("YADE"), "{out}");
    let case = rep.join("yade/bond_tension_gap");
    for f in ["script.py", "yade_out.txt", "bdem.csv", "yade.csv", "checks.txt", "normal_force_vs_overlap.png"] {
        assert!(case.join(f).metadata().unwrap().len() > 0, "bond_tension_gap/{f}");
    }
    assert!(rep.join("yade/report.txt").is_file());
}

/// A missing YADE binary is a clear error (exit 2, the install hint), never a skip.
#[test]
fn missing_yade_binary_is_an_error() {
    let d = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_bdem"))
        .args(["validate", "yade", "oblique", "--yade", "/nonexistent/yade", "--report", d.path().to_str().unwrap()])
        .current_dir(root())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("YADE binary `/nonexistent/yade` not found") && e.contains("apt-get install"), "{e}");
}

/// The bonded-sample statements of the issue, read from the comparison with the stored
/// YADE outputs: without breakage the wall-row forces and the contact stress sum agree to
/// 1e-6 over the first 1000 steps (confined and unconfined); with breakage the curves
/// agree within 2 % before the peak, sigma_c and E within 5 % and the broken bonds within
/// 5 % (confined and unconfined); at bdem's bound both codes stay bounded, at 3.3 x both
/// diverge.
#[test]
fn bonded_sample_statements_hold() {
    let names: Vec<String> = [
        "sample_elastic_confined",
        "sample_elastic_unconfined",
        "sample_break_confined",
        "sample_break_unconfined",
        "sample_dt_1x",
        "sample_dt_3p3x",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let cases = load_cases(&root().join(CASES_DIR), &names).unwrap();
    let results = compare_stored(&Yade, &cases, &root().join(REFERENCES_DIR), None).unwrap();
    let checks = |case: &str, q: &str| -> Vec<bdem::validate::compare::Check> {
        let r = results.iter().find(|r| r.case.name == case).unwrap();
        let v: Vec<_> = r.comparison.checks.iter().filter(|c| c.quantity.starts_with(q)).cloned().collect();
        assert!(!v.is_empty(), "{case}: no check `{q}`");
        v
    };
    for case in ["sample_elastic_confined", "sample_elastic_unconfined"] {
        for q in ["bottom row force", "contact stress sum pair_virial"] {
            for c in checks(case, q) {
                assert!(c.pass && c.error <= 1e-6, "{}", c.line());
            }
        }
    }
    for case in ["sample_break_confined", "sample_break_unconfined"] {
        for (q, tol) in [("sigma_yy(eps)", 0.02), ("sigma_c", 0.05), ("E (fit", 0.05), ("broken bonds", 0.05)] {
            for c in checks(case, q) {
                assert!(c.pass && c.error <= tol, "{}", c.line());
            }
        }
        let end = checks(case, "broken bonds at the end");
        assert!(end[0].peer > 0.0, "{case}: bonds break in YADE: {}", end[0].line());
    }
    let bounded = &checks("sample_dt_1x", "max E_k")[0];
    assert!(bounded.pass && bounded.bdem <= 1.2 && bounded.peer <= 1.2, "{}", bounded.line());
    let diverged = &checks("sample_dt_3p3x", "max E_k")[0];
    assert!(diverged.pass && diverged.bdem >= 10.0 && diverged.peer >= 10.0, "{}", diverged.line());
}

/// The live loop (`validate_live`) with a stand-in binary that replays the stored output
/// and log: every check passes, as against the stored outputs (a pair with a break and a
/// bonded sample), and the scripts it wrote are the stored ones.
#[test]
fn live_loop_with_a_replaying_binary_matches_the_references() {
    use bdem::validate::peer::Peer;
    let d = tempfile::tempdir().unwrap();
    let refs = root().join(REFERENCES_DIR);
    let fake = d.path().join("yade");
    std::fs::write(
        &fake,
        format!(
            "#!/bin/sh\ncase \"$*\" in *--version*) echo 'Yade version: stand-in'; exit 0;; esac\n\
             c=$(basename \"$PWD\"); cp '{0}'/$c/yade_out.txt .; cat '{0}'/$c/log.yade\n",
            refs.display()
        ),
    )
    .unwrap();
    std::fs::set_permissions(&fake, std::os::unix::fs::PermissionsExt::from_mode(0o755)).unwrap();
    let binary = Yade.find(Some(&fake)).unwrap();
    assert_eq!(Yade.version(&binary).unwrap(), "Yade version: stand-in");
    let names: Vec<String> = ["bond_shear", "sample_elastic_confined"].iter().map(|s| s.to_string()).collect();
    let cases = load_cases(&root().join(CASES_DIR), &names).unwrap();
    let work = d.path().join("work");
    let results = bdem::validate::validate_live(&Yade, &binary, &cases, &work).unwrap();
    let stored = compare_stored(&Yade, &cases, &refs, None).unwrap();
    assert_eq!(results.len(), 2);
    for (live, st) in results.iter().zip(&stored) {
        assert!(live.passed() && live.peer_seconds.is_some(), "{}", report::table(&live.comparison.checks, YADE));
        let lines = |r: &bdem::validate::CaseResult| r.comparison.checks.iter().map(|c| c.line()).collect::<Vec<_>>();
        assert_eq!(lines(live), lines(st), "{}", live.case.name);
        let (a, b) = (work.join(&live.case.name).join("script.py"), refs.join(&live.case.name).join("script.py"));
        assert_eq!(std::fs::read(a).unwrap(), std::fs::read(b).unwrap(), "{}/script.py", live.case.name);
        assert_eq!(
            std::fs::read(work.join(&live.case.name).join("log.yade")).unwrap(),
            std::fs::read(refs.join(&live.case.name).join("log.yade")).unwrap()
        );
    }
    assert!(work.join("sample_elastic_confined/yade_series.csv").is_file(), "the bonded sample's series table");
}
