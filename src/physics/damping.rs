//! Global viscous damping, the term -c_i v_i of eq. (1) (docs/model.md §2.3).
//!
//! Three forms, all evaluated with the half-step velocity v^{n+1/2} (as YADE and
//! LIGGGHTS do):
//!
//! * `dimensionless` (default, the project reading of the paper's gamma = 0.7):
//!   c_i = gamma sqrt(k_r m_i) (kg/s); on a single spring k_r this is damping ratio gamma/2;
//! * `constant`: c_i = c (kg/s) for every particle, as LIGGGHTS' `fix viscous`;
//! * `radius-proportional`: c_i = c_per_radius * R_i (kg/s), as YADE's `LinearDragEngine`
//!   (F = -6 pi nu R v, i.e. c_per_radius = 6 pi nu).
//!
//! And one non-viscous form, `local` (Cundall's local damping, as PFC and the
//! bonded-particle model of Potyondy & Cundall 2004 use it; the other reading of the
//! paper's unitless gamma = 0.7): per component k, F_d,k = -alpha |F_k| sign(v_k), F the
//! unbalanced force (contacts, bonds and gravity) and v = v^{n+1/2}, alpha = gamma,
//! sign(0) = 0 ([`local_force`]). It takes the fraction alpha off the force that
//! accelerates a particle and adds it to the one that decelerates it, whatever the
//! particle's mass or the speed of the wall, and vanishes at equilibrium.

use crate::physics::math::{Real, Vec2};
use serde::{Deserialize, Serialize};

/// Damping model of the deck (`[damping] model = ...`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum DampingModel {
    /// c_i = gamma sqrt(k_r m_i) (default).
    #[default]
    Dimensionless,
    /// c_i = c (kg/s).
    Constant,
    /// c_i = c_per_radius R_i (kg/s).
    RadiusProportional,
    /// No damping.
    None,
    /// Cundall's local damping, F_d,k = -gamma |F_k| sign(v_k) per component (gamma in [0, 1)).
    Local,
}

/// The damping coefficients of a deck.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Damping {
    /// Which form.
    pub model: DampingModel,
    /// gamma (-), for `dimensionless`.
    pub gamma: Real,
    /// c (kg/s), for `constant`.
    pub c_kg_per_s: Real,
    /// c_per_radius (kg/(s m)), for `radius-proportional`.
    pub c_per_radius: Real,
}

impl Damping {
    /// No damping at all.
    pub const NONE: Damping = Damping { model: DampingModel::None, gamma: 0.0, c_kg_per_s: 0.0, c_per_radius: 0.0 };

    /// c_i (kg/s) of a particle of mass m (kg) and radius r (m) with normal stiffness k_r (N/m).
    pub fn coefficient(&self, mass: Real, radius: Real, k_r: Real) -> Real {
        match self.model {
            DampingModel::Dimensionless => self.gamma * (k_r * mass).sqrt(),
            DampingModel::Constant => self.c_kg_per_s,
            DampingModel::RadiusProportional => self.c_per_radius * radius,
            DampingModel::None | DampingModel::Local => 0.0,
        }
    }

    /// The reading in words, for reports: which law and its coefficient, e.g. "viscous,
    /// c_i = gamma sqrt(k_r m_i) on absolute velocities, gamma = 0.7".
    pub fn describe(&self) -> String {
        match self.model {
            DampingModel::Dimensionless => {
                format!("viscous, c_i = gamma sqrt(k_r m_i) on absolute velocities, gamma = {}", self.gamma)
            }
            DampingModel::Constant => format!("viscous, c_i = c = {} kg/s", self.c_kg_per_s),
            DampingModel::RadiusProportional => {
                format!("viscous, c_i = c_per_radius R_i, c_per_radius = {} kg/(s m)", self.c_per_radius)
            }
            DampingModel::None => "none".to_string(),
            DampingModel::Local => {
                format!("local (Cundall), F_d = -gamma |F| sign(v) per component, gamma = {}", self.gamma)
            }
        }
    }

    /// alpha of the local damping (-): gamma for `local`, 0 for the viscous forms.
    pub fn local_alpha(&self) -> Real {
        if self.model == DampingModel::Local {
            self.gamma
        } else {
            0.0
        }
    }
}

/// sign(x) with sign(0) = 0 (and of NaN: NaN).
#[inline(always)]
fn sign0(x: Real) -> Real {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        x * 0.0
    }
}

/// The local damping force on a particle (N): per component -alpha |f_k| sign(v_k), f the
/// unbalanced force (N), v the half-step velocity (m/s), alpha (-). The acceleration is
/// then (f + local_force(f, v, alpha)) / m. Written once in Rust and once in CUDA
/// (`kernels/integrate.cuh`, `bdem_local_damping`), the same operations in the same order.
#[inline(always)]
pub fn local_force(f: Vec2, v: Vec2, alpha: Real) -> Vec2 {
    Vec2::new(-(alpha * f.x.abs()) * sign0(v.x), -(alpha * f.y.abs()) * sign0(v.y))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each reading names its law and coefficient.
    #[test]
    fn describe_names_the_law_and_its_coefficient() {
        let d = Damping { model: DampingModel::Dimensionless, gamma: 0.7, c_kg_per_s: 0.0, c_per_radius: 0.0 };
        assert_eq!(d.describe(), "viscous, c_i = gamma sqrt(k_r m_i) on absolute velocities, gamma = 0.7");
        let l = Damping { model: DampingModel::Local, ..d };
        assert_eq!(l.describe(), "local (Cundall), F_d = -gamma |F| sign(v) per component, gamma = 0.7");
        assert_eq!(Damping::NONE.describe(), "none");
    }

    /// The three forms give their closed forms.
    #[test]
    fn coefficients_follow_their_formulas() {
        let d = Damping { model: DampingModel::Dimensionless, gamma: 0.7, c_kg_per_s: 0.0, c_per_radius: 0.0 };
        assert_eq!(d.coefficient(2e-11, 1e-5, 1.28e6), 0.7 * (1.28e6f64 * 2e-11).sqrt());
        let c = Damping { model: DampingModel::Constant, c_kg_per_s: 1e-4, ..d };
        assert_eq!(c.coefficient(2e-11, 1e-5, 1.28e6), 1e-4);
        let r = Damping { model: DampingModel::RadiusProportional, c_per_radius: 3.0, ..d };
        assert_eq!(r.coefficient(2e-11, 1e-5, 1.28e6), 3.0 * 1e-5);
        assert_eq!(Damping::NONE.coefficient(1.0, 1.0, 1.0), 0.0);
        let l = Damping { model: DampingModel::Local, gamma: 0.7, ..d };
        assert_eq!((l.coefficient(2e-11, 1e-5, 1.28e6), l.local_alpha(), d.local_alpha()), (0.0, 0.7, 0.0));
    }

    /// The local force opposes the velocity component by component with alpha |f_k|, and
    /// is zero where the velocity component is zero (exact: one product each).
    #[test]
    fn local_force_opposes_each_velocity_component() {
        let f = Vec2::new(-2.0, 3.0);
        assert_eq!(local_force(f, Vec2::new(1.0, -1.0), 0.5), Vec2::new(-1.0, 1.5));
        assert_eq!(local_force(f, Vec2::new(-4.0, 2.0), 0.5), Vec2::new(1.0, -1.5));
        let z = local_force(f, Vec2::new(0.0, 0.0), 0.5);
        assert!(z.x == 0.0 && z.y == 0.0);
    }
}
