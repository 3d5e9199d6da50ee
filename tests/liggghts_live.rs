//! bdem against a live LIGGGHTS run: every case of `validation/cases/liggghts/` is written
//! as a LIGGGHTS deck and data file, run with the installed `liggghts` (Debian's
//! LIGGGHTS-PUBLIC 3.8.0) and compared with bdem, each check with its case's tolerance.
//!
//! Without the binary: with env CI set the test fails (CI installs it, `.ci/run`); locally
//! it prints why it did not run and passes. The cases not marked `slow` take about 12 s
//! (the granular sample `sample_early`, 1000 steps of 750 particles, about 1.5 s of it);
//! the slow one (`sample_curve`, 127000 steps, about 13 s in both codes) runs with
//! `cargo test --release --test liggghts_live -- --ignored`.

#[path = "common/skip.rs"]
mod skip;

use bdem::validate::peer::liggghts::{
    parse_dump, Liggghts, CASES_DIR, DATA_FILE, DECK_FILE, DUMP_FILE, LIGGGHTS, LOG_FILE, REFERENCES_DIR,
};
use bdem::validate::peer::Peer;
use bdem::validate::sample;
use bdem::validate::{load_cases, report, validate_live};
use std::path::PathBuf;

/// Every case passes against LIGGGHTS run now; the generated decks equal the stored
/// references, and the live dumps equal the stored ones to 1e-12 of each series' peak
/// (the same binary gives the same bytes; a different build of LIGGGHTS 3.8.0 may round
/// differently, but not by more than that).
#[test]
fn bdem_matches_liggghts_run_now() {
    run_live(false);
}

/// The long cases (`slow = true`: the granular sample's stress-strain curve to eps = 0.02):
/// every check passes against LIGGGHTS run now, and the live outputs equal the stored ones.
#[test]
#[ignore]
fn bdem_matches_liggghts_run_now_long_cases() {
    run_live(true);
}

fn run_live(slow: bool) {
    let lig = match Liggghts.find(None) {
        Ok(l) => l,
        Err(e) if std::env::var_os("CI").is_some() => {
            panic!("{e} (CI is set: a missing LIGGGHTS is a failure, never a skip)")
        }
        Err(e) => {
            println!("{e}");
            return skip::skip("liggghts not installed");
        }
    };
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let cases: Vec<_> =
        load_cases(&root.join(CASES_DIR), &[]).expect("cases").into_iter().filter(|c| c.slow == slow).collect();
    let work = tempfile::tempdir().unwrap();
    let t0 = std::time::Instant::now();
    let results = validate_live(&Liggghts, &lig, &cases, work.path()).expect("validation runs");
    eprintln!("{} cases in bdem and LIGGGHTS in {:.1} s", results.len(), t0.elapsed().as_secs_f64());
    let checks: Vec<_> = results.iter().flat_map(|r| r.comparison.checks.iter().cloned()).collect();
    let failed: Vec<_> = checks.iter().filter(|c| !c.pass).cloned().collect();
    assert!(failed.is_empty(), "failed checks:\n{}", report::table(&failed, LIGGGHTS));

    let refs = root.join(REFERENCES_DIR);
    for case in &cases {
        let (live, stored) = (work.path().join(&case.name), refs.join(&case.name));
        for f in [DECK_FILE, DATA_FILE] {
            assert_eq!(
                std::fs::read(live.join(f)).unwrap(),
                std::fs::read(stored.join(f)).unwrap(),
                "{}/{f} is stale",
                case.name
            );
        }
        if case.sample.is_some() {
            // Sample cases: every thermo series (wall rows, virial, energy, mean top force)
            // to 1e-12 of its peak.
            let series = |dir: &std::path::Path| {
                let log = std::fs::read_to_string(dir.join(LOG_FILE)).unwrap();
                bdem::validate::peer::liggghts::parse_sample_outputs(&log, &Default::default()).unwrap()
            };
            let (a, b) = (series(&live), series(&stored));
            assert_eq!(a.frames.len(), b.frames.len(), "{}: record count", case.name);
            for (q, name) in sample::SERIES.iter().enumerate() {
                let peak = b.frames.iter().map(|f| f.series[q].abs()).fold(0.0, f64::max);
                let worst =
                    a.frames.iter().zip(&b.frames).map(|(x, y)| (x.series[q] - y.series[q]).abs()).fold(0.0, f64::max);
                assert!(worst <= 1e-12 * peak, "{}: live {name} differs from the stored one by {worst:e}", case.name);
            }
        }
        let n = case.particles.len();
        let a = parse_dump(&std::fs::read_to_string(live.join(DUMP_FILE)).unwrap(), n).unwrap();
        let b = parse_dump(&std::fs::read_to_string(stored.join(DUMP_FILE)).unwrap(), n).unwrap();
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
