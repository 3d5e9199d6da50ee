//! Tangential spring of docs/model.md §3 (Luding 2008).
//!
//! The spring xi (m) lives in the contact plane. Each step it is first turned into the
//! plane of the new normal n, then incremented by the tangential relative velocity:
//!
//! ```text
//! keep-norm (the paper):  xi' = xi - n (n . xi);  xi <- xi' |xi| / |xi'|
//! project   (LIGGGHTS):   xi <- xi - n (n . xi)
//! then                    xi <- xi + v_t tau
//! ```
//! The trial force is f0 = -k_t xi. For an unbonded contact the Coulomb limit applies:
//! f_t = f0 if |f0| <= mu f_n, else f_t = mu f_n f0/|f0| and the spring is reset to
//! xi = -f_t / k_t (so it does not keep growing while sliding).

use crate::physics::math::{Real, Vec2};

/// Turns the spring `xi` into the plane normal to the unit vector `n`.
///
/// `keep_norm = true` is the paper's rule: project onto the new plane, then rescale to
/// the old length, xi' = xi - n (n . xi), xi <- xi' |xi| / |xi'|. In 2D the plane is the
/// line of t = n.perp(), so this is exactly xi <- sign(xi . t) |xi| t, which is how it is
/// computed (one square root, no division). `false` is plain projection,
/// xi <- (xi . t) t, LIGGGHTS' `tangential history` rule, which shortens the spring by
/// about theta^2/2 per step (theta: turn of the normal in that step). A spring that
/// projects to zero length (xi . t = 0) is returned as zero by both rules.
#[inline(always)]
pub fn rotate_spring(xi: Vec2, n: Vec2, keep_norm: bool) -> Vec2 {
    let t = n.perp();
    let s = xi.dot(t);
    if !keep_norm {
        return t * s;
    }
    if s == 0.0 {
        return Vec2::ZERO;
    }
    // copysign, not a branch on the sign: the sign is random across pairs and a branch
    // on it is mispredicted half the time.
    t * xi.norm().copysign(s)
}

/// Result of the Coulomb check of an unbonded contact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coulomb {
    /// Tangential force on i (N).
    pub force: Vec2,
    /// The spring after the check (m): unchanged when sticking, reset when sliding.
    pub xi: Vec2,
    /// True when the contact slides (|f0| > mu f_n).
    pub sliding: bool,
}

/// Coulomb limit with spring reset: with f0 = -k_t xi, returns f_t = f0 when
/// |f0| <= mu f_n, otherwise f_t = mu f_n f0/|f0| and xi = -f_t/k_t.
///
/// `f_n` must be >= 0 (an open contact has no friction). With k_t = 0 the force is 0 and
/// the spring is kept.
#[inline(always)]
pub fn coulomb_limit(xi: Vec2, k_t: Real, mu: Real, f_n: Real) -> Coulomb {
    let f0 = xi * (-k_t);
    let f0_norm2 = f0.norm2();
    let limit = mu * f_n;
    if f0_norm2 <= limit * limit {
        return Coulomb { force: f0, xi, sliding: false };
    }
    // |f0| > limit >= 0, so |f0| > 0 and k_t > 0 here.
    let f_t = f0 * (limit / f0_norm2.sqrt());
    Coulomb { force: f_t, xi: f_t * (-1.0 / k_t), sliding: true }
}

/// True when a bond breaks in shear: |xi| >= d_crit (docs/model.md §3; non-strict).
#[inline(always)]
pub fn bond_breaks_in_shear(xi: Vec2, d_crit: Real) -> bool {
    xi.norm2() >= d_crit * d_crit
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Keep-norm rotation: the result is orthogonal to n and as long as the input, to
    /// 1e-14 relative (a handful of roundings of 1.1e-16 each).
    #[test]
    fn keep_norm_rotation_is_tangent_and_keeps_length() {
        let xi = Vec2::new(3e-7, 1e-7);
        let a: Real = 0.3;
        let n = Vec2::new(a.cos(), a.sin());
        let r = rotate_spring(xi, n, true);
        assert!(r.dot(n).abs() <= 1e-14 * xi.norm());
        assert!((r.norm() - xi.norm()).abs() <= 1e-14 * xi.norm());
    }

    /// Projection rotation: the tangential part only, |xi'| = |xi| |cos(angle)|.
    #[test]
    fn projection_drops_the_normal_part() {
        let xi = Vec2::new(1.0, 0.0);
        let a: Real = 0.25;
        let n = Vec2::new(a.sin(), a.cos()); // tangent plane tilted by a from x
        let r = rotate_spring(xi, n, false);
        assert!((r.norm() - a.cos()).abs() < 1e-15);
        assert!(r.dot(n).abs() < 1e-15);
    }

    /// Sticking keeps xi; sliding gives |f_t| = mu f_n and xi = -f_t/k_t.
    #[test]
    fn coulomb_resets_the_spring_when_sliding() {
        let stick = coulomb_limit(Vec2::new(1e-8, 0.0), 1e6, 0.5, 1.0);
        assert!(!stick.sliding);
        assert_eq!(stick.force, Vec2::new(-1e-2, 0.0));
        let slide = coulomb_limit(Vec2::new(1e-6, 0.0), 1e6, 0.5, 1.0);
        assert!(slide.sliding);
        assert!((slide.force.norm() - 0.5).abs() < 1e-15);
        assert!((slide.xi.x - 0.5e-6).abs() < 1e-21);
    }

    /// mu = 0 means no tangential force at all in contact.
    #[test]
    fn frictionless_contact_has_no_tangential_force() {
        let c = coulomb_limit(Vec2::new(1e-8, 2e-8), 1e6, 0.0, 3.0);
        assert_eq!(c.force, Vec2::ZERO);
        assert_eq!(c.xi, Vec2::ZERO);
    }
}
