//! The regression panel (`bdem::study::regression::panel`) on data with a known truth:
//! a multiplicative law recovered by the log-linear model, exact additive and bilinear
//! data recovered exactly, leave-one-out in closed form against brute-force refits, the
//! censored and non-positive runs kept out and counted, and the `[regression]` syntax
//! (old files, `ln` of an axis with a 0, unknown keys).

#[path = "common/tol.rs"]
mod tol;

use approx::{abs_diff_eq, assert_abs_diff_eq};
use bdem::study::regression::panel::{build_panel, fit_model, select, DataSet, Panel, PanelFit};
use bdem::study::regression::{design, estimable, ols, parse_terms};
use bdem::study::results::ResultsTable;
use bdem::study::spec::{ModelSpec, Quantity, ResponseScale};
use bdem::study::store::RunRow;
use bdem::study::StudySpec;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn paper() -> StudySpec {
    StudySpec::load("paper").unwrap()
}

/// A results row with these axis values, sigma_c (MPa) and E (GPa).
fn row(index: usize, d: f64, k: f64, mu: f64, sigma_mpa: f64, e_gpa: f64) -> RunRow {
    RunRow {
        id: format!("d_crit={d}__k_t={k}__mu={mu}__r{index}"),
        index,
        realization: 1,
        seed: 1,
        values: [("d_crit".to_string(), d), ("k_t".to_string(), k), ("mu".to_string(), mu)].into_iter().collect(),
        n_particles: 1000,
        youngs_modulus_pa: Some(e_gpa * 1e9),
        sigma_c_pa: sigma_mpa * 1e6,
        eps_at_peak: 0.02,
        peak_at_end_of_curve: false,
        e_fit_points: 10,
        n_bonds_formed: 1,
        broken_tension: 0,
        broken_shear: 0,
        broken_before_loading_tension: 0,
        broken_before_loading_shear: 0,
        final_eps_yy: 0.1,
        stop: "eps_max".into(),
        dt_s: 1e-9,
        wall_speed_m_per_s: 0.2,
        steps_total: 1,
        wall_s: 1.0,
        backend: "cpu".into(),
        deck_hash: String::new(),
        bdem_version: String::new(),
        git_commit: None,
        e_forms: None,
        wall_imbalance: None,
        bottom_wall_recorded: false,
    }
}

/// `realizations` rows per combination of the paper's axes with sigma_c = f(d, k, mu) and
/// E = g(d, k, mu), realization r = 1.. in the innermost loop.
fn rows(spec: &StudySpec, realizations: usize, mut f: impl FnMut(f64, f64, f64) -> (f64, f64)) -> Vec<RunRow> {
    let vals = |n: &str| spec.axis_named(n).unwrap().values.clone();
    let mut out = Vec::new();
    for &d in &vals("d_crit") {
        for &k in &vals("k_t") {
            for &mu in &vals("mu") {
                for _ in 0..realizations {
                    let (s, e) = f(d, k, mu);
                    out.push(row(out.len(), d, k, mu, s, e));
                }
            }
        }
    }
    out
}

fn find<'a>(p: &'a Panel, model: &str, q: Quantity, data: DataSet) -> &'a PanelFit {
    p.fits
        .iter()
        .find(|f| f.model == model && f.quantity == q && f.data == data && !f.censored_included)
        .unwrap_or_else(|| panic!("no fit {model} {q:?} {data:?}"))
}

/// A standard normal deviate (Box-Muller; rand_distr is not a dependency).
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.gen::<f64>();
    let u2: f64 = rng.gen();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// The truth of the multiplicative tests: sigma = A d^a k^b exp(c mu + e mu^2).
const TRUTH: [(&str, f64); 5] =
    [("intercept", 9.0), ("ln(d_crit)", 1.1), ("ln(k_t)", 0.6), ("mu", 1.5), ("mu^2", -1.2)];

fn multiplicative(seed: u64, noise: f64) -> Vec<RunRow> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (ln_a, a, b, c, e) = (TRUTH[0].1, TRUTH[1].1, TRUTH[2].1, TRUTH[3].1, TRUTH[4].1);
    rows(&paper(), 5, |d, k, mu| {
        let s = (ln_a + a * d.ln() + b * k.ln() + c * mu + e * mu * mu + noise * normal(&mut rng)).exp();
        (s, 10.0 + normal(&mut rng).abs())
    })
}

/// sigma = A d^a k^b exp(c mu + e mu^2) times lognormal noise (sigma of ln 0.15, about
/// the scatter of the 400-run study): the log-linear fit's 95 % intervals hold every true
/// exponent. Seed 1 is the first one tried. A single seed could miss by chance (each
/// interval 5 %), so the calibration is also checked over 40 seeds: of the 200 intervals
/// about 190 should hold the truth (binomial sd 3.1); at least 180 (more than 3 sd below)
/// must.
#[test]
fn log_linear_fit_recovers_a_multiplicative_truth() {
    let spec = paper();
    let fit_of = |seed: u64| {
        let p = build_panel(&spec, &multiplicative(seed, 0.15));
        find(&p, "log-linear", Quantity::SigmaC, DataSet::Runs).fit.clone().expect("log-linear fit")
    };
    let f = fit_of(1);
    assert_eq!(f.n, 400);
    for (term, truth) in TRUTH {
        let c = f.coef(term).unwrap();
        assert!(c.ci95.0 <= truth && truth <= c.ci95.1, "{term}: {truth} outside {:?}", c.ci95);
    }
    let mut covered = 0;
    for seed in 1..=40 {
        let f = fit_of(seed);
        covered += TRUTH.iter().filter(|(t, v)| f.coef(t).is_some_and(|c| c.ci95.0 <= *v && *v <= c.ci95.1)).count();
    }
    assert!(covered >= 180, "{covered} of 200 intervals cover the truth");
}

/// Without noise the log-linear model is exact: its measures on sigma_c itself vanish
/// and it is the best model; the additive headline model is not exact on this data.
#[test]
fn exact_multiplicative_data_make_the_log_linear_model_exact_and_best() {
    let p = build_panel(&paper(), &multiplicative(1, 0.0));
    let f = find(&p, "log-linear", Quantity::SigmaC, DataSet::Runs);
    let m = f.measures.as_ref().unwrap();
    // exp of a fit exact to ~1e-13 on ln y: relative errors ~1e-13; 1e-10 leaves room.
    for (name, v) in m.errors() {
        assert!(abs_diff_eq!(v, 0.0, epsilon = 1e-10), "{name} = {v}");
    }
    assert_eq!(p.best(Quantity::SigmaC).unwrap().model, "log-linear");
    let h = find(&p, "headline", Quantity::SigmaC, DataSet::Runs);
    assert!(h.measures.as_ref().unwrap().mape_runs > 0.05);
}

/// Exactly additive data (every realization equal): the headline model gives the
/// coefficients and every error measure is 0, on the runs and on the means; the noise
/// floor is 0.
#[test]
fn exact_additive_data_give_the_coefficients_and_zero_errors() {
    let truth = [("intercept", 20.0), ("d_crit", 3000.0), ("k_t", 150.0), ("mu", 80.0), ("mu^2", -60.0)];
    let spec = paper();
    let data = rows(&spec, 3, |d, k, mu| (20.0 + 3000.0 * d + 150.0 * k + 80.0 * mu - 60.0 * mu * mu, 5.0 + d));
    let p = build_panel(&spec, &data);
    for data_set in [DataSet::Runs, DataSet::Means] {
        let f = find(&p, "headline", Quantity::SigmaC, data_set);
        let fit = f.fit.as_ref().unwrap();
        // The SVD solve of a design with condition number ~1e3 and y ~ 300 is exact to
        // ~1e-13 relative; 1e-10 of each coefficient is the brief's bound.
        for (term, v) in truth {
            let b = fit.coef(term).unwrap().estimate;
            tol::assert_rel(b, v, 1e-10, format_args!("{data_set:?} {term}"));
        }
        let m = f.measures.as_ref().unwrap();
        assert_abs_diff_eq!(m.r2, 1.0, epsilon = 1e-12);
        for (name, v) in m.errors() {
            assert!(abs_diff_eq!(v, 0.0, epsilon = 1e-10), "{data_set:?} {name} = {v}");
        }
    }
    for n in &p.noise_floor {
        assert_abs_diff_eq!(n.mape_runs, 0.0, epsilon = 1e-15);
    }
}

/// Exactly bilinear data y = 1 + 2 d + 3 k + 500 d k: the `additive + d_crit*k_t` model
/// recovers the product coefficient (and 0 for mu, mu^2), the headline cannot.
#[test]
fn interaction_term_recovers_a_bilinear_truth() {
    let spec = paper();
    let data = rows(&spec, 2, |d, k, _| (1.0 + 2.0 * d + 3.0 * k + 500.0 * d * k, 5.0));
    let p = build_panel(&spec, &data);
    let f = find(&p, "additive + d_crit*k_t", Quantity::SigmaC, DataSet::Runs);
    let fit = f.fit.as_ref().unwrap();
    // Exact data: SVD round-off only (condition ~1e3, y ~ 40): 1e-9 absolute.
    for (term, v) in
        [("intercept", 1.0), ("d_crit", 2.0), ("k_t", 3.0), ("mu", 0.0), ("mu^2", 0.0), ("d_crit*k_t", 500.0)]
    {
        let b = fit.coef(term).unwrap().estimate;
        assert!(abs_diff_eq!(b, v, epsilon = 1e-9), "{term}: {b} vs {v}");
    }
    assert!(f.measures.as_ref().unwrap().mape_runs < 1e-10);
    let h = find(&p, "headline", Quantity::SigmaC, DataSet::Runs);
    assert!(h.measures.as_ref().unwrap().r2 < 0.999);
}

/// Leverages of y on x = 1..5 by hand: h_ii = 1/n + (x_i - 3)^2 / 10 = 0.6, 0.3, 0.2, 0.3,
/// 0.6; the closed-form leave-one-out prediction y_i - e_i / (1 - h_ii) equals the
/// prediction of the line refitted without point i (to round-off, 1e-12).
#[test]
fn leave_one_out_in_closed_form_equals_the_refit() {
    let x = [1.0, 2.0, 3.0, 4.0, 5.0];
    let y = [1.0, 3.0, 2.0, 5.0, 4.0];
    let f = ols("y", &["x".into()], &[x.to_vec()], &y, 1).unwrap();
    for (h, want) in f.leverage.iter().zip([0.6, 0.3, 0.2, 0.3, 0.6]) {
        assert_abs_diff_eq!(*h, want, epsilon = 1e-12);
    }
    for i in 0..5 {
        let xs: Vec<f64> = (0..5).filter(|&j| j != i).map(|j| x[j]).collect();
        let ys: Vec<f64> = (0..5).filter(|&j| j != i).map(|j| y[j]).collect();
        let g = ols("y", &["x".into()], &[xs], &ys, 1).unwrap();
        let refit = g.coefficients[0].estimate + g.coefficients[1].estimate * x[i];
        let closed = y[i] - (y[i] - f.fitted[i]) / (1.0 - f.leverage[i]);
        assert!(abs_diff_eq!(refit, closed, epsilon = 1e-12), "point {i}: refit {refit}, closed form {closed}");
    }
    // By hand for point 1 (x = 1): the line through (2,3) (3,2) (4,5) (5,4) has slope
    // Sxy / Sxx = 3 / 5 = 0.6 and intercept 3.5 - 0.6 * 3.5 = 1.4, so it predicts 2.0 at
    // x = 1; the full fit has yhat_1 = 1.4, e_1 = -0.4, h_11 = 0.6: 1 + 0.4 / 0.4 = 2.0.
    assert_abs_diff_eq!(y[0] - (y[0] - f.fitted[0]) / (1.0 - f.leverage[0]), 2.0, epsilon = 1e-12);
}

/// The panel's LOO-CV MAPE of a log model on the means (12 combinations) equals the
/// brute-force refits, back-transformed with exp (to round-off, 1e-12).
#[test]
fn panel_loo_of_a_log_model_equals_brute_force() {
    let mut spec = paper();
    spec.apply_subset("d_crit=0.01,0.07").unwrap();
    spec.apply_subset("k_t=0.1,1").unwrap();
    spec.apply_subset("mu=0,0.1,0.3").unwrap();
    let data = rows(&spec, 1, {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        move |d, k, mu| ((2.0 + d.ln() + 0.5 * k.ln() + mu + 0.2 * normal(&mut rng)).exp(), 1.0)
    });
    let model = ModelSpec {
        name: "log".into(),
        quantity: Quantity::SigmaC,
        response: ResponseScale::Log,
        terms: vec!["ln(d_crit)".into(), "ln(k_t)".into(), "mu".into()],
    };
    let sel = select(&spec, &data, Quantity::SigmaC, false, true);
    let f = fit_model(&spec, &sel, &model, DataSet::Means, false);
    let loo = f.measures.as_ref().unwrap().loo_mape;
    let reps: Vec<&RunRow> = sel.combos.iter().map(|c| c.rep).collect();
    let terms = parse_terms(&model.terms).unwrap();
    let (kept, _) = estimable(&terms, &reps);
    let mut sum = 0.0;
    for i in 0..reps.len() {
        let rest: Vec<&RunRow> = (0..reps.len()).filter(|&j| j != i).map(|j| reps[j]).collect();
        let (names, cols) = design(&kept, &rest);
        let z: Vec<f64> = rest.iter().map(|r| (r.sigma_c_pa / 1e6).ln()).collect();
        let g = ols("z", &names, &cols, &z, 1).unwrap();
        let pred = g.coefficients[0].estimate
            + kept
                .iter()
                .zip(&g.coefficients[1..])
                .map(|(t, c)| c.estimate * t.eval(|a| reps[i].value(a)))
                .sum::<f64>();
        let y = sel.combos[i].mean;
        sum += ((y - pred.exp()) / y).abs();
    }
    let brute = sum / reps.len() as f64;
    assert!(abs_diff_eq!(loo, brute, epsilon = 1e-12), "closed form {loo}, brute force {brute}");
}

/// Censored runs (peak at the end, validity-limit stop) are out of the sigma_c fits and
/// counted, in the headline fit with them; E fits keep them; a non-positive sigma_c is
/// kept out of a log fit and counted.
#[test]
fn censored_and_non_positive_runs_are_kept_out_and_counted() {
    let spec = paper();
    let mut data = rows(&spec, 2, |d, k, mu| (100.0 * d * k * (1.0 + mu), 5.0));
    data[0].peak_at_end_of_curve = true;
    data[3].stop = "validity_limit".into();
    data[5].sigma_c_pa = -1.0;
    let p = build_panel(&spec, &data);
    let h = find(&p, "headline", Quantity::SigmaC, DataSet::Runs);
    assert_eq!((h.runs, h.excluded_censored, h.excluded_nonpositive), (158, 2, 0));
    let with = p.fits.iter().find(|f| f.model == "headline" && f.censored_included && f.data == DataSet::Runs);
    assert_eq!(with.unwrap().runs, 160);
    let l = find(&p, "log-linear", Quantity::SigmaC, DataSet::Runs);
    assert_eq!((l.runs, l.excluded_censored, l.excluded_nonpositive), (157, 2, 1));
    assert!(l.measures.as_ref().unwrap().mape_runs.is_finite());
    let e = find(&p, "headline", Quantity::E, DataSet::Runs);
    assert_eq!((e.runs, e.excluded_censored), (160, 0));
}

/// Study files without a panel (the syntax before it) still parse; a panel key or a
/// term out of place is refused naming the key; `ln` of an axis with a 0 is refused
/// naming the key, the term and the value.
#[test]
fn regression_syntax_old_and_new() {
    let text = bdem::study::spec::embedded("paper").unwrap();
    let old = &text[..text.find("[[regression.panel]]").unwrap()];
    let s = StudySpec::from_toml(old, "old", None).unwrap();
    let r = s.regression.unwrap();
    assert_eq!(r.sigma_c, vec!["d_crit", "k_t", "mu", "mu^2"]);
    assert!(r.panel.is_empty());
    let none = &text[..text.find("[regression]").unwrap()];
    assert!(StudySpec::from_toml(none, "none", None).unwrap().regression.is_none());
    let p = paper();
    assert_eq!(p.regression.as_ref().unwrap().panel.len(), 6);
    // The resolved study (what a study folder stores) round-trips the panel.
    let back = StudySpec::from_toml(&p.resolved().unwrap().to_toml(), "t", None).unwrap();
    assert_eq!(back.regression, p.regression);

    let add = |extra: &str| StudySpec::from_toml(&format!("{text}\n{extra}"), "t", None).unwrap_err().to_string();
    let e = add("[[regression.panel]]\nname = \"x\"\nquantity = \"sigma_c\"\nterms = [\"ln(mu)\"]");
    assert!(e.contains("`regression.panel[6].terms[0]` = ln(mu)") && e.contains("has the value 0"), "{e}");
    let e = add("[[regression.panel]]\nname = \"x\"\nquantity = \"E\"\nterms = [\"mu\"]\nscale = \"log\"");
    assert!(e.contains("unknown field `scale`"), "{e}");
    let e = add("[[regression.panel]]\nname = \"x\"\nquantity = \"E\"\nresponse = \"sqrt\"\nterms = [\"mu\"]");
    assert!(e.contains("regression.panel[6].response") && e.contains("unknown variant `sqrt`"), "{e}");
    let e = add("[[regression.panel]]\nname = \"x\"\nquantity = \"E\"\nterms = [\"mu^3\"]");
    assert!(e.contains("`regression.panel[6].terms[0]` = mu^3") && e.contains("ln(name)"), "{e}");
    let e = add("[[regression.panel]]\nname = \"x\"\nquantity = \"E\"\nterms = [\"d_crit*kt\"]");
    assert!(e.contains("`regression.panel[6].terms[0]` = kt") && e.contains("d_crit, k_t, mu"), "{e}");
    let e = add("[[regression.panel]]\nname = \"log-linear\"\nquantity = \"E\"\nterms = [\"mu\"]");
    assert!(e.contains("`regression.panel[6].name` = log-linear"), "{e}");
    let bad = text.replacen("e = [\"d_crit\", \"k_t\", \"mu\", \"mu^2\"]", "e = [\"ln(mu)\"]", 1);
    let e = StudySpec::from_toml(&bad, "t", None).unwrap_err().to_string();
    assert!(e.contains("`regression.e[0]` = ln(mu)") && e.contains("has the value 0"), "{e}");
}

/// Rows of a `results.csv` ([`ResultsTable::read`]), enough for the panel.
fn read_results_csv(path: &std::path::Path) -> Vec<RunRow> {
    let t = ResultsTable::read(path).unwrap_or_else(|e| panic!("{e}"));
    t.rows
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let axis = |name: &str| v.axis(name).unwrap_or_else(|| panic!("no column {name}"));
            let mut r = row(i, axis("d_crit"), axis("k_t"), axis("mu"), v.sigma_c_pa / 1e6, 0.0);
            r.id = v.run_id.clone();
            r.youngs_modulus_pa = v.youngs_modulus_pa;
            r.peak_at_end_of_curve = v.peak_at_end_of_curve;
            r.stop = v.stop.clone();
            r
        })
        .collect()
}

/// The panel of the 1000-particle CPU study (docs/study/cpu-1000/unconfined, 160 runs), computed
/// from its results.csv (the folder keeps no runs/, which `bdem study report` reads)
/// with the paper study's models. Printed with `--nocapture`; asserted: the additive
/// headline misses sigma_c by far (MAPE on the runs above 50 %), the log-linear model
/// is the best by LOO-CV and within a factor 2.5 of the noise floor on the runs.
#[test]
fn cpu_1000_study_panel_from_results_csv() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/study/cpu-1000/unconfined");
    let mut spec = StudySpec::from_toml(&std::fs::read_to_string(dir.join("study.toml")).unwrap(), "t", None).unwrap();
    spec.regression = paper().regression;
    let data = read_results_csv(&dir.join("results.csv"));
    assert_eq!(data.len(), 160);
    let p = build_panel(&spec, &data);
    for f in &p.fits {
        let m = f.measures.as_ref().unwrap();
        let e: Vec<String> = m.errors().iter().map(|(n, v)| format!("{n} {:.2} %", 100.0 * v)).collect();
        eprintln!(
            "{:?} {} n = {} R^2 = {:.4}: {}",
            f.quantity,
            bdem::study::regression::panel::describe(f),
            f.n(),
            m.r2,
            e.join(", ")
        );
    }
    for n in &p.noise_floor {
        eprintln!("noise floor {:?} censored in {}: {:.2} %", n.quantity, n.censored_included, 100.0 * n.mape_runs);
    }
    for n in &p.near_paper {
        eprintln!("near 4.83 %: {:?} {} {} {:.2} %", n.quantity, n.what, n.measure, n.percent);
    }
    let head = find(&p, "headline", Quantity::SigmaC, DataSet::Runs).measures.clone().unwrap();
    let log = find(&p, "log-linear", Quantity::SigmaC, DataSet::Runs).measures.clone().unwrap();
    let floor = p.noise_floor.iter().find(|n| n.quantity == Quantity::SigmaC && !n.censored_included).unwrap();
    assert!(head.mape_runs > 0.5, "{}", head.mape_runs);
    assert_eq!(p.best(Quantity::SigmaC).unwrap().model, "log-linear");
    assert!(log.mape_runs < 2.5 * floor.mape_runs, "{} vs floor {}", log.mape_runs, floor.mape_runs);
}
