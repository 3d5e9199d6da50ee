//! The surrogate: one least-squares model per target of ln(quantity) on the free
//! parameters' unit coordinates u, fitted on the points measured so far (one observation
//! per point: the mean over its realizations).
//!
//! ln y = b0 + sum_k b_k u_k                                   (linear: log-linear in u)
//! ln y = b0 + sum_k b_k u_k + sum_{k <= l} b_kl u_k u_l      (quadratic)
//!
//! With a log-scale parameter u is affine in ln x, so the linear form is a power law
//! y = A prod x_k^a_k, the form the study's log-linear panel fits to sigma_c and E
//! (src/study/regression). The quadratic is used once there are at least 2 more points
//! than its (d + 1)(d + 2) / 2 coefficients, the linear form from d + 2 points. The
//! fit is the study's [`crate::study::regression::ols()`]; its residual standard error s
//! (of ln y, so about a relative error) and the 95 % prediction interval
//! ln y0 +- t(0.975, df) s sqrt(1 + x0^T (X^T X)^-1 x0) come with every prediction.

use crate::study::regression::{ols, Fit, RegressionError};
use serde::Serialize;

/// The form of a surrogate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Form {
    /// ln y linear in u (d + 1 coefficients).
    Linear,
    /// ln y quadratic in u with every product (d + 1)(d + 2) / 2 coefficients.
    Quadratic,
}

impl Form {
    /// The form in words, as the report names it: "ln y linear in u" or "ln y quadratic
    /// in u".
    pub fn words(self) -> &'static str {
        match self {
            Form::Linear => "ln y linear in u",
            Form::Quadratic => "ln y quadratic in u",
        }
    }

    /// Coefficients of the form in d dimensions, intercept included.
    pub fn coefficients(self, d: usize) -> usize {
        match self {
            Form::Linear => d + 1,
            Form::Quadratic => (d + 1) * (d + 2) / 2,
        }
    }

    /// The term names (without the intercept) over the parameter names.
    pub fn terms(self, names: &[String]) -> Vec<String> {
        let mut t: Vec<String> = names.to_vec();
        if self == Form::Quadratic {
            for k in 0..names.len() {
                for l in k..names.len() {
                    t.push(if k == l { format!("{}^2", names[k]) } else { format!("{}*{}", names[k], names[l]) });
                }
            }
        }
        t
    }

    /// The term values at u, in the order of [`Form::terms`].
    pub fn features(self, u: &[f64]) -> Vec<f64> {
        let mut f: Vec<f64> = u.to_vec();
        if self == Form::Quadratic {
            for k in 0..u.len() {
                for l in k..u.len() {
                    f.push(u[k] * u[l]);
                }
            }
        }
        f
    }
}

/// A prediction of one quantity at a point.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Predicted {
    /// exp(ln yhat) (SI units): the median of y under a log-normal scatter.
    pub value: f64,
    /// Standard error of the fitted ln y (about the relative error of the point's mean).
    pub ln_se_mean: f64,
    /// Lower end of the 95 % prediction interval of a new point's mean (SI units).
    pub low95: f64,
    /// Upper end of it.
    pub high95: f64,
}

/// One target's surrogate.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Surrogate {
    /// Linear or quadratic.
    pub form: Form,
    /// The least-squares fit of ln y (its coefficients with standard errors and 95 %
    /// intervals, R^2, rmse, the residual degrees of freedom).
    pub fit: Fit,
    /// Residual standard error of ln y, s = sqrt(RSS / df).
    pub residual_se_ln: f64,
}

/// Why no surrogate could be fitted ([`fit`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SurrogateError {
    /// Fewer usable points than the linear form needs (d + 2).
    #[error("{points} points with a positive value, the linear surrogate needs {needed}")]
    TooFewPoints {
        /// Points with a finite value > 0.
        points: usize,
        /// Points the linear form needs.
        needed: usize,
    },
    /// The least squares of the last form tried failed (collinear points, ...).
    #[error(transparent)]
    Fit(#[from] RegressionError),
}

/// Fits ln y on the points `(u, y)` (y > 0, SI units; others are skipped), the quadratic
/// when there are enough points for it (and it is not collinear), else the linear form.
/// `names` are the parameters' names; `realizations` those behind each mean (for the
/// fit's bookkeeping). Err when there are fewer than d + 2 usable points.
pub fn fit(names: &[String], points: &[(Vec<f64>, f64)], realizations: u32) -> Result<Surrogate, SurrogateError> {
    let d = names.len();
    let pts: Vec<&(Vec<f64>, f64)> = points.iter().filter(|p| p.1.is_finite() && p.1 > 0.0).collect();
    let n = pts.len();
    let y: Vec<f64> = pts.iter().map(|p| p.1.ln()).collect();
    let mut last_err = SurrogateError::TooFewPoints { points: n, needed: d + 2 };
    for form in [Form::Quadratic, Form::Linear] {
        if n < form.coefficients(d) + if form == Form::Quadratic { 2 } else { 1 } {
            continue;
        }
        let terms = form.terms(names);
        let feats: Vec<Vec<f64>> = pts.iter().map(|p| form.features(&p.0)).collect();
        let cols: Vec<Vec<f64>> = (0..terms.len()).map(|j| feats.iter().map(|f| f[j]).collect()).collect();
        match ols("ln y", &terms, &cols, &y, realizations) {
            Ok(f) => {
                let residual_se_ln = f.residual_se();
                return Ok(Surrogate { form, fit: f, residual_se_ln });
            }
            Err(e) => last_err = SurrogateError::Fit(e),
        }
    }
    Err(last_err)
}

impl Surrogate {
    /// The prediction at u.
    pub fn predict(&self, u: &[f64]) -> Predicted {
        let p = self.fit.predict(&self.form.features(u));
        // The mean of a new point: the fitted mean's error and the scatter of a point
        // about the surface (the residuals' s), as for a new observation.
        Predicted {
            value: p.value.exp(),
            ln_se_mean: p.se_mean,
            low95: (p.value - p.half_width95).exp(),
            high95: (p.value + p.half_width95).exp(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::lhs::latin_hypercube;

    fn names() -> Vec<String> {
        vec!["a".into(), "b".into()]
    }

    /// A known log-linear law y = 3e8 exp(1.5 u_a - 0.7 u_b) is recovered from 6 exact
    /// points (linear form: 6 < 6 + 2) to rounding: coefficients within 1e-10, and a
    /// prediction at a new point within 1e-10 relative.
    #[test]
    fn recovers_a_known_log_linear_law() {
        let law = |u: &[f64]| 3e8 * (1.5 * u[0] - 0.7 * u[1]).exp();
        let pts: Vec<(Vec<f64>, f64)> = latin_hypercube(6, 2, 3).into_iter().map(|u| (u.clone(), law(&u))).collect();
        let s = fit(&names(), &pts, 3).unwrap();
        assert_eq!(s.form, Form::Linear);
        let c = &s.fit.coefficients;
        assert!((c[0].estimate - 3e8f64.ln()).abs() < 1e-10, "{c:?}");
        assert!((c[1].estimate - 1.5).abs() < 1e-10 && (c[2].estimate + 0.7).abs() < 1e-10, "{c:?}");
        let p = s.predict(&[0.3, 0.9]);
        assert!((p.value / law(&[0.3, 0.9]) - 1.0).abs() < 1e-10, "{p:?}");
        assert!(p.low95 <= p.value && p.value <= p.high95);
    }

    /// With 8 points the quadratic is fitted; on a law with a u_a u_b term plus a
    /// log scatter of amplitude 2.8 % (rms 2 %) (deterministic pseudo-noise) the prediction interval at each
    /// of 50 new points holds the true law at all but a few (95 % nominal: at least
    /// 40 of 50, a loose bound for 2 residual degrees of freedom), and s is of the
    /// order of the 2 % scatter (within a factor 4).
    #[test]
    fn quadratic_with_noise_has_honest_intervals() {
        let law = |u: &[f64]| 1e9 * (0.8 * u[0] + 0.4 * u[1] + 0.5 * u[0] * u[1]).exp();
        let noise = |i: usize| 0.028 * (i as f64 * 2.39996).sin();
        let pts: Vec<(Vec<f64>, f64)> = latin_hypercube(12, 2, 1)
            .into_iter()
            .enumerate()
            .map(|(i, u)| (u.clone(), law(&u) * noise(i).exp()))
            .collect();
        let s = fit(&names(), &pts, 3).unwrap();
        assert_eq!(s.form, Form::Quadratic);
        assert!(s.residual_se_ln > 0.005 && s.residual_se_ln < 0.08, "{}", s.residual_se_ln);
        let inside = latin_hypercube(50, 2, 9)
            .iter()
            .filter(|u| {
                let p = s.predict(u);
                p.low95 <= law(u) && law(u) <= p.high95
            })
            .count();
        assert!(inside >= 40, "{inside} of 50");
    }

    #[test]
    fn too_few_points_is_an_error() {
        let pts = vec![(vec![0.1, 0.2], 1.0), (vec![0.5, 0.5], 2.0), (vec![0.9, 0.1], 0.0)];
        let e = fit(&names(), &pts, 1).unwrap_err().to_string();
        assert!(e.contains("2 points with a positive value, the linear surrogate needs 4"), "{e}");
    }
}
