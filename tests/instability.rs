//! Instability detection: a blown-up run is stopped within 100 steps with a non-zero exit
//! code and a message naming the likely cause; in the compression phase the last good
//! state is kept (and saved by the command line).

use bdem::deck::{presets::preset, Deck};
use bdem::output::csv::read_stress_strain;
use bdem::physics::watchdog::Symptom;
use bdem::protocol::{prepare, LoadingPhase, Quiet, RunError, RunOptions};
use bdem::study::results::ResultsTable;
use std::process::Command;

/// 8 x the bound (bonded pairs diverge above 5.1 x): the command stops at the first
/// check (step 100 of settling), exit code 3, naming the time step; no output is written.
#[test]
fn command_stops_a_diverging_run_naming_the_time_step() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("run");
    let o = Command::new(env!("CARGO_BIN_EXE_bdem"))
        .args([
            "run",
            "--preset",
            "small",
            "--quiet",
            "--allow-unstable-dt",
            "--set",
            "time.fraction_of_bound=8",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("unstable at step 100:"), "{e}");
    assert!(e.contains("likely cause: time step above the bound"), "{e}");
    assert!(!out.join("summary.json").exists());
}

/// An instability during compression (time step raised to 10 x the bound after a good
/// preparation) is caught at the first check and returns the last good state: the state
/// of the last record, all finite, before the blow-up.
#[test]
fn compression_instability_keeps_the_last_good_state() {
    let deck = Deck::from_toml(preset("small").unwrap()).unwrap();
    let mut c = LoadingPhase::start(prepare(&deck, &RunOptions::default(), &mut Quiet).unwrap(), &deck).unwrap();
    let good_step = c.system.step;
    c.system.params.dt *= 10.0;
    let err = c.run(&mut Quiet, &mut |_| Ok(true)).unwrap_err();
    match err {
        RunError::Unstable { what, last_good } => {
            assert!(what.step <= good_step + 100, "caught at step {} (started at {good_step})", what.step);
            assert!(matches!(
                what.symptom,
                Symptom::Overlap { .. } | Symptom::Runaway { .. } | Symptom::NonFinite { .. }
            ));
            assert!(what.cause.contains("time step above the bound"), "{what}");
            let g = last_good.expect("compression keeps the last good state");
            assert_eq!(g.system.step, good_step);
            assert!(g.system.particles.pos.iter().all(|p| p.is_finite()));
        }
        other => panic!("expected an instability, got {other}"),
    }
}

/// A quiet overlap beyond the limit during compression (a low `max_overlap_over_r_min`,
/// the time step at its default 0.8 of the bound) is named as the contact law's validity
/// limit, not a blow-up; exit code 3; the curve up to the last good state is written with
/// `stopped_by` in summary.json.
#[test]
fn overlap_limit_in_compression_is_named_and_the_curve_kept() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("run");
    let o = Command::new(env!("CARGO_BIN_EXE_bdem"))
        .args(["run", "--preset", "small", "--quiet", "--set", "watchdog.max_overlap_over_r_min=0.05", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("overlap by"), "{e}");
    assert!(e.contains("not a numerical blow-up"), "{e}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert!(s["stopped_by"].as_str().is_some_and(|t| t.contains("overlap")), "{s}");
    let rows = read_stress_strain(&out).unwrap();
    assert!(rows.len() >= 10, "the curve up to the stop is written: {} rows", rows.len());
}

/// In a study, a run that reaches the contact law's validity limit is a result, not a
/// failure: it is stored complete with `stop = validity_limit` in results.csv (its curve
/// up to the last good record in runs/<id>/), the report says so, and the study exits 0.
#[test]
fn a_study_keeps_a_run_that_reached_the_validity_limit() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("study");
    let o = Command::new(env!("CARGO_BIN_EXE_bdem"))
        .args([
            "study",
            "run",
            "paper",
            "--quiet",
            "--particles",
            "300",
            "--realizations",
            "1",
            "--subset",
            "d_crit=0.07",
            "--subset",
            "k_t=1",
            "--subset",
            "mu=0.5",
            "--set",
            "watchdog.max_overlap_over_r_min=0.05",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{e}");
    let t = ResultsTable::read(&out.join("results.csv")).unwrap();
    assert_eq!(t.rows.len(), 1, "{t:?}");
    let row = &t.rows[0];
    assert_eq!(row.stop, "validity_limit", "{row:?}");
    let eps = row.final_eps_yy;
    assert!(eps > 0.0 && eps < 0.1, "stopped inside the test: {eps}");
    let id = row.run_id.as_str();
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("runs").join(id).join("summary.json")).unwrap())
            .unwrap();
    assert!(s["stopped_by"].as_str().is_some_and(|t| t.contains("not a numerical blow-up")), "{s}");
    assert!(!out.join("runs").join(id).join("failed.json").exists());
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("validity limit"), "{report}");
    let st = Command::new(env!("CARGO_BIN_EXE_bdem")).args(["study", "status"]).arg(&out).output().unwrap();
    let st = String::from_utf8_lossy(&st.stdout);
    assert!(st.contains(&format!("validity limit: {id} (complete")), "{st}");
}
