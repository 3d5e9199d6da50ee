//! The time-step bound of docs/model.md §4 (Hardy et al. 2009, eq. (3)).
//!
//! tau < 0.2 D_min / V_p with V_p = sqrt(E / rho) and, as the project reads the paper's
//! one-dimensional view, E = k_max / D_min (a spring k_max across a cell of side D_min).
//! Together: tau_max = 0.2 sqrt(rho D_min^3 / k_max).
//!
//! For scale: velocity Verlet on one spring k between two particles of mass m
//! (reduced mass m* = m/2) is stable for tau < 2 sqrt(m*/k) = sqrt(2m/k). For two
//! smallest particles, m = (pi/6) rho D_min^3, that is sqrt(pi/3) sqrt(rho D_min^3/k)
//! = 5.117 tau_max: on a single pair the bound is conservative by that factor
//! ([`PAIR_STABILITY_MULTIPLE`]).

use crate::physics::math::Real;
use serde::Serialize;

/// tau_crit / tau_max for two smallest particles on one spring: sqrt(pi/3) / 0.2.
pub const PAIR_STABILITY_MULTIPLE: Real = 5.116_633_539_732_442;

/// The default fraction of the bound used when a deck gives no time step.
pub const DEFAULT_FRACTION_OF_BOUND: Real = 0.8;

/// The bound and how it was computed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TimeStepBound {
    /// tau_max = 0.2 D_min / V_p (s).
    pub tau_max_s: Real,
    /// Smallest particle diameter D_min (m).
    pub d_min_m: Real,
    /// Largest stiffness k_max = max(k_r, k_a, k_t) (N/m).
    pub k_max_n_per_m: Real,
    /// Particle density rho (kg/m^3).
    pub density_kg_per_m3: Real,
    /// Particle-scale modulus E = k_max / D_min (Pa).
    pub modulus_pa: Real,
    /// P-wave speed V_p = sqrt(E / rho) (m/s).
    pub p_wave_speed_m_per_s: Real,
}

impl TimeStepBound {
    /// Computes the bound from the smallest radius (m), the density (kg/m^3) and the
    /// largest stiffness (N/m).
    pub fn new(r_min: Real, density: Real, k_max: Real) -> Self {
        let d_min = 2.0 * r_min;
        let e = k_max / d_min;
        let vp = (e / density).sqrt();
        TimeStepBound {
            tau_max_s: 0.2 * d_min / vp,
            d_min_m: d_min,
            k_max_n_per_m: k_max,
            density_kg_per_m3: density,
            modulus_pa: e,
            p_wave_speed_m_per_s: vp,
        }
    }

    /// A one-line explanation with the numbers, for messages.
    pub fn explain(&self) -> String {
        format!(
            "tau_max = 0.2 D_min / V_p = {:.4e} s, with D_min = 2 R_min = {:.4e} m, V_p = sqrt(E/rho) = {:.4e} m/s, \
             E = k_max / D_min = {:.4e} Pa (k_max = {:.4e} N/m), rho = {} kg/m^3 (docs/model.md §4, eq. 3)",
            self.tau_max_s,
            self.d_min_m,
            self.p_wave_speed_m_per_s,
            self.modulus_pa,
            self.k_max_n_per_m,
            self.density_kg_per_m3
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// tau_max = 0.2 sqrt(rho D^3 / k) for the paper preset: D = 20 um, rho = 2630,
    /// k = 1.28e6 gives 8.1084e-10 s (closed form, 1e-12 relative).
    #[test]
    fn bound_matches_closed_form() {
        let b = TimeStepBound::new(10e-6, 2630.0, 1.28e6);
        let expect = 0.2 * (2630.0f64 * 8e-15 / 1.28e6).sqrt();
        assert!((b.tau_max_s - expect).abs() <= 1e-12 * expect);
        assert!((b.tau_max_s - 8.1084e-10).abs() < 1e-13);
    }
}
