//! Normal force of docs/model.md §3.
//!
//! With delta = R_i + R_j - |r_i - r_j| (m; > 0 overlap, < 0 gap):
//!
//! ```text
//! bonded:    f_n = k_r delta   (delta > 0)
//!            f_n = k_a delta   (-d_crit < delta <= 0, attractive)
//!            the bond breaks   (delta <= -d_crit), then f_n = 0
//! unbonded:  f_n = k_r delta   (delta > 0), else 0
//! ```
//! f_n > 0 pushes i away from j (N).

use crate::physics::math::Real;

/// Normal force (N) of an unbonded pair: `k_r * delta` in overlap, 0 otherwise.
#[inline(always)]
pub fn unbonded_normal_force(delta: Real, k_r: Real) -> Real {
    if delta > 0.0 {
        k_r * delta
    } else {
        0.0
    }
}

/// Normal force (N) of an intact bond that has not broken: `k_r delta` for delta > 0,
/// `k_a delta` for delta <= 0. The caller checks [`bond_breaks_in_tension`] first.
#[inline(always)]
pub fn bonded_normal_force(delta: Real, k_r: Real, k_a: Real) -> Real {
    if delta > 0.0 {
        k_r * delta
    } else {
        k_a * delta
    }
}

/// True when a bond breaks in tension: delta <= -d_crit (docs/model.md §3; the comparison is
/// non-strict, as the model states).
#[inline(always)]
pub fn bond_breaks_in_tension(delta: Real, d_crit: Real) -> bool {
    delta <= -d_crit
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bonded law is k_r delta in compression and k_a delta in tension (exact).
    #[test]
    fn bonded_law_uses_k_r_in_compression_and_k_a_in_tension() {
        assert_eq!(bonded_normal_force(2e-7, 3.0e6, 1.0e6), 3.0e6 * 2e-7);
        assert_eq!(bonded_normal_force(-2e-7, 3.0e6, 1.0e6), -1.0e6 * 2e-7);
        assert_eq!(bonded_normal_force(0.0, 3.0e6, 1.0e6), 0.0);
    }

    /// An unbonded pair only repels, and only in overlap.
    #[test]
    fn unbonded_law_is_repulsive_only() {
        assert_eq!(unbonded_normal_force(1e-9, 1.28e6), 1.28e6 * 1e-9);
        assert_eq!(unbonded_normal_force(-1e-9, 1.28e6), 0.0);
        assert_eq!(unbonded_normal_force(0.0, 1.28e6), 0.0);
    }

    /// Tension break at delta = -d_crit exactly (non-strict).
    #[test]
    fn tension_break_is_non_strict() {
        assert!(bond_breaks_in_tension(-0.5e-6, 0.5e-6));
        assert!(!bond_breaks_in_tension(-0.4999999e-6, 0.5e-6));
    }
}
