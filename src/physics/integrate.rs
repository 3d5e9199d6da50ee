//! Velocity Verlet, eq. (2) of docs/model.md §4, with forces evaluated as f(r, v):
//!
//! ```text
//! r^{n+1}   = r^n + tau v^n + tau^2/2 f^n/m        (= r^n + tau v^{n+1/2})
//! v^{n+1/2} = v^n + tau/2 f^n/m
//! f^{n+1}   = f(r^{n+1}, v^{n+1/2})
//! v^{n+1}   = v^{n+1/2} + tau/2 f^{n+1}/m
//! ```
//! Every velocity-dependent term (damping, the tangential increment v_t tau) sees
//! v^{n+1/2}. For position-only forces this is the same trajectory as YADE's leapfrog and
//! LIGGGHTS' `fix nve` (validation/README.md, "How LIGGGHTS computes bdem's law" and "How
//! YADE computes bdem's law").
//!
//! Prescribed particles (walls) move as r += tau v with their velocity held fixed.

use crate::physics::math::{Real, Vec2};

/// First half of a step for a dynamic particle: v <- v + tau/2 a, then r <- r + tau v.
#[inline(always)]
pub fn half_kick_drift(r: &mut Vec2, v: &mut Vec2, a: Vec2, tau: Real) {
    *v += a * (0.5 * tau);
    *r += *v * tau;
}

/// Drift of a prescribed particle: r <- r + tau v.
#[inline(always)]
pub fn prescribed_drift(r: &mut Vec2, v: Vec2, tau: Real) {
    *r += v * tau;
}

/// Second half of a step: v <- v + tau/2 a with the new acceleration.
#[inline(always)]
pub fn final_kick(v: &mut Vec2, a: Vec2, tau: Real) {
    *v += a * (0.5 * tau);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Constant acceleration is integrated exactly: r = r0 + v0 t + a t^2/2, v = v0 + a t
    /// (to rounding, 1e-12 relative after 1000 steps).
    #[test]
    fn constant_acceleration_is_exact() {
        let (mut r, mut v) = (Vec2::new(1.0, 2.0), Vec2::new(0.5, -1.0));
        let a = Vec2::new(0.0, -9.81);
        let tau = 1e-3;
        for _ in 0..1000 {
            half_kick_drift(&mut r, &mut v, a, tau);
            final_kick(&mut v, a, tau);
        }
        let t = 1.0;
        let re = Vec2::new(1.0 + 0.5 * t, 2.0 - t - 0.5 * 9.81 * t * t);
        assert!((r - re).norm() < 1e-12 * re.norm());
        assert!((v - Vec2::new(0.5, -1.0 - 9.81)).norm() < 1e-12 * 10.0);
    }
}
