//! Measurements of MODEL.md §7: strain, the derived strength sigma_c and Young's modulus E.
//!
//! The stress tensors themselves come from [`crate::system::System::material_stress`]
//! (Potyondy & Cundall average over the sample) and the top-wall reaction.
//!
//! * eps_yy = (h0 - h) / h0, h the distance between the inner surfaces of the bottom and
//!   top walls, h0 its value when compression starts.
//! * sigma_c = max over the curve of sigma_yy(eps_yy).
//! * E = slope of the least-squares line through the points of the ascending branch
//!   (before the peak) with sigma_c/4 < sigma < 3 sigma_c/4.

use crate::math::Real;
use serde::Serialize;

/// Strength and modulus of one stress-strain curve.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CurveProperties {
    /// Compressive strength sigma_c (Pa): the curve's maximum.
    pub sigma_c_pa: Real,
    /// Strain at the maximum (-).
    pub eps_at_peak: Real,
    /// Index of the maximum in the curve.
    pub peak_index: usize,
    /// Young's modulus E (Pa), the fitted slope; None when fewer than 2 points fall in the band.
    pub youngs_modulus_pa: Option<Real>,
    /// Intercept of the fitted line (Pa) (sigma = E eps + intercept).
    pub fit_intercept_pa: Option<Real>,
    /// Number of points in the fit band.
    pub fit_points: usize,
}

/// Least-squares slope and intercept of y on x; None for fewer than 2 distinct x.
pub fn least_squares(x: &[Real], y: &[Real]) -> Option<(Real, Real)> {
    let n = x.len().min(y.len());
    if n < 2 {
        return None;
    }
    let mx = x[..n].iter().sum::<Real>() / n as Real;
    let my = y[..n].iter().sum::<Real>() / n as Real;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for k in 0..n {
        sxy += (x[k] - mx) * (y[k] - my);
        sxx += (x[k] - mx) * (x[k] - mx);
    }
    if sxx <= 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    Some((slope, my - slope * mx))
}

/// sigma_c, the strain at the peak and E from a curve (eps ascending, sigma in Pa).
/// Non-finite points are ignored. Returns None for an empty curve.
pub fn curve_properties(eps: &[Real], sigma: &[Real]) -> Option<CurveProperties> {
    let n = eps.len().min(sigma.len());
    let mut peak: Option<usize> = None;
    for k in 0..n {
        if sigma[k].is_finite() && eps[k].is_finite() && peak.is_none_or(|p| sigma[k] > sigma[p]) {
            peak = Some(k);
        }
    }
    let pk = peak?;
    let sc = sigma[pk];
    let (lo, hi) = (0.25 * sc, 0.75 * sc);
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    for k in 0..pk {
        if sigma[k] > lo && sigma[k] < hi && eps[k].is_finite() {
            xs.push(eps[k]);
            ys.push(sigma[k]);
        }
    }
    let fit = least_squares(&xs, &ys);
    Some(CurveProperties {
        sigma_c_pa: sc,
        eps_at_peak: eps[pk],
        peak_index: pk,
        youngs_modulus_pa: fit.map(|f| f.0),
        fit_intercept_pa: fit.map(|f| f.1),
        fit_points: xs.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A line with a known slope and a drop after the peak: E is the slope exactly (to
    /// 1e-9 relative), sigma_c and the peak strain are the curve's maximum.
    #[test]
    fn modulus_of_a_piecewise_linear_curve() {
        let eps: Vec<Real> = (0..200).map(|k| k as Real * 1e-4).collect();
        let sigma: Vec<Real> = eps
            .iter()
            .map(|&e| if e <= 0.01 { 5e10 * e + 1e6 } else { 5e10 * 0.01 + 1e6 - 3e10 * (e - 0.01) })
            .collect();
        let p = curve_properties(&eps, &sigma).unwrap();
        assert!((p.youngs_modulus_pa.unwrap() - 5e10).abs() < 1e-9 * 5e10);
        assert!((p.fit_intercept_pa.unwrap() - 1e6).abs() < 1e-3 * 1e6);
        assert_eq!(p.peak_index, 100);
        assert!((p.sigma_c_pa - 5.01e8).abs() < 1.0);
        // Band sigma_c/4 .. 3 sigma_c/4 on the ascending branch: 50 points.
        assert_eq!(p.fit_points, 50);
    }

    /// Degenerate curves give no modulus rather than a wrong number.
    #[test]
    fn degenerate_curves() {
        assert!(curve_properties(&[], &[]).is_none());
        let p = curve_properties(&[0.0, 1e-3], &[0.0, 1.0]).unwrap();
        assert_eq!(p.youngs_modulus_pa, None);
        assert!(least_squares(&[1.0, 1.0], &[1.0, 2.0]).is_none());
    }
}
