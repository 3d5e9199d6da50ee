//! Ordinary least squares (nalgebra, by SVD) with 95 % confidence intervals from
//! Student's t (statrs), R^2, the mean relative error, and the diagonal of the hat matrix
//! (for leave-one-out cross-validation in closed form).

use super::error::RegressionError;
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
    /// Fitted values of the observations, in their order (not serialised).
    #[serde(skip)]
    pub fitted: Vec<f64>,
    /// Diagonal h_ii of the hat matrix X (X^T X)^-1 X^T, the leverage of each observation
    /// (not serialised): the leave-one-out residual is e_i / (1 - h_ii).
    #[serde(skip)]
    pub leverage: Vec<f64>,
    /// (X^T X)^-1 of the design with its intercept column first, row by row (p x p, not
    /// serialised): the covariance of the coefficients is s^2 times it, and
    /// [`Fit::predict`] reads it for the variance of a prediction.
    #[serde(skip)]
    pub xtx_inv: Vec<Vec<f64>>,
}

/// A prediction of a [`Fit`] at a new point x0 (response units).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Prediction {
    /// yhat = b0 + sum_k b_k x0_k.
    pub value: f64,
    /// Standard error of the fitted mean at x0: s sqrt(x0^T (X^T X)^-1 x0), with
    /// s^2 = RSS / df the residual variance and x0 led by the intercept's 1.
    pub se_mean: f64,
    /// Standard error of a new observation at x0: s sqrt(1 + x0^T (X^T X)^-1 x0).
    pub se_new: f64,
    /// Half-width of the 95 % prediction interval of a new observation: t(0.975, df) se_new.
    pub half_width95: f64,
}

impl Fit {
    /// The coefficient of a term.
    pub fn coef(&self, term: &str) -> Option<&Coefficient> {
        self.coefficients.iter().find(|c| c.term == term)
    }

    /// Residual standard error s = sqrt(RSS / df) (response units).
    pub fn residual_se(&self) -> f64 {
        self.rmse * (self.n as f64 / self.df.max(1) as f64).sqrt()
    }

    /// The fit's prediction at `x` (the term values, without the intercept, in the order of
    /// [`Fit::coefficients`] after the intercept), with the standard errors of the mean and
    /// of a new observation and the 95 % prediction interval's half-width.
    pub fn predict(&self, x: &[f64]) -> Prediction {
        let x0: Vec<f64> = std::iter::once(1.0).chain(x.iter().copied()).collect();
        let value = self.coefficients.iter().zip(&x0).map(|(c, v)| c.estimate * v).sum::<f64>();
        let q: f64 = (0..x0.len())
            .map(|a| (0..x0.len()).map(|b| x0[a] * self.xtx_inv[a][b] * x0[b]).sum::<f64>())
            .sum::<f64>()
            .max(0.0);
        let s = self.residual_se();
        let se_new = s * (1.0 + q).sqrt();
        Prediction { value, se_mean: s * q.sqrt(), se_new, half_width95: self.t_crit * se_new }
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
) -> Result<Fit, RegressionError> {
    let n = y.len();
    let p = names.len() + 1;
    if n <= p {
        return Err(RegressionError::TooFewObservations {
            response: response.to_string(),
            observations: n,
            coefficients: p,
        });
    }
    let x = DMatrix::from_fn(n, p, |i, j| if j == 0 { 1.0 } else { columns[j - 1][i] });
    let yv = DVector::from_column_slice(y);
    let svd = x.clone().svd(true, true);
    let smax = svd.singular_values.max();
    if svd.rank(1e-10 * smax.max(f64::MIN_POSITIVE)) < p {
        return Err(RegressionError::Collinear { response: response.to_string(), terms: names.to_vec() });
    }
    let beta =
        svd.solve(&yv, 0.0).map_err(|message| RegressionError::Solve { response: response.to_string(), message })?;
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
        fitted: fitted.iter().copied().collect(),
        // H = U U^T for the thin SVD of a full-rank X, so h_ii = sum_k U_ik^2.
        leverage: {
            let u = svd.u.as_ref().expect("computed");
            (0..n).map(|i| (0..p).map(|k| u[(i, k)] * u[(i, k)]).sum()).collect()
        },
        xtx_inv: (0..p).map(|a| (0..p).map(|b| cov[(a, b)]).collect()).collect(),
    })
}

/// Polynomial of `degree` through points (x, y): the fit, or None with too few points.
pub fn poly_fit(points: &[(f64, f64)], degree: usize, realizations: u32) -> Option<Fit> {
    let names: Vec<String> = (1..=degree).map(|d| if d == 1 { "x".into() } else { format!("x^{d}") }).collect();
    let cols: Vec<Vec<f64>> = (1..=degree).map(|d| points.iter().map(|p| p.0.powi(d as i32)).collect()).collect();
    let y: Vec<f64> = points.iter().map(|p| p.1).collect();
    ols("y", &names, &cols, &y, realizations).ok()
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

    /// The prediction at a design point of the hand case above: x0 = 3 (the mean of x),
    /// yhat = 0.6 + 0.8 * 3 = 3.0, x0^T (X^T X)^-1 x0 = 1/n + (x0 - xbar)^2 / Sxx = 1/5,
    /// s^2 = 3.6 / 3 = 1.2: se_mean = sqrt(0.24), se_new = sqrt(1.44) = 1.2.
    #[test]
    fn prediction_interval_matches_hand_computation() {
        let f = ols("y", &["x".into()], &[vec![1.0, 2.0, 3.0, 4.0, 5.0]], &[1.0, 3.0, 2.0, 5.0, 4.0], 1).unwrap();
        let p = f.predict(&[3.0]);
        assert!((p.value - 3.0).abs() < 1e-12, "{p:?}");
        assert!((p.se_mean - 0.24f64.sqrt()).abs() < 1e-12, "{p:?}");
        assert!((p.se_new - 1.2).abs() < 1e-12, "{p:?}");
        assert!((p.half_width95 - 3.182446 * 1.2).abs() < 1e-5, "{p:?}");
        // Away from the centre: x0 = 5, 1/5 + 4/10 = 0.6.
        let p = f.predict(&[5.0]);
        assert!((p.se_mean - (1.2f64 * 0.6).sqrt()).abs() < 1e-12, "{p:?}");
    }

    #[test]
    fn collinear_and_too_small_designs_are_refused() {
        let x = vec![1.0, 2.0, 3.0, 4.0];
        let e = ols("y", &["a".into(), "b".into()], &[x.clone(), x.clone()], &[1.0, 2.0, 3.0, 5.0], 1)
            .unwrap_err()
            .to_string();
        assert!(e.contains("collinear"), "{e}");
        let e = ols("y", &["a".into()], &[vec![1.0, 2.0]], &[1.0, 2.0], 1).unwrap_err().to_string();
        assert!(e.contains("cannot fit"), "{e}");
    }
}
