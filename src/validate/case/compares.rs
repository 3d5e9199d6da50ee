//! What a case compares: the quantities (`[[compare]]`, each with its tolerance and the
//! reason for it) and the energy check of the time-step cases (`[stability]`).

use crate::physics::math::Real;
use serde::{Deserialize, Serialize};

/// A quantity compared between the codes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// Net contact/bond force on every particle (vector), every output step.
    Force,
    /// Velocity of every free particle (vector), every output step.
    Velocity,
    /// Displacement r - r0 of every free particle (vector), every output step.
    Displacement,
    /// Overlap delta = R_0 + R_1 - |r_0 - r_1| of the pair (two-particle cases).
    Overlap,
    /// Normal force on particle 0, f . n_01 (two-particle cases).
    NormalForce,
    /// Tangential force on particle 0, f . t with t = n_01 turned by +90 degrees.
    TangentialForce,
    /// |f_t| / (mu f_n) of the pair while in contact: < 1 sticking, 1 sliding.
    FrictionRatio,
    /// Final velocity of every free particle (vector), pointwise relative.
    ExitVelocity,
    /// Energy E = kinetic + bond/contact potential, relative to its start.
    Energy,
    /// bdem with the other rotation rule (keep-norm) against the peer on an orbit: the
    /// difference is reported, and the ratio of the tangential forces at the last step
    /// is checked against the closed form N (1 - cos theta) / (1 - cos^N theta).
    RotationRuleDifference,
    /// Sample cases: contact force sums of the top, bottom, left and right wall rows
    /// (vectors), every output step.
    WallForces,
    /// Sample cases: the contact virial (xx, yy, xy) summed over pairs, every output step.
    Virial,
    /// Sample cases: sigma_yy = F_top,y / (w t) against eps_yy = v t / h0.
    StressStrain,
    /// Sample cases: the largest sigma_yy of the run, pointwise relative.
    PeakStress,
    /// Sample cases: the plateau, the mean of sigma_yy over the records with eps >=
    /// `sample.plateau_from_eps` (after the top row's impact), pointwise relative.
    PlateauStress,
    /// YADE cases: the step at which each bond breaks, and how (tension or shear); the
    /// error is the difference in steps (tolerance 0.5: the same step).
    BreakStep,
    /// Bonded-sample cases: Young's modulus E of the sigma_yy(eps) curve
    /// ([`crate::physics::measure::curve_properties`]), pointwise relative.
    YoungsModulus,
    /// Bonded-sample cases: the number of broken bonds at the peer's peak and at the end,
    /// pointwise relative.
    BrokenBonds,
    /// Bonded-sample cases: the step of each of the first bond breaks (the k-th break at
    /// the first output step with k bonds broken, k = 1 ..= [`FIRST_BREAKS_COMPARED`]),
    /// the error the difference in steps (with `output_every = 1` and tolerance 0.5: the
    /// same steps).
    FirstBreaks,
}

/// How many of the first bond breaks `first_breaks` compares.
pub const FIRST_BREAKS_COMPARED: usize = 5;

impl Quantity {
    /// The name used in case files and reports.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Force => "force",
            Quantity::Velocity => "velocity",
            Quantity::Displacement => "displacement",
            Quantity::Overlap => "overlap",
            Quantity::NormalForce => "normal_force",
            Quantity::TangentialForce => "tangential_force",
            Quantity::FrictionRatio => "friction_ratio",
            Quantity::ExitVelocity => "exit_velocity",
            Quantity::Energy => "energy",
            Quantity::RotationRuleDifference => "rotation_rule_difference",
            Quantity::WallForces => "wall_forces",
            Quantity::Virial => "virial",
            Quantity::StressStrain => "stress_strain",
            Quantity::PeakStress => "peak_stress",
            Quantity::PlateauStress => "plateau_stress",
            Quantity::BreakStep => "break_step",
            Quantity::YoungsModulus => "youngs_modulus",
            Quantity::BrokenBonds => "broken_bonds",
            Quantity::FirstBreaks => "first_breaks",
        }
    }

    /// True for the quantities of sample cases.
    pub fn is_sample_quantity(self) -> bool {
        matches!(
            self,
            Quantity::WallForces
                | Quantity::Virial
                | Quantity::StressStrain
                | Quantity::PeakStress
                | Quantity::PlateauStress
                | Quantity::YoungsModulus
                | Quantity::BrokenBonds
                | Quantity::FirstBreaks
        )
    }

    /// True for quantities defined on the pair of a two-particle case.
    pub fn is_pair_quantity(self) -> bool {
        matches!(
            self,
            Quantity::Overlap
                | Quantity::NormalForce
                | Quantity::TangentialForce
                | Quantity::FrictionRatio
                | Quantity::RotationRuleDifference
        )
    }
}

/// One comparison of a case and its tolerance.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CompareDef {
    /// What is compared.
    pub quantity: Quantity,
    /// Largest accepted error (relative; see [`crate::validate::compare`] for the norm).
    pub tolerance: Real,
    /// Why this tolerance: where the remaining difference comes from and its size.
    pub why: String,
}

/// What the time-step cases expect of the energy.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Expect {
    /// E_k / E_0 stays below 1 / (1 - (omega_max tau / 2)^2) (times 1 + `bound_slack`).
    Bounded,
    /// E_k / E_0 exceeds `diverge_ratio` within the run.
    Diverges,
}

/// The energy check of a time-step case.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct StabilityDef {
    /// Bounded or diverging.
    pub expect: Expect,
    /// Relative slack on the linear bound for `bounded` (geometric non-linearity),
    /// default 0.
    #[serde(default)]
    pub bound_slack: Real,
    /// Energy ratio that counts as divergence for `diverges` (default 1e6).
    #[serde(default = "default_diverge_ratio")]
    pub diverge_ratio: Real,
    /// Why the bound and the expectation hold.
    pub why: String,
}

fn default_diverge_ratio() -> Real {
    1e6
}
