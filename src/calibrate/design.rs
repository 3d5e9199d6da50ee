//! The later batches: points around the predicted solution, and one where the surrogate
//! is least certain.
//!
//! Batch k >= 1 of m points, around the recommended point c of the last inversion (unit
//! coordinates u):
//!
//! * c itself, unless a point already measured lies within [`SAME_POINT`] of it (with
//!   common random numbers the same point gives the same runs again);
//! * m - 2 points (m - 1 when m = 2 and c is measured already) drawn uniformly in the cube
//!   c +- r_k, clamped to the box, r_k = max(0.25 * 0.5^(k - 1), 0.02): the neighbourhood
//!   shrinks as the batches close in;
//! * for m >= 2, the candidate where the surrogates' summed standard error of the fitted
//!   ln y is largest: the point that teaches the surrogate most where it matters. The
//!   candidates are the predicted family (the grid points whose predictions meet every
//!   target, thinned to at most [`UNCERTAIN_CANDIDATES`] evenly), so the batch learns
//!   along the answer; where the family is empty, a Latin hypercube of
//!   [`UNCERTAIN_CANDIDATES`] points over the whole box. (Over the whole box the largest
//!   error of a quadratic is at a corner, far from any answer: in the first example run,
//!   2026-12-23, one run in four went there.)
//!
//! ChaCha8 seeded with seed + k: the same batch for the same history.

use super::lhs::{dist2, latin_hypercube};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Two points closer than this (Euclidean, in u) are the same point.
pub const SAME_POINT: f64 = 1e-6;

/// Candidates searched for the least certain point.
pub const UNCERTAIN_CANDIDATES: usize = 256;

/// Smallest half-width of the neighbourhood of the prediction (in u).
pub const MIN_RADIUS: f64 = 0.02;

/// The half-width r_k of batch k's neighbourhood: max(0.25 * 0.5^(k - 1), 0.02).
pub fn radius(k: usize) -> f64 {
    (0.25 * 0.5f64.powi(k.saturating_sub(1) as i32)).max(MIN_RADIUS)
}

/// Batch `k` (>= 1) of `m` points around `center`; `measured` are the points run so far;
/// `family` the predicted family (may be empty); `uncertainty(u)` is the surrogates'
/// summed standard error at u.
pub fn next_batch(
    k: usize,
    m: usize,
    center: &[f64],
    measured: &[Vec<f64>],
    family: &[Vec<f64>],
    uncertainty: &dyn Fn(&[f64]) -> f64,
    seed: u64,
) -> Vec<Vec<f64>> {
    let d = center.len();
    let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_add(k as u64));
    let is_new =
        |u: &[f64], so_far: &[Vec<f64>]| measured.iter().chain(so_far).all(|p| dist2(p, u).sqrt() > SAME_POINT);
    let mut out: Vec<Vec<f64>> = Vec::with_capacity(m);
    if m > 0 && is_new(center, &out) {
        out.push(center.to_vec());
    }
    let uncertain = if m >= 2 {
        let candidates = if family.is_empty() {
            latin_hypercube(UNCERTAIN_CANDIDATES, d, seed.wrapping_add(1000 + k as u64))
        } else {
            let step = family.len().div_ceil(UNCERTAIN_CANDIDATES);
            family.iter().step_by(step).cloned().collect()
        };
        candidates.into_iter().filter(|u| is_new(u, &out)).max_by(|a, b| uncertainty(a).total_cmp(&uncertainty(b)))
    } else {
        None
    };
    let around = m - out.len() - usize::from(uncertain.is_some());
    let r = radius(k);
    for _ in 0..around {
        let u: Vec<f64> = center.iter().map(|c| (c + r * (2.0 * rng.gen::<f64>() - 1.0)).clamp(0.0, 1.0)).collect();
        out.push(u);
    }
    out.extend(uncertain);
    out.truncate(m);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The batch holds the centre, m - 2 points within r_k of it (in every coordinate),
    /// and last the most uncertain candidate (here uncertainty grows with u0 + u1, so
    /// the candidate is near the corner (1, 1): u0 + u1 > 1.8).
    #[test]
    fn batch_around_the_prediction_and_where_uncertain() {
        let c = [0.4, 0.6];
        let b = next_batch(2, 5, &c, &[], &[], &|u| u[0] + u[1], 1);
        assert_eq!(b.len(), 5);
        assert_eq!(b[0], c.to_vec());
        for p in &b[1..4] {
            assert!(p.iter().zip(&c).all(|(x, y)| (x - y).abs() <= radius(2) + 1e-15), "{p:?}");
        }
        assert!(b[4][0] + b[4][1] > 1.8, "{:?}", b[4]);
        assert_eq!(b, next_batch(2, 5, &c, &[], &[], &|u| u[0] + u[1], 1));
        assert_eq!((radius(1), radius(3), radius(9)), (0.25, 0.0625, MIN_RADIUS));
    }

    /// A centre already measured is not run again.
    #[test]
    fn a_measured_centre_is_not_repeated() {
        let c = [0.5, 0.5];
        let b = next_batch(1, 3, &c, &[c.to_vec()], &[], &|_| 0.0, 1);
        assert_eq!(b.len(), 3);
        assert!(b.iter().all(|p| dist2(p, &c).sqrt() > SAME_POINT), "{b:?}");
    }

    /// With a predicted family, the uncertain point is the family's most uncertain member
    /// (here the family is the diagonal u0 = u1 and uncertainty grows with u0: the point
    /// is the diagonal's far end, not the box's corner (1, 0)).
    #[test]
    fn the_uncertain_point_lies_on_the_family() {
        let family: Vec<Vec<f64>> = (0..=1000).map(|i| vec![i as f64 / 1000.0; 2]).collect();
        let unc = |u: &[f64]| u[0] + 2.0 * (u[0] - u[1]).abs();
        let b = next_batch(1, 3, &[0.5, 0.5], &[], &family, &unc, 1);
        let last = b.last().unwrap();
        assert_eq!(last[0], last[1], "{b:?}");
        assert!(last[0] > 0.99, "{b:?}");
        // Without a family: the box's most uncertain corner region.
        let b = next_batch(1, 3, &[0.5, 0.5], &[], &[], &unc, 1);
        let last = b.last().unwrap();
        assert!(last[0] - last[1] > 0.8, "{b:?}");
    }
}
