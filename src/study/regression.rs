//! The regressions of the study: ordinary least squares (nalgebra, by SVD) with 95 %
//! confidence intervals from Student's t (statrs), R^2 and the mean relative error, and
//! how many realizations a study would need.
//!
//! Units: sigma_c in MPa, E in GPa, the axes as the deck has them (d_crit in R_max, k_t in
//! k_r, mu). The paper fits sigma_c as linear in d_crit and k_t and quadratic in mu and
//! gives its error as 4.83 %; we read that error as the mean relative error
//! mean_i |y_i - yhat_i| / |y_i| over the runs (the paper does not define it).

use super::spec::{same_value, Quantity, StudySpec};
use super::store::RunRow;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;
use statrs::distribution::{ContinuousCDF, StudentsT};

/// Two-sided confidence level of the intervals.
pub const CONFIDENCE: f64 = 0.95;

/// One coefficient of a fit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Coefficient {
    /// "intercept", an axis name, or `name^2`.
    pub term: String,
    /// Estimate (response units per term unit).
    pub estimate: f64,
    /// Standard error.
    pub std_error: f64,
    /// 95 % confidence interval (low, high).
    pub ci95: (f64, f64),
    /// t = estimate / std_error.
    pub t_value: f64,
    /// Two-sided p-value of t.
    pub p_value: f64,
    /// Realizations per combination at which the 95 % interval of this coefficient would
    /// exclude 0, if the estimate and the scatter stayed as they are: R |t_crit SE / b|^2
    /// (the standard error shrinks as 1/sqrt(R)); None for the intercept or b = 0.
    pub realizations_for_significance: Option<u64>,
}

impl Coefficient {
    /// Whether the 95 % interval excludes 0.
    pub fn significant(&self) -> bool {
        self.ci95.0 > 0.0 || self.ci95.1 < 0.0
    }
}

/// An ordinary least-squares fit y = b0 + sum_k b_k x_k.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Fit {
    /// What was fitted, with its unit.
    pub response: String,
    /// The coefficients, the intercept first.
    pub coefficients: Vec<Coefficient>,
    /// Observations.
    pub n: usize,
    /// Residual degrees of freedom n - p.
    pub df: usize,
    /// Coefficient of determination.
    pub r2: f64,
    /// Adjusted R^2.
    pub adj_r2: f64,
    /// Root mean square of the residuals (response units).
    pub rmse: f64,
    /// mean |y - yhat| / |y| over the observations (y = 0 skipped).
    pub mean_relative_error: f64,
    /// Student's t quantile of the intervals (df degrees of freedom).
    pub t_crit: f64,
    /// Terms asked for but left out, with the reason (an axis with too few values).
    pub dropped: Vec<(String, String)>,
}

impl Fit {
    /// The coefficient of a term.
    pub fn coef(&self, term: &str) -> Option<&Coefficient> {
        self.coefficients.iter().find(|c| c.term == term)
    }
}

/// Student's t quantile for a two-sided 95 % interval with `df` degrees of freedom.
pub fn t_quantile(df: usize) -> f64 {
    StudentsT::new(0.0, 1.0, df.max(1) as f64).expect("df >= 1").inverse_cdf(0.5 + CONFIDENCE / 2.0)
}

/// Least squares of `y` on the `columns` (named `names`) plus an intercept. `realizations`
/// is the realizations per combination behind the data, for
/// [`Coefficient::realizations_for_significance`].
pub fn ols(
    response: &str,
    names: &[String],
    columns: &[Vec<f64>],
    y: &[f64],
    realizations: u32,
) -> Result<Fit, String> {
    let n = y.len();
    let p = names.len() + 1;
    if n <= p {
        return Err(format!("{response}: {n} observations cannot fit {p} coefficients (need more than {p})"));
    }
    let x = DMatrix::from_fn(n, p, |i, j| if j == 0 { 1.0 } else { columns[j - 1][i] });
    let yv = DVector::from_column_slice(y);
    let svd = x.clone().svd(true, true);
    let smax = svd.singular_values.max();
    if svd.rank(1e-10 * smax.max(f64::MIN_POSITIVE)) < p {
        return Err(format!("{response}: the terms {} are collinear in this data", names.join(", ")));
    }
    let beta = svd.solve(&yv, 0.0).map_err(|e| format!("{response}: {e}"))?;
    let fitted = &x * &beta;
    let resid = &yv - &fitted;
    let rss = resid.norm_squared();
    let mean = yv.mean();
    let tss: f64 = y.iter().map(|v| (v - mean) * (v - mean)).sum();
    let df = n - p;
    let sigma2 = rss / df as f64;
    // (X^T X)^-1 = V S^-2 V^T.
    let v_t = svd.v_t.as_ref().expect("computed");
    let s = &svd.singular_values;
    let cov = DMatrix::from_fn(p, p, |a, b| (0..p).map(|k| v_t[(k, a)] * v_t[(k, b)] / (s[k] * s[k])).sum::<f64>());
    let t_crit = t_quantile(df);
    let tdist = StudentsT::new(0.0, 1.0, df as f64).expect("df >= 1");
    let mut coefficients = Vec::with_capacity(p);
    for j in 0..p {
        let b = beta[j];
        let se = (sigma2 * cov[(j, j)]).max(0.0).sqrt();
        let t = if se > 0.0 { b / se } else { f64::INFINITY * b.signum() };
        let pv = if se > 0.0 { 2.0 * (1.0 - tdist.cdf(t.abs())) } else { 0.0 };
        let need = if j > 0 && b != 0.0 {
            Some((f64::from(realizations) * (t_crit * se / b).powi(2)).ceil().max(1.0) as u64)
        } else {
            None
        };
        coefficients.push(Coefficient {
            term: if j == 0 { "intercept".into() } else { names[j - 1].clone() },
            estimate: b,
            std_error: se,
            ci95: (b - t_crit * se, b + t_crit * se),
            t_value: t,
            p_value: pv,
            realizations_for_significance: need,
        });
    }
    let rel: Vec<f64> = (0..n).filter(|&i| y[i] != 0.0).map(|i| (resid[i] / y[i]).abs()).collect();
    let r2 = if tss > 0.0 { 1.0 - rss / tss } else { f64::NAN };
    Ok(Fit {
        response: response.to_string(),
        coefficients,
        n,
        df,
        r2,
        adj_r2: 1.0 - (1.0 - r2) * (n - 1) as f64 / df as f64,
        rmse: (rss / n as f64).sqrt(),
        mean_relative_error: if rel.is_empty() { f64::NAN } else { rel.iter().sum::<f64>() / rel.len() as f64 },
        t_crit,
        dropped: Vec::new(),
    })
}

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

/// Fits `q` on `terms` (axis names or `name^2`) over the rows that have it. A linear term
/// needs 2 distinct values of its axis in the data and a square 3; others are dropped and
/// listed in [`Fit::dropped`].
pub fn fit_terms(spec: &StudySpec, rows: &[RunRow], q: Quantity, terms: &[String]) -> Result<Fit, String> {
    let use_rows: Vec<&RunRow> = rows.iter().filter(|r| response(r, q).is_some_and(f64::is_finite)).collect();
    let y: Vec<f64> = use_rows.iter().map(|r| response(r, q).expect("filtered")).collect();
    let mut names = Vec::new();
    let mut cols = Vec::new();
    let mut dropped = Vec::new();
    let owned: Vec<RunRow> = use_rows.iter().map(|r| (*r).clone()).collect();
    for t in terms {
        let (axis, square) = match t.strip_suffix("^2") {
            Some(a) => (a, true),
            None => (t.as_str(), false),
        };
        let k = distinct(&owned, axis).len();
        let need = if square { 3 } else { 2 };
        if k < need {
            dropped.push((t.clone(), format!("{axis} has {k} distinct value(s) in the data, the term needs {need}")));
            continue;
        }
        names.push(t.clone());
        cols.push(use_rows.iter().map(|r| if square { r.value(axis).powi(2) } else { r.value(axis) }).collect());
    }
    let label = match q {
        Quantity::SigmaC => "sigma_c (MPa)",
        Quantity::E => "E (GPa)",
    };
    let mut f = ols(label, &names, &cols, &y, spec.realizations)?;
    f.dropped = dropped;
    Ok(f)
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

/// Polynomial of `degree` through points (x, y): the fit, or None with too few points.
pub fn poly_fit(points: &[(f64, f64)], degree: usize, realizations: u32) -> Option<Fit> {
    let names: Vec<String> = (1..=degree).map(|d| if d == 1 { "x".into() } else { format!("x^{d}") }).collect();
    let cols: Vec<Vec<f64>> = (1..=degree).map(|d| points.iter().map(|p| p.0.powi(d as i32)).collect()).collect();
    let y: Vec<f64> = points.iter().map(|p| p.1).collect();
    ols("y", &names, &cols, &y, realizations).ok()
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

    /// Exact data: the coefficients come back and R^2 = 1.
    #[test]
    fn exact_plane_is_recovered() {
        let x1: Vec<f64> = (0..20).map(|i| (i % 5) as f64).collect();
        let x2: Vec<f64> = (0..20).map(|i| (i / 5) as f64 * 0.1).collect();
        let y: Vec<f64> = (0..20).map(|i| 2.0 + 3.0 * x1[i] - 7.0 * x2[i]).collect();
        let f = ols("y", &["a".into(), "b".into()], &[x1, x2], &y, 5).unwrap();
        assert!((f.coefficients[0].estimate - 2.0).abs() < 1e-12);
        assert!((f.coef("a").unwrap().estimate - 3.0).abs() < 1e-12);
        assert!((f.coef("b").unwrap().estimate + 7.0).abs() < 1e-11);
        assert!((f.r2 - 1.0).abs() < 1e-12 && f.mean_relative_error < 1e-12);
    }

    /// Against a textbook case computed by hand: y = (1, 3, 2, 5, 4) on x = (1 .. 5):
    /// slope 0.8, intercept 0.6, RSS = 3.6, se(slope) = sqrt(1.2 / 10) = 0.34641,
    /// t(0.975, 3) = 3.18245.
    #[test]
    fn simple_line_matches_hand_computation() {
        let x = vec![1.0, 2.0, 3.0, 4.0, 5.0];
        let y = vec![1.0, 3.0, 2.0, 5.0, 4.0];
        let f = ols("y", &["x".into()], &[x], &y, 1).unwrap();
        let b = f.coef("x").unwrap();
        assert!((b.estimate - 0.8).abs() < 1e-12);
        assert!((f.coefficients[0].estimate - 0.6).abs() < 1e-12);
        assert!((b.std_error - 0.12f64.sqrt()).abs() < 1e-12);
        assert!((f.t_crit - 3.182446).abs() < 1e-5, "{}", f.t_crit);
        assert!((b.ci95.0 - (0.8 - 3.182446 * 0.12f64.sqrt())).abs() < 1e-5);
        assert!((f.r2 - (1.0 - 3.6 / 10.0)).abs() < 1e-12);
        // t = 2.3094 with 3 df: two-sided p = 0.1041.
        assert!((b.p_value - 0.1041).abs() < 1e-3, "{}", b.p_value);
        assert!(!b.significant());
        // R (t_crit se / b)^2 = 1 * (3.182446 * 0.34641 / 0.8)^2 = 1.899 -> 2.
        assert_eq!(b.realizations_for_significance, Some(2));
    }

    #[test]
    fn collinear_and_too_small_designs_are_refused() {
        let x = vec![1.0, 2.0, 3.0, 4.0];
        let e = ols("y", &["a".into(), "b".into()], &[x.clone(), x.clone()], &[1.0, 2.0, 3.0, 5.0], 1).unwrap_err();
        assert!(e.contains("collinear"), "{e}");
        let e = ols("y", &["a".into()], &[vec![1.0, 2.0]], &[1.0, 2.0], 1).unwrap_err();
        assert!(e.contains("cannot fit"), "{e}");
    }

    /// t(0.975, n - 1) 0.1 / sqrt(n) <= 0.05 first at n = 18 (t(0.975, 17) = 2.110,
    /// 2.110 * 0.1 / 4.243 = 0.0497; n = 17: 2.120 * 0.1 / 4.123 = 0.0514).
    #[test]
    fn realizations_for_a_five_percent_interval() {
        assert_eq!(realizations_for_precision(0.1, 0.05), Some(18));
    }
}
