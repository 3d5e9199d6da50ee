//! Global viscous damping, the term -c_i v_i of eq. (1) (MODEL.md §2).
//!
//! Three forms, all evaluated with the half-step velocity v^{n+1/2} (as YADE and
//! LIGGGHTS do):
//!
//! * `dimensionless` (default, the project reading of the paper's gamma = 0.7):
//!   c_i = gamma sqrt(k_r m_i) (kg/s); on a single spring k_r this is damping ratio gamma/2;
//! * `constant`: c_i = c (kg/s) for every particle, as LIGGGHTS' `fix viscous`;
//! * `radius-proportional`: c_i = c_per_radius * R_i (kg/s), as YADE's `LinearDragEngine`
//!   (F = -6 pi nu R v, i.e. c_per_radius = 6 pi nu).

use crate::math::Real;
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
            DampingModel::None => 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
    }
}
