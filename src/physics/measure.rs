//! Measurements of docs/model.md §7: strain, the derived strength sigma_c and Young's modulus E.
//!
//! The stress tensors themselves are [`stress`]'s: the Potyondy & Cundall average over the
//! sample ([`stress::material_stress`]) and the walls' reactions ([`stress::group_force`]).
//!
//! * eps_yy = (h0 - h) / h0, h the distance between the inner surfaces of the bottom and
//!   top walls, h0 its value when compression starts.
//! * sigma_c = max over the curve of sigma_yy(eps_yy).
//! * E = slope of the least-squares line through the points of the ascending branch
//!   (before the peak) with sigma_c/4 < sigma < 3 sigma_c/4 (the "band" form, bdem's
//!   reading since the start). Two more forms ([`EForms`]): the paper's set S taken
//!   literally, every point of the whole curve with sigma_c/4 < sigma < 3 sigma_c/4
//!   ("set"), and the initial tangent after seating, the least-squares slope over
//!   [`INITIAL_WINDOW_STRAIN`] of strain from the first record whose stress reaches
//!   [`SEATED_FRACTION`] sigma_c ("initial"). A slope that is not positive, or cannot be
//!   fitted, is reported with the reason ([`Slope::note`]) and is not a modulus.
//! * The quasi-static indicator ([`wall_imbalance`]): |F_top - F_bottom| / F_top, the
//!   walls' vertical reactions at one record; a sample in quasi-static equilibrium
//!   carries the same load through both platens (up to its weight and, confined, the
//!   friction of the side walls), so a large value says the inertia or the damping of
//!   the material carries part of the load. Runs above [`QUASI_STATIC_LIMIT`] at the peak
//!   are flagged by the study report.

pub mod stress;

use crate::physics::math::Real;
use serde::Serialize;

/// The E band as fractions of sigma_c: sigma_c/4 < sigma < 3 sigma_c/4 (docs/model.md,
/// "Measurements").
pub const E_BAND: (Real, Real) = (0.25, 0.75);
/// The curve is seated (the platen carries the sample) at the first record whose stress
/// reaches this fraction of sigma_c (-, 0.01): the start of the initial tangent's window.
pub const SEATED_FRACTION: Real = 0.01;
/// Strain window of the initial tangent from the seating record (-, 0.005: 50 records at
/// the default `loading.record_every_strain` of 1e-4, well inside the elastic branch of
/// the paper preset, whose band starts near eps = 0.01).
pub const INITIAL_WINDOW_STRAIN: Real = 0.005;

/// The largest platen imbalance of a record that counts toward the early stop's peak (-,
/// 0.5): |sigma_top - sigma_bottom| <= 0.5 sigma_top (written so, a product and no
/// quotient, on both backends), i.e. [`wall_imbalance`] <= 0.5. Beyond it the top platen
/// is knocking a sample that is not seated on the bottom one, or the sample has bounced
/// off the top and rests on the bottom alone: a transient of a few MPa that then decays
/// (seed 2 of the paper preset at 4000 particles, d_crit 0.0513, k_t 0.344: imbalance
/// 0.90 at 9 MPa, then the top out of contact). kernels/reduce.cuh has the same number
/// (`BDEM_SEATED_IMBALANCE`).
pub const SEATED_IMBALANCE: Real = 0.5;

/// Whether a record's platens carry the sample together: sigma_top > 0 and
/// |sigma_top - sigma_bottom| <= [`SEATED_IMBALANCE`] sigma_top.
pub fn seated(sigma_top_pa: Real, sigma_bottom_pa: Real) -> bool {
    sigma_top_pa > 0.0 && (sigma_top_pa - sigma_bottom_pa).abs() <= SEATED_IMBALANCE * sigma_top_pa
}

/// The quasi-static limit of [`wall_imbalance`] at the peak (-, 0.05): a run above it is
/// flagged as not quasi-static (the 5 % of the faithful-reproduction issue, a stress
/// difference across the sample of the order of the scatter of sigma_c between
/// realizations at the paper's size).
pub const QUASI_STATIC_LIMIT: Real = 0.05;

/// The quasi-static indicator |sigma_top - sigma_bottom| / sigma_top (-) of the top and
/// bottom walls' stresses sigma = F_y / (w t) (Pa, compression > 0, so the ratio is that
/// of the forces); None when the top wall carries no load (sigma_top <= 0) or either
/// value is not finite (a run recorded before the bottom wall's force was).
pub fn wall_imbalance(sigma_top_pa: Real, sigma_bottom_pa: Real) -> Option<Real> {
    (sigma_top_pa > 0.0 && sigma_top_pa.is_finite() && sigma_bottom_pa.is_finite())
        .then(|| (sigma_top_pa - sigma_bottom_pa).abs() / sigma_top_pa)
}

/// One least-squares slope of the curve, with why it is not a modulus when it is not.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Slope {
    /// The fitted slope (Pa), also when it is not positive; None when it cannot be fitted.
    pub slope_pa: Option<Real>,
    /// Points in the fit.
    pub fit_points: usize,
    /// None for a modulus (a positive slope); else the reason: "fewer than 2 points",
    /// "negative slope" or "zero slope".
    pub note: Option<&'static str>,
}

impl Slope {
    /// The least-squares slope of y on x, judged.
    pub fn fit(x: &[Real], y: &[Real]) -> Slope {
        let fit = least_squares(x, y);
        let note = match fit {
            None => Some("fewer than 2 points"),
            Some((b, _)) if b < 0.0 => Some("negative slope"),
            Some((b, _)) if b <= 0.0 => Some("zero slope"),
            Some(_) => None,
        };
        Slope { slope_pa: fit.map(|f| f.0), fit_points: x.len().min(y.len()), note }
    }

    /// The slope when it is a modulus (positive), else None: what a fit may use.
    pub fn modulus_pa(&self) -> Option<Real> {
        if self.note.is_none() {
            self.slope_pa
        } else {
            None
        }
    }
}

/// E three ways (module doc): the band before the peak, the paper's set S over the whole
/// curve, the initial tangent after seating.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct EForms {
    /// The band sigma_c/4 < sigma < 3 sigma_c/4 on the ascending branch before the peak.
    pub band: Slope,
    /// The same band over the whole curve (the paper's S read literally).
    pub set: Slope,
    /// The initial tangent: [`INITIAL_WINDOW_STRAIN`] from the seating record, before the peak.
    pub initial: Slope,
    /// The initial tangent's window (eps from, eps to); None when no record reaches
    /// [`SEATED_FRACTION`] sigma_c before the peak.
    pub initial_window_eps: Option<(Real, Real)>,
}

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
    /// E three ways ([`EForms`]); `band` is the fit above.
    pub e_forms: EForms,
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
    let (lo, hi) = (E_BAND.0 * sc, E_BAND.1 * sc);
    let ok = |k: usize| sigma[k].is_finite() && eps[k].is_finite();
    let in_band = |k: usize| ok(k) && sigma[k] > lo && sigma[k] < hi;
    let pick =
        |ks: &mut dyn Iterator<Item = usize>| -> (Vec<Real>, Vec<Real>) { ks.map(|k| (eps[k], sigma[k])).unzip() };
    let (xs, ys) = pick(&mut (0..pk).filter(|&k| in_band(k)));
    let fit = least_squares(&xs, &ys);
    let (xs_set, ys_set) = pick(&mut (0..n).filter(|&k| in_band(k)));
    let seated = (0..pk).find(|&k| ok(k) && sigma[k] >= SEATED_FRACTION * sc);
    let window = seated.map(|k| (eps[k], eps[k] + INITIAL_WINDOW_STRAIN));
    let (xs_i, ys_i) = match window {
        Some((a, b)) => pick(&mut (0..pk).filter(|&k| ok(k) && eps[k] >= a && eps[k] <= b)),
        None => (Vec::new(), Vec::new()),
    };
    Some(CurveProperties {
        sigma_c_pa: sc,
        eps_at_peak: eps[pk],
        peak_index: pk,
        youngs_modulus_pa: fit.map(|f| f.0),
        fit_intercept_pa: fit.map(|f| f.1),
        fit_points: xs.len(),
        e_forms: EForms {
            band: Slope::fit(&xs, &ys),
            set: Slope::fit(&xs_set, &ys_set),
            initial: Slope::fit(&xs_i, &ys_i),
            initial_window_eps: window,
        },
    })
}

/// The stress of a curve at strain `at` (Pa): linear interpolation between the two
/// records that bracket it, sigma = sigma_i + (sigma_{i+1} - sigma_i) (at - eps_i) /
/// (eps_{i+1} - eps_i), over strains that do not decrease; at or beyond the last record,
/// the last record's stress (a curve that ended before `at`: its sample failed and the
/// test stopped, or it reached its end). None for an empty curve, a non-finite `at`, or
/// `at` before the first record.
pub fn stress_at_strain(eps: &[Real], sigma: &[Real], at: Real) -> Option<Real> {
    let n = eps.len().min(sigma.len());
    if n == 0 || !at.is_finite() || at < eps[0] {
        return None;
    }
    if at >= eps[n - 1] {
        return Some(sigma[n - 1]);
    }
    // The first record at or past `at` (strains do not decrease, so this is the bracket).
    let j = eps[..n].partition_point(|&e| e < at);
    if eps[j] == at || j == 0 {
        return Some(sigma[j]);
    }
    let (e0, e1, s0, s1) = (eps[j - 1], eps[j], sigma[j - 1], sigma[j]);
    Some(s0 + (s1 - s0) * (at - e0) / (e1 - e0))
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

    /// E three ways on a curve with a seating toe, a linear branch, a peak and a second
    /// rise into the band after it: the initial tangent is the linear branch's slope (the
    /// window lies on it), the band before the peak is that slope too, the set S also
    /// takes the post-peak points and so differs; a falling set is reported as negative,
    /// not as a modulus. Closed forms to 1e-9 relative (least squares of exact lines).
    #[test]
    fn e_three_ways() {
        // toe: sigma = 1e12 eps^2 up to eps 0.002 (4e6 Pa, above 1 % of the peak from
        // eps 0.0021...), then 4e10 per unit strain to the peak at eps 0.03, a drop to 40 %
        // of the peak and a second rise at 1e10 per unit strain.
        let eps: Vec<Real> = (0..=600).map(|k| k as Real * 1e-4).collect();
        let e1 = 4e10;
        let s_toe = |e: Real| 1e12 * e * e;
        let s_lin = |e: Real| s_toe(0.002) + e1 * (e - 0.002);
        let peak = s_lin(0.03);
        let sigma: Vec<Real> = eps
            .iter()
            .map(|&e| {
                if e <= 0.002 {
                    s_toe(e)
                } else if e <= 0.03 + 1e-12 {
                    s_lin(e)
                } else {
                    0.4 * peak + 1e10 * (e - 0.03)
                }
            })
            .collect();
        let p = curve_properties(&eps, &sigma).unwrap();
        let f = p.e_forms;
        assert_eq!(p.peak_index, 300);
        let rel = |a: Real, b: Real| ((a - b) / b).abs();
        assert!(rel(f.band.modulus_pa().unwrap(), e1) < 1e-9, "{f:?}");
        assert_eq!(f.band.slope_pa, p.youngs_modulus_pa);
        let (a, b) = f.initial_window_eps.unwrap();
        assert!(a > 0.002 && (b - a - INITIAL_WINDOW_STRAIN).abs() < 1e-15);
        assert!(rel(f.initial.modulus_pa().unwrap(), e1) < 1e-9, "{f:?}");
        // the set S: the band's points before the peak and the post-peak points in it
        let set = f.set.modulus_pa().unwrap();
        assert!(f.set.fit_points > f.band.fit_points && rel(set, e1) > 0.1, "{f:?}");
        // a curve that falls through the band after an early spike: negative, reported
        let fall: Vec<Real> = eps.iter().map(|&e| if e < 0.0011 { 1e8 } else { 7e7 - 1e9 * e }).collect();
        let q = curve_properties(&eps, &fall).unwrap().e_forms;
        assert_eq!(q.set.note, Some("negative slope"));
        assert!(q.set.slope_pa.unwrap() < 0.0 && q.set.modulus_pa().is_none());
        assert_eq!(q.band.note, Some("fewer than 2 points"));
    }

    /// The indicator is the relative difference of the two walls' loads; undefined
    /// without a load on the top wall or without a bottom record.
    #[test]
    fn wall_imbalance_closed_form() {
        assert_eq!(wall_imbalance(2e6, 1.9e6), Some(0.1e6 / 2e6));
        assert_eq!(wall_imbalance(2e6, 2.1e6), Some(0.1e6 / 2e6));
        assert_eq!(wall_imbalance(0.0, 1e6), None);
        assert_eq!(wall_imbalance(-1e6, 1e6), None);
        assert_eq!(wall_imbalance(1e6, Real::NAN), None);
    }

    /// Degenerate curves give no modulus rather than a wrong number.
    #[test]
    fn degenerate_curves() {
        assert!(curve_properties(&[], &[]).is_none());
        let p = curve_properties(&[0.0, 1e-3], &[0.0, 1.0]).unwrap();
        assert_eq!(p.youngs_modulus_pa, None);
        assert!(least_squares(&[1.0, 1.0], &[1.0, 2.0]).is_none());
    }

    /// Interpolation on a known line, the ends, a repeated strain and refusals.
    #[test]
    fn stress_at_strain_interpolates_and_holds_the_last_value() {
        let eps = [0.0, 0.001, 0.002, 0.002, 0.004];
        let sigma = [0.0, 10.0, 20.0, 25.0, 5.0];
        assert_eq!(stress_at_strain(&eps, &sigma, 0.0005), Some(5.0));
        assert_eq!(stress_at_strain(&eps, &sigma, 0.001), Some(10.0));
        assert_eq!(stress_at_strain(&eps, &sigma, 0.002), Some(20.0));
        assert_eq!(stress_at_strain(&eps, &sigma, 0.003), Some(15.0));
        assert_eq!(stress_at_strain(&eps, &sigma, 0.01), Some(5.0));
        assert_eq!(stress_at_strain(&eps, &sigma, -0.001), None);
        assert_eq!(stress_at_strain(&[], &[], 0.001), None);
        assert_eq!(stress_at_strain(&eps, &sigma, f64::NAN), None);
    }
}
