//! The whole loop on a synthetic evaluator (a known law of the deck's parameters, no
//! engine): convergence, an unreachable target, and the resume after a kill.

use super::driver::{calibrate, Calibration, Status};
use super::engine::{Evaluator, OnRun, Outcome, PlannedRun};
use super::error::CalibError;
use super::quantity::{Quantity, Target};
use super::spec::CalibSpec;
use super::store::CalibStore;
use std::sync::atomic::{AtomicUsize, Ordering};

/// sigma_c = 4e9 d^1.3 k^0.4 (1 + 0.03 sin(seed)), E = 2e10 k^0.6 (d / 0.04)^0.15
/// (1 + 0.02 cos(seed)), d = d_crit / R_max, k = k_t / k_r: power laws with a realization
/// scatter of a few per cent, the same at every point for one seed (common random numbers).
fn law(d: f64, k: f64, seed: u64) -> (f64, f64) {
    let s = seed as f64;
    (
        4e9 * d.powf(1.3) * k.powf(0.4) * (1.0 + 0.03 * s.sin()),
        2e10 * k.powf(0.6) * (d / 0.04).powf(0.15) * (1.0 + 0.02 * s.cos()),
    )
}

/// The targets of the law's mean over seeds 1..=3 at (d, k).
fn mean_law(d: f64, k: f64) -> (f64, f64) {
    let v: Vec<(f64, f64)> = (1..=3).map(|s| law(d, k, s)).collect();
    (v.iter().map(|x| x.0).sum::<f64>() / 3.0, v.iter().map(|x| x.1).sum::<f64>() / 3.0)
}

struct Synthetic {
    calls: AtomicUsize,
    stop_after: Option<usize>,
    /// Strains at which to report the stress of [`curve_law`].
    strains: Vec<f64>,
}

impl Synthetic {
    fn new(stop_after: Option<usize>) -> Synthetic {
        Synthetic { calls: AtomicUsize::new(0), stop_after, strains: Vec::new() }
    }
}

/// A curve from the law's sigma_c and E: the parabola sigma = sigma_c (2 x - x^2),
/// x = eps / eps_p, eps_p = 2 sigma_c / E (initial slope E, peak sigma_c at eps_p), then
/// sigma_c held.
fn curve_law(sigma_c: f64, e: f64, eps: f64) -> f64 {
    let x = (eps / (2.0 * sigma_c / e)).min(1.0);
    sigma_c * (2.0 * x - x * x)
}

impl Evaluator for Synthetic {
    fn name(&self) -> String {
        "synthetic".into()
    }
    fn device(&self) -> String {
        "a known law".into()
    }
    fn run(&self, runs: &[PlannedRun], on_done: &OnRun) -> Result<(), CalibError> {
        for r in runs {
            if self.stop_after.is_some_and(|n| self.calls.load(Ordering::SeqCst) >= n) {
                return Err(CalibError::Store("killed".into()));
            }
            self.calls.fetch_add(1, Ordering::SeqCst);
            let c = &r.deck.contact;
            let (s, e) = law(c.d_crit_over_r_max, c.k_t_over_k_r, r.deck.sample.seed);
            let mut values: std::collections::BTreeMap<String, f64> =
                [("sigma_c_pa".to_string(), s), ("youngs_modulus_pa".to_string(), e)].into_iter().collect();
            for &at in &self.strains {
                values.insert(super::quantity::stress_key(at), curve_law(s, e, at));
            }
            on_done(r, Ok(Outcome { values, peak_at_end_of_curve: false, wall_s: 0.0, files: Vec::new() }));
        }
        Ok(())
    }
}

/// The embedded example (its free parameters, bounds, design and seeds) on the `small`
/// preset with this budget and targets within 3 %: the calibration file is written once,
/// in `examples/example.toml`. The synthetic evaluator reads only d_crit, k_t and the
/// seed of each deck.
fn spec(sigma_mpa: f64, e_gpa: f64, budget: usize) -> CalibSpec {
    let mut s = CalibSpec::load("example").unwrap();
    s.name = "synthetic".into();
    s.description = String::new();
    s.budget_runs = budget;
    s.base = crate::study::spec::Base { preset: Some("small".into()), ..Default::default() };
    s.fixed = toml::Table::new();
    s.targets = vec![
        Target::scalar(Quantity::SigmaCPa, sigma_mpa, "MPa", 0.03),
        Target::scalar(Quantity::YoungsModulusPa, e_gpa, "GPa", 0.03),
    ];
    s.validate().unwrap();
    s
}

fn run(spec: &CalibSpec, dir: &std::path::Path, eval: &Synthetic) -> Result<Calibration, CalibError> {
    let (store, resolved) = CalibStore::create_or_open(dir, spec)?;
    calibrate(&resolved, &store, eval, &|_| {})
}

/// Targets made by the law at (0.035, 0.4) are met within 3 % by a measured point's
/// mean, well inside the budget (the power law is exact in the log-linear surrogate up to
/// the scatter), and that point's own means are within the tolerance; the parameters come
/// back within 10 % (the square system has one solution; the 3 % tolerance on two power
/// laws with exponents of order 1 allows a few per cent in d and k).
#[test]
fn synthetic_targets_are_met() {
    let (s, e) = mean_law(0.035, 0.4);
    let spec = spec(s / 1e6, e / 1e9, 60);
    let tmp = tempfile::tempdir().unwrap();
    let cal = run(&spec, tmp.path(), &Synthetic::new(None)).unwrap();
    let a = cal.answer.as_ref().unwrap();
    assert_eq!(a.status, Status::Met, "{}", a.statement);
    assert!(a.statement.starts_with("met: "), "{}", a.statement);
    for st in &a.point.stats {
        assert!(st.misfit.abs() <= 0.03 && st.n == 3, "{st:?}");
    }
    assert!((a.point.x[0] / 0.035 - 1.0).abs() < 0.1 && (a.point.x[1] / 0.4 - 1.0).abs() < 0.1, "{:?}", a.point.x);
    assert!(cal.runs_spent <= 60 && cal.runs_spent % 3 == 0);
    assert!(tmp.path().join("calibration.json").is_file());
}

/// A strength 3 times the largest the box gives (the law's maximum is at d = 0.07,
/// k = 1) is never reported as met: the calibration ends as unreachable or with the
/// budget spent, says NOT met, and its closest point is near that corner; report.md
/// says so too, with an empty family.
#[test]
fn an_unreachable_strength_ends_with_the_closest_point() {
    let (s, e) = mean_law(0.07, 1.0);
    let spec = spec(3.0 * s / 1e6, e / 1e9, 60);
    let tmp = tempfile::tempdir().unwrap();
    let cal = run(&spec, tmp.path(), &Synthetic::new(None)).unwrap();
    let a = cal.answer.as_ref().unwrap();
    assert_ne!(a.status, Status::Met);
    assert!(a.statement.starts_with("NOT met: "), "{}", a.statement);
    assert!(a.point.x[0] > 0.06, "{:?}", a.point.x);
    assert!(a.point.stats[0].misfit < -0.5, "{:?}", a.point.stats);
    assert_eq!(a.family_size, 0);
    // The report says it, and draws both figures.
    let store = CalibStore { dir: tmp.path().to_path_buf() };
    let notes = super::report::write_report(&store, &cal).unwrap();
    assert!(notes.is_empty(), "{notes:?}");
    let md = std::fs::read_to_string(tmp.path().join("report.md")).unwrap();
    assert!(md.contains("**NOT met: ") && md.contains("**The targets were not met**"), "{md}");
    assert!(md.contains("No grid point of the last inversion meets every target"), "{md}");
    for f in ["figures/convergence.png", "figures/family.png"] {
        assert!(tmp.path().join(f).is_file(), "{f}");
    }
}

/// Killed after 7 runs (inside the first batch), the calibration resumes from the folder:
/// the second invocation makes exactly the runs the first did not, and ends with the same
/// batches and answer as an uninterrupted calibration (bit for bit: the design is a
/// function of the stored runs).
#[test]
fn a_killed_calibration_resumes_to_the_same_answer() {
    let (s, e) = mean_law(0.05, 0.6);
    let spec = spec(s / 1e6, e / 1e9, 60);
    let whole = tempfile::tempdir().unwrap();
    let full = run(&spec, whole.path(), &Synthetic::new(None)).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let killed = Synthetic::new(Some(7));
    assert!(run(&spec, tmp.path(), &killed).is_err());
    assert_eq!(killed.calls.load(Ordering::SeqCst), 7);
    let again = Synthetic::new(None);
    let resumed = run(&spec, tmp.path(), &again).unwrap();
    assert_eq!(again.calls.load(Ordering::SeqCst), full.runs_spent - 7);
    assert_eq!(resumed.runs_made_now, full.runs_spent - 7);
    assert_eq!(resumed.batches, full.batches);
    assert_eq!(resumed.answer, full.answer);
}

/// The quantities of a real run (the `small` preset to eps = 0.02): each is the summary's
/// value it names, and the broken-bond fraction at the peak equals the count of breaks.csv
/// up to the peak's step over the bonds formed (an independent count: the break log,
/// not the records' counters).
#[test]
fn quantities_of_a_run_are_its_summary_and_its_break_log() {
    use super::spec::{Quantity, QUANTITIES};
    use crate::protocol::{run, Quiet, RunOptions};
    let small = crate::deck::presets::preset("small").expect("the small preset");
    let deck = crate::deck::Deck::from_toml_with_overrides(small, &["loading.eps_max=0.02".into()]).unwrap();
    let r = run(&deck, &RunOptions::default(), &mut Quiet).expect("the small preset runs");
    let s = &r.summary;
    assert_eq!(Quantity::SigmaCPa.of(&r, None), Some(s.sigma_c_pa));
    assert_eq!(Quantity::YoungsModulusPa.of(&r, None), s.youngs_modulus_pa);
    assert_eq!(Quantity::YoungsModulusInitialPa.of(&r, None), s.e_forms.initial.slope_pa);
    assert_eq!(Quantity::EpsAtPeak.of(&r, None), Some(s.eps_at_peak));
    let peak = r.records.iter().position(|x| x.eps_yy == s.eps_at_peak).expect("the peak record");
    let step = r.records[peak].step;
    let start = r.records[0].step;
    let broken = r.breaks.iter().filter(|b| b.step > start && b.step <= step).count();
    assert!(broken > 0, "the small preset breaks bonds by its peak");
    let f = Quantity::BrokenBondFractionAtPeak.of(&r, None).expect("bonds broke by the peak");
    assert_eq!(f, broken as f64 / s.n_bonds_formed as f64);
    // The stress at a strain: at a record's strain, that record's stress; none without a
    // strain.
    let at = &r.records[peak / 2];
    assert_eq!(Quantity::StressAtStrainPa.of(&r, Some(at.eps_yy)), Some(at.sigma_yy_contacts_pa));
    assert_eq!(Quantity::StressAtStrainPa.of(&r, None), None);
    assert_eq!(QUANTITIES.len(), 6);
}

/// A measured curve as the target: the mean curve of the law at (0.04, 0.5) over the 3
/// seeds, written as a lab CSV (strain in %, stress in MPa), calibrated with
/// `[target_curve]` (6 points, 3 %): met, the parameters back within 10 %, each point's
/// misfit within 3 %; the resolved file holds the curve's 6 targets (with their file)
/// and no `[target_curve]`, and opening the folder again with the same file is allowed
/// (the same calibration), with a changed curve refused.
#[test]
fn a_measured_curve_is_met() {
    let tmp = tempfile::tempdir().unwrap();
    let lab = tmp.path().join("lab.csv");
    let mean_curve = |eps: f64| -> f64 {
        (1..=3)
            .map(|seed| {
                let (s, e) = law(0.04, 0.5, seed);
                curve_law(s, e, eps)
            })
            .sum::<f64>()
            / 3.0
    };
    let write_lab = |scale: f64| {
        let mut csv = String::from("strain_percent,stress_mpa\n");
        for i in 0..=60 {
            let eps = 0.0005 * i as f64;
            csv.push_str(&format!("{},{}\n", 100.0 * eps, scale * mean_curve(eps) / 1e6));
        }
        std::fs::write(&lab, csv).unwrap();
    };
    write_lab(1.0);
    let text = spec(100.0, 10.0, 90).to_toml();
    // The same file with the two scalar targets replaced by the curve.
    let cut = text.find("[[target]]").unwrap();
    let params = text.find("[[parameter]]").unwrap();
    let curve_text = format!(
        "{}[target_curve]\nfile = \"lab.csv\"\nstrain_unit = \"%\"\nstress_unit = \"MPa\"\npoints = 6\ntolerance = 0.03\n\n{}",
        &text[..cut],
        &text[params..]
    );
    let c = CalibSpec::from_toml(&curve_text, "curve", Some(tmp.path())).unwrap();
    assert_eq!(c.targets.len(), 6);
    assert!(c.has_curve() && c.targets.iter().all(|t| t.curve.as_deref() == Some(lab.to_str().unwrap())));
    let mut eval = Synthetic::new(None);
    eval.strains = c.strains();
    let out = tmp.path().join("out");
    let cal = run(&c, &out, &eval).unwrap();
    let a = cal.answer.as_ref().unwrap();
    assert_eq!(a.status, Status::Met, "{}", a.statement);
    assert!(a.point.stats.iter().all(|st| st.misfit.abs() <= 0.03 && st.n == 3), "{:?}", a.point.stats);
    assert!((a.point.x[0] / 0.04 - 1.0).abs() < 0.1 && (a.point.x[1] / 0.5 - 1.0).abs() < 0.1, "{:?}", a.point.x);
    let stored = std::fs::read_to_string(out.join("calibration.toml")).unwrap();
    assert!(!stored.contains("[target_curve]") && stored.matches("stress_at_strain_pa").count() == 6, "{stored}");
    assert!(CalibStore::create_or_open(&out, &c).is_ok());
    write_lab(1.2);
    let changed = CalibSpec::from_toml(&curve_text, "curve", Some(tmp.path())).unwrap();
    let e = CalibStore::create_or_open(&out, &changed).unwrap_err().to_string();
    assert!(e.contains("holds another calibration"), "{e}");
}
