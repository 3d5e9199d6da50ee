//! bdem against a live YADE run: every case of `validation/cases/yade/` is written as a
//! YADE script, run with the installed `yade` (Debian's 2023.02a, `yade -j1 -n -x`) and
//! compared with bdem, each check with its case's tolerance.
//!
//! Without the binary: with env CI set the test fails (CI installs it, `.ci/run`); locally
//! it prints why it did not run and passes. The cases not marked `slow` (six two-particle
//! cases, the bonded samples without breakage and the time-step cases) take about 30 s
//! (YADE's start-up is about 1.5 s of each); the slow ones run with `--ignored`.

#[path = "common/skip.rs"]
mod skip;

use bdem::validate::peer::yade::{parse_output, Yade, CASES_DIR, OUTPUT_FILE, REFERENCES_DIR, SCRIPT_FILE, YADE};
use bdem::validate::peer::Peer;
use bdem::validate::{load_cases, report, validate_live, yade_sample};
use std::path::PathBuf;

/// Every case not marked `slow` passes against YADE run now; the generated scripts equal the stored
/// references, and the live outputs equal the stored ones to 1e-12 of each series' peak
/// (the same binary gives the same digits; another build of 2023.02a may round
/// differently, but not by more than that).
#[test]
fn bdem_matches_yade_run_now() {
    run_live(false);
}

/// The long cases (`slow = true`: the bonded samples with breakage, 150000 steps, about
/// two minutes in all): every check passes against YADE run now, and the live outputs
/// equal the stored ones. `cargo test --release --test yade_live -- --ignored`.
#[test]
#[ignore]
fn bdem_matches_yade_run_now_long_cases() {
    run_live(true);
}

fn run_live(slow: bool) {
    let yade = match Yade.find(None) {
        Ok(y) => y,
        Err(e) if std::env::var_os("CI").is_some() => {
            panic!("{e} (CI is set: a missing YADE is a failure, never a skip)")
        }
        Err(e) => {
            println!("{e}");
            return skip::skip("yade not installed");
        }
    };
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let cases: Vec<_> =
        load_cases(&root.join(CASES_DIR), &[]).expect("cases").into_iter().filter(|c| c.slow == slow).collect();
    let work = tempfile::tempdir().unwrap();
    let t0 = std::time::Instant::now();
    let results = validate_live(&Yade, &yade, &cases, work.path()).expect("validation runs");
    eprintln!("{} cases in bdem and YADE in {:.1} s", results.len(), t0.elapsed().as_secs_f64());
    let checks: Vec<_> = results.iter().flat_map(|r| r.comparison.checks.iter().cloned()).collect();
    let failed: Vec<_> = checks.iter().filter(|c| !c.pass).cloned().collect();
    assert!(failed.is_empty(), "failed checks:\n{}", report::table(&failed, YADE));

    let refs = root.join(REFERENCES_DIR);
    for case in &cases {
        let (live, stored) = (work.path().join(&case.name), refs.join(&case.name));
        assert_eq!(
            std::fs::read(live.join(SCRIPT_FILE)).unwrap(),
            std::fs::read(stored.join(SCRIPT_FILE)).unwrap(),
            "{}/{SCRIPT_FILE} is stale",
            case.name
        );
        if case.bonded_sample.is_some() {
            // Bonded samples: every series (wall rows, stress sum, energy, bonds) to 1e-12 of
            // its peak; the last column (wall time) is not compared.
            let a = bdem::validate::peer::yade::parse_bonded_output(
                &std::fs::read_to_string(live.join(OUTPUT_FILE)).unwrap(),
            )
            .unwrap();
            let b = bdem::validate::peer::yade::parse_bonded_output(
                &std::fs::read_to_string(stored.join(OUTPUT_FILE)).unwrap(),
            )
            .unwrap();
            assert_eq!(a.frames.len(), b.frames.len(), "{}: frame count", case.name);
            for q in 0..yade_sample::SERIES.len() - 1 {
                let peak = b.frames.iter().map(|f| f.series[q].abs()).fold(0.0, f64::max);
                let worst =
                    a.frames.iter().zip(&b.frames).map(|(x, y)| (x.series[q] - y.series[q]).abs()).fold(0.0, f64::max);
                assert!(
                    worst <= 1e-12 * peak,
                    "{}: live {} differs from the stored one by {worst:e} (peak {peak:e})",
                    case.name,
                    yade_sample::SERIES[q]
                );
            }
            continue;
        }
        let n = case.particles.len();
        let a = parse_output(&std::fs::read_to_string(live.join(OUTPUT_FILE)).unwrap(), n).unwrap();
        let b = parse_output(&std::fs::read_to_string(stored.join(OUTPUT_FILE)).unwrap(), n).unwrap();
        assert_eq!(a.breaks, b.breaks, "{}: breaks", case.name);
        let (a, b) = (a.trajectory, b.trajectory);
        assert_eq!(a.frames.len(), b.frames.len(), "{}: frame count", case.name);
        for p in 0..n {
            for (name, get) in [("x", 0), ("v", 1), ("f", 2)] {
                let pick = |f: &bdem::validate::Frame| [f.pos[p], f.vel[p], f.force[p]][get];
                let peak = b.frames.iter().map(|f| pick(f).norm()).fold(0.0, f64::max);
                let worst = a.frames.iter().zip(&b.frames).map(|(x, y)| (pick(x) - pick(y)).norm()).fold(0.0, f64::max);
                assert!(
                    worst <= 1e-12 * peak,
                    "{}: live {name} of particle {p} differs from the stored one by {worst:e} (peak {peak:e})",
                    case.name
                );
            }
        }
    }
}
