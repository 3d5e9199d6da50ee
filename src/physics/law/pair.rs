//! The pair evaluator: one pair, one time step, docs/model.md §3 in full.
//!
//! This is the one function both backends implement (Rust here, CUDA in
//! `kernels/law.cuh`); the parity test feeds both the same random states.

use super::normal::{bond_breaks_in_tension, bonded_normal_force, unbonded_normal_force};
use super::tangential::{bond_breaks_in_shear, coulomb_limit, rotate_spring};
use crate::physics::math::{Real, Vec2};
use serde::{Deserialize, Serialize};

/// How the tangential spring is turned into the new contact plane each step.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum RotationRule {
    /// Project onto the new plane and rescale to the old length (docs/model.md §3, the
    /// paper's rule; default).
    #[default]
    KeepNorm = 0,
    /// Plain projection, the length is not kept (LIGGGHTS `tangential history`).
    Project = 1,
}

/// Plain parameters of the law for one class of pairs (material-material or
/// material-wall). `#[repr(C)]`: the CUDA header declares the same struct.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactParams {
    /// Normal stiffness in compression k_r (N/m).
    pub k_r: Real,
    /// Normal stiffness of a bond in tension k_a (N/m).
    pub k_a: Real,
    /// Tangential stiffness k_t (N/m).
    pub k_t: Real,
    /// Bond length d_crit (m): tension break at delta <= -d_crit, shear break at |xi| >= d_crit.
    pub d_crit: Real,
    /// Coulomb friction coefficient mu (-).
    pub mu: Real,
    /// Rotation rule of the tangential spring, as `RotationRule as u32`.
    pub rotation: u32,
    /// Padding to a multiple of 8 bytes (always 0).
    pub _pad: u32,
}

impl ContactParams {
    /// The rotation rule as an enum.
    pub fn rotation_rule(&self) -> RotationRule {
        if self.rotation == RotationRule::Project as u32 {
            RotationRule::Project
        } else {
            RotationRule::KeepNorm
        }
    }
}

/// The history a pair carries from step to step. `#[repr(C)]`, mirrored in CUDA.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairState {
    /// Tangential spring xi (m), in the contact plane; zero when the contact or bond forms.
    pub xi: Vec2,
    /// 1 while the pair holds an intact bond, else 0.
    pub bonded: u32,
    /// Padding (always 0).
    pub _pad: u32,
}

/// How a bond broke.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BreakMode {
    /// delta <= -d_crit.
    Tension,
    /// |xi| >= d_crit.
    Shear,
}

/// What [`evaluate_pair`] returns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairOutcome {
    /// Force on i from j (N); the force on j is its negative.
    pub force: Vec2,
    /// Normal force magnitude f_n (N), > 0 repulsive.
    pub f_n: Real,
    /// Overlap delta = R_i + R_j - |r_i - r_j| (m).
    pub delta: Real,
    /// Unit normal n_ij, from j to i (zero if the centres coincide).
    pub normal: Vec2,
    /// Set when the bond of this pair broke in this evaluation.
    pub broke: Option<BreakMode>,
}

/// Evaluates the law of docs/model.md §3 for one pair in one step, updating its history.
///
/// Inputs: `d = r_i - r_j` (m), `radius_sum = R_i + R_j` (m), `v_rel = v_i - v_j` (m/s,
/// the half-step velocities v^{n+1/2} of eq. (2)), `tau` the time step (s; 0 evaluates the
/// force without advancing the spring). The order is:
///
/// 1. bonded and delta <= -d_crit: the bond breaks in tension, the force is 0 and, the
///    pair being open, its history is cleared;
/// 2. bonded: f_n from k_r / k_a; xi turned into the new plane, xi += v_t tau;
///    |xi| >= d_crit breaks the bond in shear and the pair is evaluated in the same step as
///    an unbonded frictional contact with that xi (so it slides at mu f_n at once, as YADE
///    does); otherwise f_t = -k_t xi;
/// 3. unbonded: open (delta <= 0) clears the history and gives 0; in contact
///    f_n = k_r delta, xi turned and incremented, then the Coulomb limit with reset.
///
/// Coincident centres (|d| = 0) give zero force and leave the state unchanged.
#[inline(always)]
pub fn evaluate_pair(
    p: &ContactParams,
    d: Vec2,
    radius_sum: Real,
    v_rel: Vec2,
    tau: Real,
    state: &mut PairState,
) -> PairOutcome {
    let dist2 = d.norm2();
    if dist2 <= 0.0 {
        return PairOutcome { force: Vec2::ZERO, f_n: 0.0, delta: radius_sum, normal: Vec2::ZERO, broke: None };
    }
    let dist = dist2.sqrt();
    let n = d / dist;
    let delta = radius_sum - dist;
    let keep_norm = p.rotation != RotationRule::Project as u32;
    let mut broke = None;

    if state.bonded != 0 {
        if bond_breaks_in_tension(delta, p.d_crit) {
            state.bonded = 0;
            state.xi = Vec2::ZERO;
            return PairOutcome { force: Vec2::ZERO, f_n: 0.0, delta, normal: n, broke: Some(BreakMode::Tension) };
        }
        let v_t = v_rel - n * n.dot(v_rel);
        let xi = rotate_spring(state.xi, n, keep_norm) + v_t * tau;
        if !bond_breaks_in_shear(xi, p.d_crit) {
            let f_n = bonded_normal_force(delta, p.k_r, p.k_a);
            state.xi = xi;
            return PairOutcome { force: n * f_n - xi * p.k_t, f_n, delta, normal: n, broke: None };
        }
        // Shear break: from this step on an ordinary frictional contact.
        state.bonded = 0;
        state.xi = xi;
        broke = Some(BreakMode::Shear);
        if delta <= 0.0 {
            state.xi = Vec2::ZERO;
            return PairOutcome { force: Vec2::ZERO, f_n: 0.0, delta, normal: n, broke };
        }
        let f_n = unbonded_normal_force(delta, p.k_r);
        let c = coulomb_limit(xi, p.k_t, p.mu, f_n);
        state.xi = c.xi;
        return PairOutcome { force: n * f_n + c.force, f_n, delta, normal: n, broke };
    }

    if delta <= 0.0 {
        state.xi = Vec2::ZERO;
        return PairOutcome { force: Vec2::ZERO, f_n: 0.0, delta, normal: n, broke };
    }
    let f_n = unbonded_normal_force(delta, p.k_r);
    let v_t = v_rel - n * n.dot(v_rel);
    let xi = rotate_spring(state.xi, n, keep_norm) + v_t * tau;
    let c = coulomb_limit(xi, p.k_t, p.mu, f_n);
    state.xi = c.xi;
    PairOutcome { force: n * f_n + c.force, f_n, delta, normal: n, broke }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> ContactParams {
        ContactParams { k_r: 1.28e6, k_a: 1.0e6, k_t: 0.64e6, d_crit: 0.5e-6, mu: 0.5, rotation: 0, _pad: 0 }
    }

    /// A bonded pair at a gap above d_crit breaks in tension with zero force.
    #[test]
    fn bond_beyond_d_crit_breaks_in_tension() {
        let mut s = PairState { bonded: 1, ..Default::default() };
        let o = evaluate_pair(&params(), Vec2::new(25.6e-6, 0.0), 25e-6, Vec2::ZERO, 1e-10, &mut s);
        assert_eq!(o.broke, Some(BreakMode::Tension));
        assert_eq!(o.force, Vec2::ZERO);
        assert_eq!(s.bonded, 0);
    }

    /// A bonded pair in a gap is attracted with k_a delta (exact).
    #[test]
    fn bond_in_gap_attracts_with_k_a() {
        let mut s = PairState { bonded: 1, ..Default::default() };
        let o = evaluate_pair(&params(), Vec2::new(25.25e-6, 0.0), 25e-6, Vec2::ZERO, 1e-10, &mut s);
        assert!(o.broke.is_none());
        let expect = 1.0e6 * (25e-6 - 25.25e-6);
        assert!((o.force.x - expect).abs() <= 1e-12 * expect.abs());
    }

    /// An open unbonded pair forgets its spring.
    #[test]
    fn open_contact_loses_history() {
        let mut s = PairState { xi: Vec2::new(0.0, 1e-7), bonded: 0, _pad: 0 };
        let o = evaluate_pair(&params(), Vec2::new(26e-6, 0.0), 25e-6, Vec2::ZERO, 1e-10, &mut s);
        assert_eq!(o.force, Vec2::ZERO);
        assert_eq!(s.xi, Vec2::ZERO);
    }

    /// A shear break turns the pair into a sliding contact in the same step:
    /// |f_t| = mu f_n and xi = mu f_n / k_t.
    #[test]
    fn shear_break_slides_in_the_same_step() {
        let p = params();
        let mut s = PairState { xi: Vec2::new(0.0, 0.49e-6), bonded: 1, _pad: 0 };
        // overlap 0.2 um, tangential velocity 1 m/s, tau 2e-8: xi grows by 0.02 um.
        let o = evaluate_pair(&p, Vec2::new(24.8e-6, 0.0), 25e-6, Vec2::new(0.0, 1.0), 2e-8, &mut s);
        assert_eq!(o.broke, Some(BreakMode::Shear));
        let f_n = p.k_r * 0.2e-6;
        assert!((o.f_n - f_n).abs() < 1e-9 * f_n);
        assert!((o.force.y.abs() - p.mu * f_n).abs() < 1e-9 * f_n);
        assert!((s.xi.norm() - p.mu * f_n / p.k_t).abs() < 1e-9 * s.xi.norm());
        assert_eq!(s.bonded, 0);
    }
}
