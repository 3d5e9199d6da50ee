//! The regressions of the study, and how many realizations a study would need.
//!
//! * [`mod@ols`]: ordinary least squares (nalgebra, by SVD) with 95 % confidence intervals
//!   from Student's t (statrs), R^2, the mean relative error and the leverages;
//! * [`terms`]: the terms of a model (axes, squares, logarithms and their products);
//! * [`panel`]: the models of `[regression]` fitted side by side, on the runs and on the
//!   combination means, with the error measures, the noise floor and the best model.
//!
//! Units: sigma_c in MPa, E in GPa, the axes as the deck has them (d_crit in R_max, k_t in
//! k_r, mu). The paper fits sigma_c as linear in d_crit and k_t and quadratic in mu and
//! gives its error as 4.83 % without defining it; [`panel`] computes several readings of
//! it (the mean absolute percentage error on the runs, on the combination means, the rms
//! residual over the mean, ...).

mod error;
pub mod ols;
pub mod panel;
pub mod terms;

pub use error::RegressionError;
pub use ols::{ols, poly_fit, t_quantile, Coefficient, Fit, Prediction, CONFIDENCE};
pub use terms::{Term, TermError};

use super::spec::{same_value, Quantity, StudySpec};
use super::store::RunRow;

/// The response of a row in the regression's units: sigma_c in MPa, E in GPa (None when
/// the run has no E).
pub fn response(row: &RunRow, q: Quantity) -> Option<f64> {
    match q {
        Quantity::SigmaC => Some(row.sigma_c_pa / 1e6),
        Quantity::E => row.youngs_modulus_pa.map(|e| e / 1e9),
    }
}

/// Distinct values of an axis among the rows, ascending.
pub fn distinct(rows: &[RunRow], axis: &str) -> Vec<f64> {
    distinct_of(&rows.iter().collect::<Vec<_>>(), axis)
}

/// [`distinct`] over borrowed rows.
pub fn distinct_of(rows: &[&RunRow], axis: &str) -> Vec<f64> {
    let mut v: Vec<f64> = Vec::new();
    for r in rows {
        let x = r.value(axis);
        if x.is_finite() && !v.iter().any(|&w| same_value(w, x)) {
            v.push(x);
        }
    }
    v.sort_by(f64::total_cmp);
    v
}

/// Fits `q` (linear response) on `terms` (see [`terms`]) over the given rows that have
/// it, one observation per run. A linear or log factor needs 2 distinct values of its axis
/// in the data and a square 3; terms with a factor short of that are dropped and listed in
/// [`Fit::dropped`].
pub fn fit_terms(spec: &StudySpec, rows: &[RunRow], q: Quantity, terms: &[String]) -> Result<Fit, RegressionError> {
    let use_rows: Vec<&RunRow> = rows.iter().filter(|r| response(r, q).is_some_and(f64::is_finite)).collect();
    let y: Vec<f64> = use_rows.iter().map(|r| response(r, q).expect("filtered")).collect();
    let parsed = parse_terms(terms)?;
    let (kept, dropped) = estimable(&parsed, &use_rows);
    let (names, cols) = design(&kept, &use_rows);
    let mut f = ols(q.label(), &names, &cols, &y, spec.realizations)?;
    f.dropped = dropped;
    Ok(f)
}

/// Parses every term (the error names the term and what a term may be).
pub fn parse_terms(terms: &[String]) -> Result<Vec<Term>, RegressionError> {
    terms.iter().map(|t| Term::parse(t).map_err(|error| RegressionError::Term { term: t.clone(), error })).collect()
}

/// The terms estimable on these rows, and the dropped ones with the reason: each factor's
/// axis needs [`terms::Factor::distinct_needed`] distinct values among the rows.
pub fn estimable(terms: &[Term], rows: &[&RunRow]) -> (Vec<Term>, Vec<(String, String)>) {
    let mut kept = Vec::new();
    let mut dropped = Vec::new();
    'terms: for t in terms {
        for f in &t.factors {
            let k = distinct_of(rows, f.axis()).len();
            let need = f.distinct_needed();
            if k < need {
                dropped.push((
                    t.text.clone(),
                    format!("{} has {k} distinct value(s) in the data, the term needs {need}", f.axis()),
                ));
                continue 'terms;
            }
        }
        kept.push(t.clone());
    }
    (kept, dropped)
}

/// The names and columns of the design matrix (without the intercept) of `terms` on `rows`.
pub fn design(terms: &[Term], rows: &[&RunRow]) -> (Vec<String>, Vec<Vec<f64>>) {
    let names = terms.iter().map(|t| t.text.clone()).collect();
    let cols = terms.iter().map(|t| rows.iter().map(|r| t.eval(|a| r.value(a))).collect()).collect();
    (names, cols)
}

/// Mean of `q` at each value of `axis`, over all other axes and realizations:
/// (value, mean, runs), ascending in value.
pub fn marginal_means(rows: &[RunRow], axis: &str, q: Quantity) -> Vec<(f64, f64, usize)> {
    distinct(rows, axis)
        .into_iter()
        .map(|v| {
            let ys: Vec<f64> =
                rows.iter().filter(|r| same_value(r.value(axis), v)).filter_map(|r| response(r, q)).collect();
            let m = if ys.is_empty() { f64::NAN } else { ys.iter().sum::<f64>() / ys.len() as f64 };
            (v, m, ys.len())
        })
        .collect()
}

/// Scatter between realizations of one combination: the root mean square over the
/// combinations (with at least 2 runs) of their coefficient of variation s / |mean|, and
/// the number of such combinations. None when no combination has 2 runs.
pub fn pooled_cv(spec: &StudySpec, rows: &[RunRow], q: Quantity) -> Option<(f64, usize)> {
    let mut groups: std::collections::BTreeMap<String, Vec<f64>> = Default::default();
    for r in rows {
        if let Some(y) = response(r, q) {
            let key: Vec<String> = spec.axes.iter().map(|a| format!("{}", r.value(&a.name))).collect();
            groups.entry(key.join(",")).or_default().push(y);
        }
    }
    let cvs: Vec<f64> = groups
        .values()
        .filter(|g| g.len() >= 2)
        .filter_map(|g| {
            let m = g.iter().sum::<f64>() / g.len() as f64;
            let var = g.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (g.len() - 1) as f64;
            (m != 0.0).then(|| var.sqrt() / m.abs())
        })
        .collect();
    if cvs.is_empty() {
        return None;
    }
    Some(((cvs.iter().map(|c| c * c).sum::<f64>() / cvs.len() as f64).sqrt(), cvs.len()))
}

/// Smallest number of realizations n (2 ..= 100000) for which the 95 % interval of a
/// combination's mean is within `rel` of the mean, for a coefficient of variation `cv`:
/// t(0.975, n - 1) cv / sqrt(n) <= rel.
pub fn realizations_for_precision(cv: f64, rel: f64) -> Option<u64> {
    (2..=100_000u64).find(|&n| t_quantile(n as usize - 1) * cv / (n as f64).sqrt() <= rel)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// t(0.975, n - 1) 0.1 / sqrt(n) <= 0.05 first at n = 18 (t(0.975, 17) = 2.110,
    /// 2.110 * 0.1 / 4.243 = 0.0497; n = 17: 2.120 * 0.1 / 4.123 = 0.0514).
    #[test]
    fn realizations_for_a_five_percent_interval() {
        assert_eq!(realizations_for_precision(0.1, 0.05), Some(18));
    }
}
