//! The surrogate inverted for the targets: where in the box do the predicted values meet
//! them?
//!
//! The objective is the sum of squared relative misfits of the predictions,
//!
//! J(u) = sum_t ((yhat_t(u) - T_t) / T_t)^2,
//!
//! minimised over the unit box: on a grid of [`grid_points`] values per axis, then by a
//! compass search from the best grid point (steps halved from the grid spacing down to
//! 1e-7). The **family** is the set of grid points whose every prediction meets its target
//! within the target's tolerance, |yhat_t - T_t| <= tol_t T_t. With fewer targets than free
//! parameters the targets fix a curve or a band, not a point: the recommended point is
//! then the family's nearest to the prior ([`RULE_FAMILY`]); otherwise it is the minimum
//! of J ([`RULE_MINIMUM`]). A target is **unreachable** (by the surrogate) when the minimum
//! of J misses it by more than its tolerance, and **confidently** so when the target also
//! lies outside the 95 % prediction interval there.

use super::lhs::dist2;
use super::spec::Target;
use super::surrogate::Predicted;
use serde::Serialize;

/// How the recommended point is chosen with fewer targets than free parameters.
pub const RULE_FAMILY: &str = "fewer targets than free parameters, so the targets fix a family of points: the \
     recommended point is the family member (a grid point whose predictions meet every target within its \
     tolerance) nearest to the prior in the unit coordinates u (the prior is the middle of the box, u = 0.5, for \
     a parameter without one)";

/// How the recommended point is chosen otherwise.
pub const RULE_MINIMUM: &str = "the minimum over the box of the sum of squared relative misfits of the \
     surrogates' predictions, J(u) = sum_t ((yhat_t(u) - T_t) / T_t)^2 (a grid, then a compass search)";

/// Family members kept in the results (every k-th of the grid's, in grid order).
pub const FAMILY_KEPT: usize = 400;

/// Grid values per axis in d dimensions: floor(40000^(1/d)) within 3..=201 (200 x 200 in
/// 2D, 34^3 in 3D, 5^6 in 6D).
pub fn grid_points(d: usize) -> usize {
    ((40_000f64).powf(1.0 / d as f64).floor() as usize).clamp(3, 201)
}

/// The inversion's answer (unit coordinates u; the caller maps them to deck values).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Inversion {
    /// The minimum of J.
    pub best_u: Vec<f64>,
    /// J there.
    pub best_objective: f64,
    /// Predicted relative misfits (yhat_t - T_t) / T_t at the minimum, one per target.
    pub best_misfits: Vec<f64>,
    /// Whether every target is met within its tolerance at the minimum (by prediction).
    pub reachable: bool,
    /// Per target: whether T_t lies outside the 95 % prediction interval at the minimum.
    pub outside_interval: Vec<bool>,
    /// Fewer targets than free parameters.
    pub underdetermined: bool,
    /// Grid points in the family.
    pub family_size: usize,
    /// Grid points searched.
    pub grid_size: usize,
    /// Family members (at most [`FAMILY_KEPT`], evenly thinned).
    pub family: Vec<Vec<f64>>,
    /// Per parameter, the family's range in u (None when the family is empty).
    pub family_range: Vec<Option<(f64, f64)>>,
    /// The recommended point.
    pub recommended_u: Vec<f64>,
    /// Predicted relative misfits at the recommended point.
    pub recommended_misfits: Vec<f64>,
    /// The rule that chose it.
    pub rule: &'static str,
}

fn objective(targets: &[Target], pred: &[Predicted]) -> (f64, Vec<f64>) {
    let m: Vec<f64> = targets.iter().zip(pred).map(|(t, p)| t.misfit(p.value)).collect();
    let j = m.iter().map(|x| x * x).sum::<f64>();
    (if j.is_finite() { j } else { f64::INFINITY }, m)
}

fn meets(targets: &[Target], misfits: &[f64]) -> bool {
    targets.iter().zip(misfits).all(|(t, m)| m.abs() <= t.tolerance)
}

/// Inverts the predictions `predict(u)` (one per target, in the targets' order) over the
/// d-dimensional unit box; `prior` is the prior point in u.
pub fn invert(d: usize, targets: &[Target], predict: &dyn Fn(&[f64]) -> Vec<Predicted>, prior: &[f64]) -> Inversion {
    let n = grid_points(d);
    let h = 1.0 / (n - 1) as f64;
    let total = n.pow(d as u32);
    let mut best = (f64::INFINITY, vec![0.5; d]);
    let mut family: Vec<Vec<f64>> = Vec::new();
    let mut u = vec![0.0; d];
    for idx in 0..total {
        let mut r = idx;
        for v in u.iter_mut() {
            *v = (r % n) as f64 * h;
            r /= n;
        }
        let (j, m) = objective(targets, &predict(&u));
        if j < best.0 {
            best = (j, u.clone());
        }
        if meets(targets, &m) {
            family.push(u.clone());
        }
    }
    // Compass search from the best grid point.
    let (mut j, mut x) = best;
    let mut step = h;
    while step > 1e-7 {
        let mut moved = false;
        for k in 0..d {
            for s in [1.0, -1.0] {
                let mut y = x.clone();
                y[k] = (y[k] + s * step).clamp(0.0, 1.0);
                let (jy, _) = objective(targets, &predict(&y));
                if jy < j {
                    (j, x, moved) = (jy, y, true);
                }
            }
        }
        if !moved {
            step /= 2.0;
        }
    }
    let pred = predict(&x);
    let (_, misfits) = objective(targets, &pred);
    let reachable = meets(targets, &misfits);
    let outside_interval =
        targets.iter().zip(&pred).map(|(t, p)| t.si_value() < p.low95 || t.si_value() > p.high95).collect();
    let underdetermined = targets.len() < d;
    let family_range = (0..d)
        .map(|k| {
            let lo = family.iter().map(|f| f[k]).fold(f64::INFINITY, f64::min);
            let hi = family.iter().map(|f| f[k]).fold(f64::NEG_INFINITY, f64::max);
            (!family.is_empty()).then_some((lo, hi))
        })
        .collect();
    let (recommended_u, rule) = if underdetermined && !family.is_empty() {
        let near = family.iter().min_by(|a, b| dist2(a, prior).total_cmp(&dist2(b, prior))).expect("not empty").clone();
        (near, RULE_FAMILY)
    } else {
        (x.clone(), RULE_MINIMUM)
    };
    let (_, recommended_misfits) = objective(targets, &predict(&recommended_u));
    let family_size = family.len();
    let stride = family_size.div_ceil(FAMILY_KEPT).max(1);
    let family = family.into_iter().step_by(stride).collect();
    Inversion {
        best_u: x,
        best_objective: j,
        best_misfits: misfits,
        reachable,
        outside_interval,
        underdetermined,
        family_size,
        grid_size: total,
        family,
        family_range,
        recommended_u,
        recommended_misfits,
        rule,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::spec::Quantity;

    fn target(q: Quantity, v: f64, tol: f64) -> Target {
        Target::scalar(q, v, q.units()[0].0, tol)
    }

    fn exact(v: f64) -> Predicted {
        Predicted { value: v, ln_se_mean: 0.0, low95: v * 0.99, high95: v * 1.01 }
    }

    /// sigma = 100 exp(2 u0 + u1), E = 10 exp(u0 - u1): sigma = 100 e^1.5, E = 10 e^0 give
    /// 2 u0 + u1 = 1.5, u0 - u1 = 0: u = (0.5, 0.5), found to 1e-6, and the unique
    /// solution is the recommended point.
    #[test]
    fn a_known_answer_is_found() {
        let t =
            vec![target(Quantity::SigmaCPa, 100.0 * 1.5f64.exp(), 0.02), target(Quantity::YoungsModulusPa, 10.0, 0.02)];
        let f = |u: &[f64]| vec![exact(100.0 * (2.0 * u[0] + u[1]).exp()), exact(10.0 * (u[0] - u[1]).exp())];
        let inv = invert(2, &t, &f, &[0.5, 0.5]);
        assert!((inv.best_u[0] - 0.5).abs() < 1e-6 && (inv.best_u[1] - 0.5).abs() < 1e-6, "{:?}", inv.best_u);
        assert!(inv.reachable && !inv.underdetermined && inv.rule == RULE_MINIMUM);
        assert!(inv.best_objective < 1e-12);
        assert_eq!(inv.recommended_u, inv.best_u);
        assert!(inv.family_size > 0 && inv.outside_interval.iter().all(|o| !o));
    }

    /// One target, two parameters: sigma = 100 exp(u0 + u1) = 100 e^1 is the line
    /// u0 + u1 = 1 (within ln(0.98) = -0.0202 and
    /// ln(1.02) = 0.0198 for a 2 % tolerance). The family spans
    /// u0 from 0 to 1; every member is within the band; with the prior (0.9, 0.9) the
    /// recommended point is the band's nearest to it, on its upper edge u0 + u1 = 1 +
    /// ln(1.02): u0 = u1 = 0.5099, within one grid step.
    #[test]
    fn fewer_targets_than_parameters_gives_a_family() {
        let t = vec![target(Quantity::SigmaCPa, 100.0 * 1f64.exp(), 0.02)];
        let f = |u: &[f64]| vec![exact(100.0 * (u[0] + u[1]).exp())];
        let inv = invert(2, &t, &f, &[0.9, 0.9]);
        assert!(inv.underdetermined && inv.rule == RULE_FAMILY);
        let (lo, hi) = inv.family_range[0].unwrap();
        assert!(lo < 0.01 && hi > 0.99, "{lo} {hi}");
        for m in &inv.family {
            assert!((m[0] + m[1] - 1.0).abs() <= -(0.98f64.ln()) + 1e-12, "{m:?}");
        }
        let h = 1.0 / (grid_points(2) - 1) as f64;
        let edge = (1.0 + 1.02f64.ln()) / 2.0;
        assert!(
            (inv.recommended_u[0] - edge).abs() <= h && (inv.recommended_u[1] - edge).abs() <= h,
            "{:?}",
            inv.recommended_u
        );
        assert!(inv.recommended_misfits[0].abs() <= 0.02);
    }

    /// A strength above what every corner of the box gives (the maximum is 100 e^3 at
    /// u = (1, 1)) is unreachable: the minimum is that corner, the misfit is stated, the
    /// target lies outside the prediction interval, and the family is empty.
    #[test]
    fn an_unreachable_target_gives_the_closest_point() {
        let t =
            vec![target(Quantity::SigmaCPa, 100.0 * 4f64.exp(), 0.05), target(Quantity::YoungsModulusPa, 10.0, 0.05)];
        let f = |u: &[f64]| vec![exact(100.0 * (2.0 * u[0] + u[1]).exp()), exact(10.0 * (u[0] - u[1]).exp())];
        let inv = invert(2, &t, &f, &[0.5, 0.5]);
        assert!(!inv.reachable && inv.family_size == 0 && inv.outside_interval[0]);
        assert!(inv.best_misfits[0] < -0.05, "{:?}", inv.best_misfits);
        assert!(inv.best_u[0] > 0.99, "{:?}", inv.best_u);
        assert_eq!(inv.recommended_u, inv.best_u);
    }
}
