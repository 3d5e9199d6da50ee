//! Scalar and vector types used everywhere in the engine.
//!
//! The rest of the code never spells the precision or the dimension: it uses [`Real`]
//! and [`Vec2`]. bdem is two-dimensional (docs/model.md §2: particles move in the x-y plane),
//! in double precision.

use serde::{Deserialize, Serialize};
use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub, SubAssign};

/// The floating-point type of every physical quantity (f64, SI units).
pub type Real = f64;

/// A 2-vector (x, y) in SI units of whatever it holds (m, m/s, N).
///
/// `#[repr(C)]` so that arrays of it have the layout of `double2` in the CUDA kernels.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vec2 {
    /// x component.
    pub x: Real,
    /// y component (gravity points along -y).
    pub y: Real,
}

impl Vec2 {
    /// The zero vector.
    pub const ZERO: Vec2 = Vec2 { x: 0.0, y: 0.0 };

    /// Builds (x, y).
    #[inline(always)]
    pub const fn new(x: Real, y: Real) -> Self {
        Vec2 { x, y }
    }
    /// Dot product a . b.
    #[inline(always)]
    pub fn dot(self, o: Vec2) -> Real {
        self.x * o.x + self.y * o.y
    }
    /// Squared length |a|^2.
    #[inline(always)]
    pub fn norm2(self) -> Real {
        self.dot(self)
    }
    /// Length |a|.
    #[inline(always)]
    pub fn norm(self) -> Real {
        self.norm2().sqrt()
    }
    /// 2D cross product (z component of a x b).
    #[inline(always)]
    pub fn cross(self, o: Vec2) -> Real {
        self.x * o.y - self.y * o.x
    }
    /// The vector turned by +90 degrees: (-y, x).
    #[inline(always)]
    pub fn perp(self) -> Vec2 {
        Vec2::new(-self.y, self.x)
    }
    /// True when both components are finite.
    #[inline(always)]
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
}

impl Add for Vec2 {
    type Output = Vec2;
    #[inline(always)]
    fn add(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x + o.x, self.y + o.y)
    }
}
impl Sub for Vec2 {
    type Output = Vec2;
    #[inline(always)]
    fn sub(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x - o.x, self.y - o.y)
    }
}
impl Neg for Vec2 {
    type Output = Vec2;
    #[inline(always)]
    fn neg(self) -> Vec2 {
        Vec2::new(-self.x, -self.y)
    }
}
impl Mul<Real> for Vec2 {
    type Output = Vec2;
    #[inline(always)]
    fn mul(self, s: Real) -> Vec2 {
        Vec2::new(self.x * s, self.y * s)
    }
}
impl Mul<Vec2> for Real {
    type Output = Vec2;
    #[inline(always)]
    fn mul(self, v: Vec2) -> Vec2 {
        Vec2::new(self * v.x, self * v.y)
    }
}
impl Div<Real> for Vec2 {
    type Output = Vec2;
    #[inline(always)]
    fn div(self, s: Real) -> Vec2 {
        Vec2::new(self.x / s, self.y / s)
    }
}
impl AddAssign for Vec2 {
    #[inline(always)]
    fn add_assign(&mut self, o: Vec2) {
        self.x += o.x;
        self.y += o.y;
    }
}
impl SubAssign for Vec2 {
    #[inline(always)]
    fn sub_assign(&mut self, o: Vec2) {
        self.x -= o.x;
        self.y -= o.y;
    }
}

/// A symmetric-or-not 2x2 tensor, row-major: `[[xx, xy], [yx, yy]]`, in the units of what
/// it holds (Pa for stress).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Tensor2 {
    /// xx component.
    pub xx: Real,
    /// xy component.
    pub xy: Real,
    /// yx component.
    pub yx: Real,
    /// yy component.
    pub yy: Real,
}

impl Tensor2 {
    /// The outer product a (x) b: T_kl = a_k b_l.
    #[inline(always)]
    pub fn outer(a: Vec2, b: Vec2) -> Tensor2 {
        Tensor2 { xx: a.x * b.x, xy: a.x * b.y, yx: a.y * b.x, yy: a.y * b.y }
    }
    /// Multiplies every component by s.
    #[inline(always)]
    pub fn scale(self, s: Real) -> Tensor2 {
        Tensor2 { xx: self.xx * s, xy: self.xy * s, yx: self.yx * s, yy: self.yy * s }
    }
    /// The symmetric part (T + T^T)/2.
    pub fn sym(self) -> Tensor2 {
        let m = 0.5 * (self.xy + self.yx);
        Tensor2 { xx: self.xx, xy: m, yx: m, yy: self.yy }
    }
}

/// Component-wise sum.
impl Add for Tensor2 {
    type Output = Tensor2;
    #[inline(always)]
    fn add(self, o: Tensor2) -> Tensor2 {
        Tensor2 { xx: self.xx + o.xx, xy: self.xy + o.xy, yx: self.yx + o.yx, yy: self.yy + o.yy }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn perp_is_orthogonal_and_same_length() {
        let a = Vec2::new(3.0, -4.0);
        assert_eq!(a.dot(a.perp()), 0.0);
        assert_eq!(a.perp().norm(), 5.0);
        assert_eq!(a.cross(a.perp()), 25.0);
    }
}
