//! `bdem study compare`: readings of the paper's experiment side by side, judged by
//! criteria that do not depend on the paper's lost units (docs/study/README.md, "What the
//! scan of the paper lets us read").
//!
//! A *reading* is one or more study folders of the same axes (for example the study with
//! `loading.confinement=confined` run on two subsets), pooled. For each reading, over all
//! its runs and over the combinations that every reading has (so that readings run on
//! different subsets are compared on the same runs):
//!
//! 1. the fraction of curves with an **interior peak**: after its maximum the stress falls
//!    to at most [`INTERIOR_DROP`] of it before the curve ends (Fig. 3 marks a peak on
//!    every curve: paper 1);
//! 2. the **strength ratio** sigma_c(d_crit = 0.07) / sigma_c(d_crit = 0.01) at k_t = k_r,
//!    mu = 0.1, means over the realizations: the top of Fig. 3a's axis (2.5 x 10^4) over
//!    the top of Fig. 3b's (3.5 x 10^3 if its multiplier is 10^3), about 7 ([`PAPER_RATIO`]);
//! 3. **E_max / sigma_c_max** over the runs (Pa over Pa): the top of Fig. 4d's axis (35)
//!    over Fig. 4a's (2.5), 14 if they share a multiplier ([`PAPER_E_OVER_SIGMA`]);
//! 4. the **mu^2 term** of sigma_c ~ d_crit + k_t + mu + mu^2 (the paper: quadratic in
//!    mu, so significant);
//! 5. **curvature** in d_crit and in k_t: the square term added to that model (the paper:
//!    linear, so not significant).

use super::figures::read_curve;
use super::regression::{design, estimable, ols, parse_terms, response, Coefficient};
use super::spec::{same_value, Quantity, StudyError};
use super::store::{RunRow, Store};
use crate::io_error::IoError;
use serde::Serialize;
use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A curve has an interior peak when after its maximum the stress falls to this fraction
/// of the maximum or below (-, 0.9: a fall of at least 10 %).
pub const INTERIOR_DROP: f64 = 0.9;
/// The paper's strength ratio of criterion 2, read from the axes of Fig. 3a and 3b
/// (2.5e4 / 3.5e3 = 7.1); [`PAPER_RATIO_RANGE`] is what the axes' slack allows.
pub const PAPER_RATIO: f64 = 7.1;
/// The range of strength ratios consistent with the two axes (-, 5 - 8).
pub const PAPER_RATIO_RANGE: (f64, f64) = (5.0, 8.0);
/// The paper's E_max / sigma_c_max of criterion 3 (-, 35 / 2.5 = 14).
pub const PAPER_E_OVER_SIGMA: f64 = 14.0;

/// One reading: a label and the runs of its folders.
pub struct Reading {
    /// The name given on the command line (`confined=DIR`), or the folder's name.
    pub label: String,
    /// The study folders pooled.
    pub dirs: Vec<PathBuf>,
    /// Complete runs, each with whether its curve has an interior peak (None: the run's
    /// folder has no readable stress_strain.csv).
    pub runs: Vec<(RunRow, Option<bool>)>,
    /// The base deck's confinement and damping, as the report names them.
    pub protocol: String,
}

/// The criteria of one reading over a set of runs.
#[derive(Clone, Debug, Serialize)]
pub struct Criteria {
    /// Runs counted.
    pub runs: usize,
    /// Curves with an interior peak.
    pub interior_peaks: usize,
    /// Curves whose peak could be judged (their stress_strain.csv was read).
    pub curves_read: usize,
    /// Criterion 2, None when a combination is missing.
    pub strength_ratio: Option<f64>,
    /// sigma_c (MPa) of the two combinations of criterion 2 (d_crit 0.07, 0.01).
    pub strength_pair_mpa: Option<(f64, f64)>,
    /// Criterion 3 (-).
    pub e_over_sigma: Option<f64>,
    /// The mu^2 coefficient of sigma_c (MPa) ~ d_crit + k_t + mu + mu^2.
    pub mu2: Option<Coefficient>,
    /// d_crit^2 added to that model.
    pub d_crit2: Option<Coefficient>,
    /// k_t^2 added to that model.
    pub k_t2: Option<Coefficient>,
}

/// The whole comparison: each reading on all its runs and on the shared combinations.
#[derive(Clone, Debug, Serialize)]
pub struct Comparison {
    /// Reading labels, in the order given.
    pub labels: Vec<String>,
    /// Folders of each reading.
    pub dirs: Vec<Vec<String>>,
    /// Protocol of each reading (confinement, damping).
    pub protocols: Vec<String>,
    /// Criteria over all runs of each reading.
    pub all: Vec<Criteria>,
    /// Combinations (run ids without the realization) that every reading has.
    pub shared_combinations: usize,
    /// Criteria over the shared combinations.
    pub shared: Vec<Criteria>,
}

/// Parses `LABEL=DIR[,DIR...]` or `DIR[,DIR...]` and reads the runs.
pub fn open_reading(arg: &str) -> Result<Reading, StudyError> {
    let (label, list) = match arg.split_once('=') {
        Some((l, d)) if !l.is_empty() && !l.contains('/') => (Some(l.to_string()), d),
        _ => (None, arg),
    };
    let dirs: Vec<PathBuf> = list.split(',').filter(|s| !s.is_empty()).map(PathBuf::from).collect();
    if dirs.is_empty() {
        return Err(StudyError::value(
            "study compare",
            arg,
            "LABEL=DIR[,DIR...] or DIR[,DIR...]: one or more study folders",
        ));
    }
    let mut runs = Vec::new();
    let mut axes: Option<Vec<String>> = None;
    let mut protocol = String::new();
    for d in &dirs {
        let store = Store::open(d)?;
        let names: Vec<String> = store.spec.axes.iter().map(|a| a.name.clone()).collect();
        match &axes {
            None => axes = Some(names),
            Some(a) if *a != names => {
                return Err(StudyError::value(
                    "study compare",
                    d.display().to_string(),
                    format!("folders of one reading must have the same axes ({})", a.join(", ")),
                ))
            }
            Some(_) => {}
        }
        let deck = store.spec.base_deck()?;
        protocol =
            format!("{:?}, damping {:?} gamma {}", deck.loading.confinement, deck.damping.model, deck.damping.gamma)
                .to_lowercase();
        let source = deck.measure.stress_source;
        for row in store.rows(&store.spec.expand()?) {
            let interior = read_curve(&store.run_dir(&row.id), source).ok().map(|(_, s)| interior_peak(&s));
            runs.push((row, interior));
        }
    }
    let label = label.unwrap_or_else(|| {
        dirs[0].file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| dirs[0].display().to_string())
    });
    Ok(Reading { label, dirs, runs, protocol })
}

/// Whether the stress falls to [`INTERIOR_DROP`] of its maximum or below after the
/// maximum (the first maximum if it is reached more than once).
pub fn interior_peak(stress: &[f64]) -> bool {
    let Some((k, &max)) = stress.iter().enumerate().fold(None, |best: Option<(usize, &f64)>, (i, s)| match best {
        Some((_, b)) if *b >= *s => best,
        _ => Some((i, s)),
    }) else {
        return false;
    };
    max > 0.0 && stress[k..].iter().any(|&s| s <= INTERIOR_DROP * max)
}

/// The combination of a run: its id without the realization suffix `__rN`.
fn combination(id: &str) -> &str {
    id.rsplit_once("__r").map_or(id, |(c, _)| c)
}

fn mean_sigma_at(rows: &[&RunRow], d_crit: f64, k_t: f64, mu: f64) -> Option<f64> {
    let v: Vec<f64> = rows
        .iter()
        .filter(|r| {
            same_value(r.value("d_crit"), d_crit) && same_value(r.value("k_t"), k_t) && same_value(r.value("mu"), mu)
        })
        .map(|r| r.sigma_c_pa / 1e6)
        .collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// One coefficient of sigma_c (MPa) ~ d_crit + k_t + mu + mu^2 [+ extra], None where the
/// data cannot identify it (too few distinct values) or the fit fails.
fn sigma_term(rows: &[&RunRow], extra: Option<&str>, want: &str) -> Option<Coefficient> {
    let mut terms: Vec<String> = vec!["d_crit".into(), "k_t".into(), "mu".into(), "mu^2".into()];
    terms.extend(extra.map(String::from));
    let (kept, _) = estimable(&parse_terms(&terms).ok()?, rows);
    let (names, cols) = design(&kept, rows);
    if !names.iter().any(|t| t == want) {
        return None;
    }
    let y: Vec<f64> = rows.iter().filter_map(|r| response(r, Quantity::SigmaC)).collect();
    let f = ols("sigma_c (MPa)", &names, &cols, &y, 1).ok()?;
    f.coef(want).cloned()
}

/// The criteria over `runs`.
pub fn criteria(runs: &[&(RunRow, Option<bool>)]) -> Criteria {
    let rows: Vec<&RunRow> = runs.iter().map(|(r, _)| r).collect();
    let judged: Vec<bool> = runs.iter().filter_map(|(_, p)| *p).collect();
    let pair = mean_sigma_at(&rows, 0.07, 1.0, 0.1).zip(mean_sigma_at(&rows, 0.01, 1.0, 0.1));
    let e_max = rows.iter().filter_map(|r| r.youngs_modulus_pa).fold(f64::NAN, f64::max);
    let s_max = rows.iter().map(|r| r.sigma_c_pa).fold(f64::NAN, f64::max);
    Criteria {
        runs: rows.len(),
        interior_peaks: judged.iter().filter(|&&b| b).count(),
        curves_read: judged.len(),
        strength_ratio: pair.map(|(a, b)| a / b),
        strength_pair_mpa: pair,
        e_over_sigma: (e_max.is_finite() && s_max > 0.0).then(|| e_max / s_max),
        mu2: sigma_term(&rows, None, "mu^2"),
        d_crit2: sigma_term(&rows, Some("d_crit^2"), "d_crit^2"),
        k_t2: sigma_term(&rows, Some("k_t^2"), "k_t^2"),
    }
}

/// Compares the readings.
pub fn compare(readings: &[Reading]) -> Comparison {
    let sets: Vec<BTreeSet<&str>> =
        readings.iter().map(|r| r.runs.iter().map(|(row, _)| combination(&row.id)).collect()).collect();
    let shared: BTreeSet<&str> = sets
        .iter()
        .skip(1)
        .fold(sets.first().cloned().unwrap_or_default(), |acc, s| acc.intersection(s).copied().collect());
    Comparison {
        labels: readings.iter().map(|r| r.label.clone()).collect(),
        dirs: readings.iter().map(|r| r.dirs.iter().map(|d| d.display().to_string()).collect()).collect(),
        protocols: readings.iter().map(|r| r.protocol.clone()).collect(),
        all: readings.iter().map(|r| criteria(&r.runs.iter().collect::<Vec<_>>())).collect(),
        shared_combinations: shared.len(),
        shared: readings
            .iter()
            .map(|r| {
                criteria(&r.runs.iter().filter(|(row, _)| shared.contains(combination(&row.id))).collect::<Vec<_>>())
            })
            .collect(),
    }
}

fn coef_text(c: &Option<Coefficient>) -> String {
    match c {
        None => "not identifiable (too few distinct values)".into(),
        Some(c) => format!(
            "{:.4} [{:.4}, {:.4}], p = {:.3}{}",
            c.estimate,
            c.ci95.0,
            c.ci95.1,
            c.p_value,
            if c.significant() { " (significant)" } else { " (not significant)" }
        ),
    }
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("n/a".into(), |x| format!("{x:.digits$}"))
}

/// Which readings do best on each criterion over `set`: the labels, or "none".
fn winners(set: &[Criteria]) -> Vec<(String, Vec<usize>)> {
    let best_by = |score: &dyn Fn(&Criteria) -> Option<f64>| -> Vec<usize> {
        let s: Vec<Option<f64>> = set.iter().map(score).collect();
        let best = s.iter().flatten().copied().fold(f64::INFINITY, f64::min);
        (0..set.len()).filter(|&i| s[i].is_some_and(|v| v <= best + 1e-12)).collect()
    };
    let sig = |x: &Option<Coefficient>, want: bool| x.as_ref().map(|k| if k.significant() == want { 0.0 } else { 1.0 });
    vec![
        (
            "interior peaks (paper: every curve)".into(),
            best_by(&|k| (k.curves_read > 0).then(|| 1.0 - k.interior_peaks as f64 / k.curves_read as f64)),
        ),
        (
            format!("strength ratio (paper: about {PAPER_RATIO}, {} - {})", PAPER_RATIO_RANGE.0, PAPER_RATIO_RANGE.1),
            best_by(&|k| k.strength_ratio.map(|r| (r / PAPER_RATIO).ln().abs())),
        ),
        (
            format!("E_max / sigma_c_max (paper: about {PAPER_E_OVER_SIGMA})"),
            best_by(&|k| k.e_over_sigma.map(|r| (r / PAPER_E_OVER_SIGMA).ln().abs())),
        ),
        ("mu^2 significant (paper: quadratic in mu)".into(), best_by(&|k| sig(&k.mu2, true))),
        ("no d_crit^2 (paper: linear in d_crit)".into(), best_by(&|k| sig(&k.d_crit2, false))),
        ("no k_t^2 (paper: linear in k_t)".into(), best_by(&|k| sig(&k.k_t2, false))),
    ]
}

fn table(out: &mut String, c: &Comparison, set: &[Criteria]) {
    let _ = writeln!(out, "| criterion | paper | {} |", c.labels.join(" | "));
    let _ = writeln!(out, "|---|---|{}", "---|".repeat(c.labels.len()));
    let row = |out: &mut String, name: &str, paper: &str, f: &dyn Fn(&Criteria) -> String| {
        let cells: Vec<String> = set.iter().map(f).collect();
        let _ = writeln!(out, "| {name} | {paper} | {} |", cells.join(" | "));
    };
    row(out, "runs", "", &|k| k.runs.to_string());
    row(out, "interior peak (falls >= 10 % after the maximum)", "every curve (Fig. 3)", &|k| {
        format!("{} / {}", k.interior_peaks, k.curves_read)
    });
    row(out, "sigma_c(d_crit 0.07) / sigma_c(d_crit 0.01), k_t = 1, mu = 0.1", "about 7 (5 - 8)", &|k| match k
        .strength_pair_mpa
    {
        Some((a, b)) => format!("{} ({a:.0} / {b:.0} MPa)", opt(k.strength_ratio, 2)),
        None => "n/a".into(),
    });
    row(out, "E_max / sigma_c_max", "about 14", &|k| opt(k.e_over_sigma, 1));
    row(out, "mu^2 of sigma_c ~ d_crit + k_t + mu + mu^2 (MPa)", "quadratic", &|k| coef_text(&k.mu2));
    row(out, "d_crit^2 added (MPa)", "linear", &|k| coef_text(&k.d_crit2));
    row(out, "k_t^2 added (MPa)", "linear", &|k| coef_text(&k.k_t2));
    let _ = writeln!(out);
    let mut score = vec![0usize; c.labels.len()];
    let _ = writeln!(out, "Closest to the paper on each criterion:");
    let _ = writeln!(out);
    let criteria = winners(set);
    let n = criteria.len();
    for (name, w) in criteria {
        for &i in &w {
            score[i] += 1;
        }
        let who: Vec<&str> = w.iter().map(|&i| c.labels[i].as_str()).collect();
        let _ = writeln!(out, "* {name}: {}", if who.is_empty() { "none can tell".into() } else { who.join(", ") });
    }
    let tally: Vec<String> = c.labels.iter().zip(&score).map(|(l, s)| format!("{l} {s}")).collect();
    let _ = writeln!(out, "\nCriteria met best (ties count for each): {}.", tally.join(", "));
    let peaked: Vec<usize> = (0..set.len()).filter(|&i| has_peaks(&set[i])).collect();
    let without: Vec<&str> = (0..set.len()).filter(|i| !peaked.contains(i)).map(|i| c.labels[i].as_str()).collect();
    if !without.is_empty() {
        let _ = writeln!(
            out,
            "\nIn {} most curves have no interior peak: its sigma_c is the stress at the end of the test, a lower \
             bound, not the limit load the paper's Fig. 3 marks on every curve, so its other criteria are about \
             another quantity.",
            without.join(", ")
        );
    }
    if let Some(&best) = peaked.iter().max_by_key(|&&i| (score[i], std::cmp::Reverse(i))) {
        let tied = peaked.iter().filter(|&&i| score[i] == score[best]).count() > 1;
        let _ = if peaked.len() == 1 {
            writeln!(
                out,
                "\nOnly in **{}** do the curves peak (at least half of them); it is closest to the paper on {} of {n} criteria.",
                c.labels[best], score[best]
            )
        } else if tied {
            writeln!(
                out,
                "\nAmong the readings whose curves peak (at least half of them): a tie at {} of {n} criteria.",
                score[best]
            )
        } else {
            writeln!(
                out,
                "\nAmong the readings whose curves peak (at least half of them), **{}** is closest to the paper: {} of {n} criteria.",
                c.labels[best], score[best]
            )
        };
    }
}

/// Whether at least half the curves read have an interior peak: the precondition for
/// sigma_c to be a limit load as the paper draws it.
pub fn has_peaks(k: &Criteria) -> bool {
    k.curves_read > 0 && 2 * k.interior_peaks >= k.curves_read
}

/// `compare.md`: the readings, then the criteria on the shared combinations and on all
/// runs.
pub fn markdown(c: &Comparison) -> String {
    let mut out = String::from("# Readings of the paper's experiment compared\n\n");
    let _ = writeln!(
        out,
        "Unit-free criteria read from the paper's figures (src/study/compare.rs; docs/study/README.md): \
         they hold whatever the paper's lost units are.\n"
    );
    for i in 0..c.labels.len() {
        let _ = writeln!(out, "* **{}**: {} ({})", c.labels[i], c.dirs[i].join(", "), c.protocols[i]);
    }
    let _ = writeln!(out, "\n## On the {} combinations every reading has\n", c.shared_combinations);
    table(&mut out, c, &c.shared);
    let _ = writeln!(out, "\n## On all runs of each reading\n");
    table(&mut out, c, &c.all);
    out
}

/// Writes `compare.md` and `compare.json` into `dir` (created if needed).
pub fn write(c: &Comparison, dir: &Path) -> Result<(), StudyError> {
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |e: std::io::Error| StudyError::Io(IoError::at(&p, e))
    };
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let json = serde_json::to_string_pretty(c).expect("plain data") + "\n";
    for (name, text) in [("compare.md", markdown(c)), ("compare.json", json)] {
        let p = dir.join(name);
        crate::output::write_atomic(&p, text.as_bytes()).map_err(io(&p))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interior_peak_needs_a_ten_percent_fall_after_the_maximum() {
        assert!(interior_peak(&[0.0, 5.0, 10.0, 8.9]));
        assert!(!interior_peak(&[0.0, 5.0, 10.0, 9.1]));
        // a fall before the maximum does not count; a maximum at the end is no peak
        assert!(!interior_peak(&[0.0, 5.0, 1.0, 10.0]));
        assert!(!interior_peak(&[]));
        assert_eq!(combination("d_crit=0.05__k_t=1__mu=0.1__r3"), "d_crit=0.05__k_t=1__mu=0.1");
    }

    /// A complete run with these axis values, sigma_c (MPa) and E (GPa).
    fn row(d: f64, k: f64, mu: f64, r: u32, sigma_mpa: f64, e_gpa: f64) -> RunRow {
        let v = serde_json::json!({
            "id": format!("d_crit={d}__k_t={k}__mu={mu}__r{r}"), "index": 0, "realization": r, "seed": r,
            "values": {"d_crit": d, "k_t": k, "mu": mu}, "n_particles": 10,
            "youngs_modulus_pa": e_gpa * 1e9, "sigma_c_pa": sigma_mpa * 1e6, "eps_at_peak": 0.05,
            "peak_at_end_of_curve": false, "e_fit_points": 10, "n_bonds_formed": 10, "broken_tension": 0,
            "broken_shear": 0, "broken_before_loading_tension": 0, "broken_before_loading_shear": 0,
            "final_eps_yy": 0.1, "stop": "eps_max", "dt_s": 1e-9, "wall_speed_m_per_s": 0.2, "steps_total": 1,
            "wall_s": 1.0, "backend": "cpu", "deck_hash": "", "bdem_version": "0", "git_commit": null
        });
        serde_json::from_value(v).expect("a RunRow")
    }

    /// On exactly quadratic data sigma = 100 + 1e4 d + 500 k + 800 mu - 600 mu^2 (MPa) the
    /// criteria are the closed forms: the strength ratio at k = 1, mu = 0.1 is
    /// (100 + 700 + 500 + 80 - 6) / (100 + 100 + 500 + 80 - 6), mu^2 = -600 (significant,
    /// its interval shrinks to rounding), no curvature in d or k (estimates ~0). Tolerance
    /// 1e-8 relative: the least squares of 4 x 5 x 4 exact points by SVD loses a few
    /// digits to the conditioning of the mu, mu^2 columns, not more.
    #[test]
    fn criteria_of_exact_quadratic_data_are_the_closed_forms() {
        let sigma = |d: f64, k: f64, mu: f64| 100.0 + 1e4 * d + 500.0 * k + 800.0 * mu - 600.0 * mu * mu;
        let mut runs = Vec::new();
        for d in [0.01, 0.03, 0.05, 0.07] {
            for k in [0.1, 0.3, 0.5, 0.7, 1.0] {
                for mu in [0.0, 0.1, 0.3, 0.5] {
                    let e = if d == 0.07 && k == 1.0 && mu == 0.5 { 50.0 } else { 5.0 };
                    runs.push((row(d, k, mu, 1, sigma(d, k, mu), e), Some(mu > 0.0)));
                }
            }
        }
        let c = criteria(&runs.iter().collect::<Vec<_>>());
        let rel = |a: f64, b: f64| ((a - b) / b).abs();
        assert_eq!((c.runs, c.curves_read, c.interior_peaks), (80, 80, 60));
        let want = sigma(0.07, 1.0, 0.1) / sigma(0.01, 1.0, 0.1);
        assert!(rel(c.strength_ratio.unwrap(), want) < 1e-12, "{:?} vs {want}", c.strength_ratio);
        let s_max = sigma(0.07, 1.0, 0.5).max(sigma(0.07, 1.0, 0.3));
        assert!(rel(c.e_over_sigma.unwrap(), 50e9 / (s_max * 1e6)) < 1e-12);
        let mu2 = c.mu2.clone().unwrap();
        assert!(rel(mu2.estimate, -600.0) < 1e-8 && mu2.significant(), "{mu2:?}");
        assert!(c.d_crit2.as_ref().unwrap().estimate.abs() < 1e-4 && c.k_t2.as_ref().unwrap().estimate.abs() < 1e-6);
        assert!(has_peaks(&c));
    }
}
