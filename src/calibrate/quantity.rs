//! The quantities of a run that a calibration target may name (the scalars of
//! `summary.json`: sigma_c, E, E_0, eps at the peak; the broken-bond fraction at the peak
//! and the stress at a given strain, read from the run's records), and the target: a
//! quantity with its measured value, unit and tolerance.

use crate::deck::StressSource;
use crate::protocol::RunResult;
use serde::{Deserialize, Serialize};

/// A quantity of a run a target may name: a key of `summary.json`, or (the broken-bond
/// fraction) one read from the run's records at the peak.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// Compressive strength sigma_c (Pa): the peak of the stress-strain curve.
    SigmaCPa,
    /// Young's modulus E (Pa): the least-squares slope in the band sigma_c/4 < sigma <
    /// 3 sigma_c/4 before the peak (docs/model.md); a run without it (too few points in
    /// the band) does not count.
    YoungsModulusPa,
    /// The initial tangent modulus E_0 (Pa): the least-squares slope over the strain
    /// window [`crate::physics::measure::INITIAL_WINDOW_STRAIN`] from the seating record
    /// (`summary.json` `e_forms.initial`); unlike E it does not depend on where the band
    /// before the peak falls, so a late second peak does not move it.
    YoungsModulusInitialPa,
    /// Strain at the peak eps_peak (-).
    EpsAtPeak,
    /// Fraction of the bonds formed that broke during loading up to the peak (-):
    /// (broken at the peak record - broken before loading) / bonds formed. A run with no
    /// bond broken by its peak does not count (the surrogate fits ln of it).
    BrokenBondFractionAtPeak,
    /// The stress at a given strain (Pa), the target's `strain`
    /// ([`crate::physics::measure::stress_at_strain`] on the curve of the stress source): the
    /// points of a measured curve (`[target_curve]`, [`super::curve`]).
    StressAtStrainPa,
}

/// Every quantity, in the order of the error messages.
pub const QUANTITIES: &[Quantity] = &[
    Quantity::SigmaCPa,
    Quantity::YoungsModulusPa,
    Quantity::YoungsModulusInitialPa,
    Quantity::EpsAtPeak,
    Quantity::BrokenBondFractionAtPeak,
    Quantity::StressAtStrainPa,
];

/// The quantities that are one number per run (all but the stress at a strain).
pub fn scalar_quantities() -> impl Iterator<Item = Quantity> {
    QUANTITIES.iter().copied().filter(|q| *q != Quantity::StressAtStrainPa)
}

impl Quantity {
    /// Its key in the calibration file (for all but the broken-bond fraction, also its key
    /// in `summary.json`).
    pub fn key(self) -> &'static str {
        match self {
            Quantity::SigmaCPa => "sigma_c_pa",
            Quantity::YoungsModulusPa => "youngs_modulus_pa",
            Quantity::YoungsModulusInitialPa => "youngs_modulus_initial_pa",
            Quantity::EpsAtPeak => "eps_at_peak",
            Quantity::BrokenBondFractionAtPeak => "broken_bond_fraction_at_peak",
            Quantity::StressAtStrainPa => "stress_at_strain_pa",
        }
    }

    /// Short symbol for tables and figures.
    pub fn symbol(self) -> &'static str {
        match self {
            Quantity::SigmaCPa => "sigma_c",
            Quantity::YoungsModulusPa => "E",
            Quantity::YoungsModulusInitialPa => "E_0",
            Quantity::EpsAtPeak => "eps_peak",
            Quantity::BrokenBondFractionAtPeak => "broken_at_peak",
            Quantity::StressAtStrainPa => "sigma",
        }
    }

    /// The units a target may be given in, with their factor to SI (Pa or -).
    pub fn units(self) -> &'static [(&'static str, f64)] {
        match self {
            Quantity::SigmaCPa
            | Quantity::YoungsModulusPa
            | Quantity::YoungsModulusInitialPa
            | Quantity::StressAtStrainPa => &[("Pa", 1.0), ("kPa", 1e3), ("MPa", 1e6), ("GPa", 1e9)],
            Quantity::EpsAtPeak | Quantity::BrokenBondFractionAtPeak => &[("-", 1.0), ("%", 1e-2)],
        }
    }

    /// Its value in a finished run (SI units), at `strain` for the stress at a strain
    /// (ignored by the others); None where the run has none (E without a fit band, no
    /// bond broken by the peak, no strain given) or a value that is not positive (the
    /// surrogate fits ln of it).
    pub fn of(self, r: &RunResult, strain: Option<f64>) -> Option<f64> {
        let s = &r.summary;
        let v = match self {
            Quantity::SigmaCPa => Some(s.sigma_c_pa),
            Quantity::YoungsModulusPa => s.youngs_modulus_pa,
            Quantity::YoungsModulusInitialPa => s.e_forms.initial.slope_pa,
            Quantity::EpsAtPeak => Some(s.eps_at_peak),
            Quantity::BrokenBondFractionAtPeak => broken_fraction_at_peak(r),
            Quantity::StressAtStrainPa => {
                let (eps, sigma) = main_curve(r);
                strain.and_then(|at| crate::physics::measure::stress_at_strain(&eps, &sigma, at))
            }
        };
        v.filter(|v| v.is_finite() && *v > 0.0)
    }
}

/// The key among a run's values of the stress at `strain`: "stress_at_strain_pa@" and the
/// strain's shortest round-trip form ("stress_at_strain_pa@0.0125").
pub fn stress_key(strain: f64) -> String {
    format!("{}@{strain:?}", Quantity::StressAtStrainPa.key())
}

/// The run's curve (strain, stress of the summary's stress source), the one sigma_c is
/// read from.
fn main_curve(r: &RunResult) -> (Vec<f64>, Vec<f64>) {
    let eps = r.records.iter().map(|x| x.eps_yy).collect();
    let sigma = r
        .records
        .iter()
        .map(|x| match r.summary.stress_source {
            StressSource::Contacts => x.sigma_yy_contacts_pa,
            StressSource::Wall => x.sigma_yy_wall_pa,
        })
        .collect();
    (eps, sigma)
}

/// (broken at the peak record - broken before loading) / bonds formed, the peak being
/// that of the summary's stress source (the record [`crate::physics::measure::curve_properties`]
/// finds, as for sigma_c). None without bonds or records.
fn broken_fraction_at_peak(r: &RunResult) -> Option<f64> {
    let s = &r.summary;
    if s.n_bonds_formed == 0 {
        return None;
    }
    let (eps, sigma) = main_curve(r);
    let peak = crate::physics::measure::curve_properties(&eps, &sigma)?.peak_index;
    let at = &r.records[peak];
    let before = s.broken_before_loading_tension + s.broken_before_loading_shear;
    let broken = (at.broken_tension + at.broken_shear).saturating_sub(before);
    Some(broken as f64 / s.n_bonds_formed as f64)
}

/// Largest relative tolerance of a target (a tolerance of 50 % is no target).
pub const MAX_TOLERANCE: f64 = 0.5;

/// One target: a quantity, its measured value and unit, and the relative tolerance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Target {
    /// The quantity of summary.json.
    pub quantity: Quantity,
    /// The value, in `unit` (> 0).
    pub value: f64,
    /// The unit of `value` ([`Quantity::units`]).
    pub unit: String,
    /// Relative tolerance (0 < tol <= 0.5, default 0.05): a point meets the target when
    /// the mean over its realizations m has |m - value| <= tolerance * value.
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
    /// The strain (-) of a `stress_at_strain_pa` target (required there, refused for the
    /// other quantities).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strain: Option<f64>,
    /// The measured curve a target was read from (`[target_curve]`'s file), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curve: Option<String>,
}

fn default_tolerance() -> f64 {
    0.05
}

impl Target {
    /// A target on a scalar quantity (no strain, no curve).
    pub fn scalar(quantity: Quantity, value: f64, unit: &str, tolerance: f64) -> Target {
        Target { quantity, value, unit: unit.to_string(), tolerance, strain: None, curve: None }
    }

    /// Its key among a run's values: the quantity's key, with `@strain` for the stress at
    /// a strain ("stress_at_strain_pa@0.0125").
    pub fn key(&self) -> String {
        match (self.quantity, self.strain) {
            (Quantity::StressAtStrainPa, Some(e)) => stress_key(e),
            (q, _) => q.key().to_string(),
        }
    }

    /// Short label for tables and log lines ("sigma_c", "sigma(eps = 1.25 %)").
    pub fn label(&self) -> String {
        match (self.quantity, self.strain) {
            (Quantity::StressAtStrainPa, Some(e)) => format!("sigma(eps = {:.4} %)", 100.0 * e),
            (q, _) => q.symbol().to_string(),
        }
    }

    /// The value in SI units (Pa or -).
    pub fn si_value(&self) -> f64 {
        let f = self.quantity.units().iter().find(|u| u.0 == self.unit).map(|u| u.1).unwrap_or(f64::NAN);
        self.value * f
    }

    /// Relative misfit (m - value) / value of an SI value m.
    pub fn misfit(&self, m: f64) -> f64 {
        (m - self.si_value()) / self.si_value()
    }
}
