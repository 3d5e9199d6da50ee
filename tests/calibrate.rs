//! `bdem calibrate` on real runs: a twin experiment at small size, the resume of a
//! folder that lost a run, and the command line's refusals.
//!
//! The twin experiment: 200-particle samples of the paper preset (unconfined, mu = 0.1;
//! about 1 s per run on one core), d_crit / R_max = 0.04 and k_t / k_r = 0.5 chosen as
//! the truth; their sigma_c and E (mean over realizations 1 and 2) become the targets,
//! with a 2 % tolerance; the calibration starts from its own Latin hypercube over
//! d_crit in [0.01, 0.07] and k_t in [0.1, 1] (log), which does not hold the truth, and
//! must end met within its budget of 48 runs, with the recovered point's own stored runs
//! (read back from their summary.json) meeting both targets within 2 %. The tolerance is
//! far below the scatter of one run about the mean at this size (measured: sd 76 % of
//! sigma_c and 16 % of E between the truth's two realizations), so meeting it is
//! "within the realization scatter" of the truth; it is tight so that the Latin
//! hypercube alone does not meet it by chance (with 5 % it did, at batch 0) and the
//! surrogate loop is what finds the point.

use bdem::calibrate::cli::calibrate_into;
use bdem::calibrate::driver::Status;
use bdem::calibrate::engine::{Evaluator, PlannedRun, StudyEvaluator};
use bdem::calibrate::quantity::{Quantity, Target};
use bdem::calibrate::spec::CalibSpec;
use bdem::study::runner::StudyBackend;
use std::process::Command;
use std::sync::Mutex;

const TRUTH: [f64; 2] = [0.04, 0.5];
const TOLERANCE: f64 = 0.02;

/// The embedded example (`bdem calibrate example`: its free parameters, bounds, design
/// and seeds) at this test's size, realizations, budget and design seed, with the
/// preset's early stop, and targets in Pa: the calibration file is written once, in the
/// library.
fn twin_spec(sigma_pa: f64, e_pa: f64) -> CalibSpec {
    let mut s = CalibSpec::load("example").unwrap();
    s.name = "twin".into();
    s.description = "the twin experiment of tests/calibrate.rs".into();
    s.realizations = 2;
    s.budget_runs = 48;
    s.seed = 11;
    s.base.set = ["sample.n_particles=200", "sample.box_width_m=281.7e-6", "sample.box_height_m=563.5e-6"]
        .map(String::from)
        .into();
    s.fixed = toml::from_str("contact.mu = 0.1").unwrap();
    s.targets = vec![
        Target::scalar(Quantity::SigmaCPa, sigma_pa, "Pa", TOLERANCE),
        Target::scalar(Quantity::YoungsModulusPa, e_pa, "Pa", TOLERANCE),
    ];
    s.validate().unwrap();
    s
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    (m, (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt())
}

#[test]
fn twin_experiment_recovers_parameters_meeting_the_targets() {
    let eval = StudyEvaluator { backend: StudyBackend::Cpu { threads: 2 }, strains: Vec::new() };
    // The truth: its runs through the same evaluator.
    let probe = twin_spec(1e8, 1e10);
    let fixed = probe.fixed_table().unwrap();
    let runs: Vec<PlannedRun> = (1..=2)
        .map(|r| PlannedRun {
            id: format!("truth-r{r}"),
            deck: probe.deck_at(&fixed, &TRUTH, probe.seed_of(r)).unwrap(),
            checkpoint: None,
        })
        .collect();
    let got: Mutex<Vec<(String, f64, f64)>> = Mutex::new(Vec::new());
    eval.run(&runs, &|r, o| {
        let o = o.unwrap();
        got.lock().unwrap().push((r.id.clone(), o.values["sigma_c_pa"], o.values["youngs_modulus_pa"]));
    })
    .unwrap();
    let mut got = got.into_inner().unwrap();
    got.sort_by(|a, b| a.0.cmp(&b.0));
    let (s, s_sd) = mean_sd(&got.iter().map(|g| g.1).collect::<Vec<_>>());
    let (e, e_sd) = mean_sd(&got.iter().map(|g| g.2).collect::<Vec<_>>());
    eprintln!(
        "truth {TRUTH:?}: sigma_c = {:.4e} Pa (sd {:.1} %), E = {:.4e} Pa (sd {:.1} %)",
        s,
        100.0 * s_sd / s,
        e,
        100.0 * e_sd / e
    );

    let spec = twin_spec(s, e);
    let tmp = tempfile::tempdir().unwrap();
    let t0 = std::time::Instant::now();
    let cal = calibrate_into(&spec, tmp.path(), &eval, &|l| eprintln!("{l}")).unwrap();
    let a = cal.answer.as_ref().unwrap();
    eprintln!("{} ({:.0} s, {} runs)", a.statement, t0.elapsed().as_secs_f64(), cal.runs_spent);
    assert_eq!(a.status, Status::Met, "{}", a.statement);
    assert!(cal.runs_spent <= 48);
    // The recovered point's own runs, from their files.
    let mut sig = Vec::new();
    let mut ee = Vec::new();
    for id in &a.point.runs {
        let text = std::fs::read_to_string(tmp.path().join("runs").join(id).join("summary.json")).unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        sig.push(v["sigma_c_pa"].as_f64().unwrap());
        ee.push(v["youngs_modulus_pa"].as_f64().unwrap());
    }
    let (ms, _) = mean_sd(&sig);
    let (me, _) = mean_sd(&ee);
    eprintln!(
        "recovered {:?}: sigma_c {:+.2} %, E {:+.2} % (one run's scatter at the truth: {:.1} %, {:.1} %)",
        a.point.x,
        100.0 * (ms / s - 1.0),
        100.0 * (me / e - 1.0),
        100.0 * s_sd / s,
        100.0 * e_sd / e
    );
    assert!((ms / s - 1.0).abs() <= TOLERANCE && (me / e - 1.0).abs() <= TOLERANCE);
    for f in ["calibration.json", "report.md", "figures/convergence.png", "figures/family.png"] {
        assert!(tmp.path().join(f).is_file(), "{f}");
    }
    let report = std::fs::read_to_string(tmp.path().join("report.md")).unwrap();
    assert!(report.contains("**met: "), "{report}");

    // Resume: a folder that lost the last run (killed while it ran: no result.json)
    // makes exactly that run again and ends with the same answer.
    let last = cal.batches.last().unwrap().points.last().unwrap().runs.last().unwrap().clone();
    std::fs::remove_file(tmp.path().join("runs").join(&last).join("result.json")).unwrap();
    let again = calibrate_into(&spec, tmp.path(), &eval, &|_| {}).unwrap();
    assert_eq!(again.runs_made_now, 1);
    assert_eq!(again.batches, cal.batches);
    assert_eq!(again.answer, cal.answer);
}

/// The command line: `example --show` prints the resolved file; a bad file is refused
/// with exit status 2 and the key, the value and what is allowed.
#[test]
fn command_line_shows_the_example_and_refuses_a_bad_file() {
    let bin = env!("CARGO_BIN_EXE_bdem");
    let o = Command::new(bin).args(["calibrate", "example", "--show"]).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success() && text.contains("name = \"example\"") && text.contains("[base.deck.sample]"), "{text}");
    let tmp = tempfile::tempdir().unwrap();
    let bad = tmp.path().join("bad.toml");
    std::fs::write(
        &bad,
        twin_spec(1e8, 1e10).to_toml().replacen(&format!("tolerance = {TOLERANCE}"), "tolerance = 2.0", 1),
    )
    .unwrap();
    let o = Command::new(bin)
        .args(["calibrate", bad.to_str().unwrap(), "--out"])
        .arg(tmp.path().join("o"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("calibration key `target[0].tolerance` = 2 is not allowed: a relative tolerance in (0, 0.5]"),
        "{err}"
    );
    assert!(!tmp.path().join("o").exists());
}

/// A calibration that ends without meeting its targets exits with status 4 (bdem::cli::exit),
/// after writing its answer (the closest point, never called a success) and its report.
#[test]
fn command_line_exits_4_when_the_targets_are_not_met() {
    let bin = env!("CARGO_BIN_EXE_bdem");
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("far.toml");
    // 5 GPa: above every corner of the box at this size (the strongest gives < 1 GPa);
    // the budget is the first batch alone.
    let mut far = twin_spec(5e9, 1e10);
    far.budget_runs = 16;
    std::fs::write(&file, far.to_toml()).unwrap();
    let out = tmp.path().join("o");
    let o = Command::new(bin)
        .args(["calibrate", file.to_str().unwrap(), "--threads", "2", "--quiet", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert_eq!(o.status.code(), Some(4), "{stdout}{stderr}");
    assert!(stdout.starts_with("NOT met: the budget of 16 runs is spent"), "{stdout}");
    assert!(stdout.contains("the closest point measured is d_crit = "), "{stdout}");
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(!report.contains("**met: "), "{report}");
    assert!(out.join("calibration.json").is_file());
}
