//! The generated samples of a case: `[sample]` (an unbonded granular sample, LIGGGHTS
//! cases) and `[bonded_sample]` (a bonded sample prepared by bdem's protocol, YADE
//! cases). Definitions and their checks only: the particles are built from them by
//! [`crate::validate::setup`], never while a case is parsed.

use super::error::CaseCheckError;
use crate::deck::{Confinement, LoadingTest};
use crate::physics::damping::{Damping, DampingModel};
use crate::physics::math::Real;
use serde::{Deserialize, Serialize};

/// `[sample]` of a case file: the sample built by bdem (its particles replace the
/// `[[particle]]` list) and the loading shared by both codes.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SampleDef {
    /// Number of sample particles.
    pub n_particles: usize,
    /// Smallest radius R_min (m); also the wall particle radius.
    pub r_min_m: Real,
    /// Largest radius R_max (m); radii uniform in [R_min, R_max].
    pub r_max_m: Real,
    /// Inner width w of the box (m).
    pub box_width_m: Real,
    /// Inner height of the box for the deposition (m); the top row is then put on the
    /// highest particle.
    pub box_height_m: Real,
    /// Seed of radii and deposition.
    pub seed: u64,
    /// Speed of the top row, downwards (m/s).
    pub wall_speed_m_per_s: Real,
    /// Gravity g along -y (m/s^2), on the sample particles.
    pub gravity_m_per_s2: Real,
    /// Constant viscous damping c (kg/s): bdem `damping.model = "constant"`, LIGGGHTS
    /// `fix viscous`; both with the half-step velocity.
    pub damping_c_kg_per_s: Real,
    /// Out-of-plane thickness t for sigma_yy = F / (w t) (m); default R_min + R_max.
    #[serde(default)]
    pub thickness_m: Option<Real>,
    /// Steps of settling in bdem before the case starts (gravity, damping, the case's
    /// law, 0.8 x the time-step bound, top row away): the deposited contacts sit at
    /// delta = 0 to rounding, where the two codes' contact tests (bdem R_i + R_j - r > 0,
    /// LIGGGHTS r^2 < (R_i + R_j)^2) may disagree; gravity loads them to finite overlaps.
    pub settle_steps: u64,
    /// Start of the plateau (strain) for `plateau_stress`: the mean of sigma_yy over the
    /// records at eps >= this; default 0.002 (after the impact of the top row).
    #[serde(default)]
    pub plateau_from_eps: Option<Real>,
}

impl SampleDef {
    /// The thickness t (m).
    pub fn thickness(&self) -> Real {
        self.thickness_m.unwrap_or(self.r_min_m + self.r_max_m)
    }

    /// The damping of both codes: constant c (kg/s).
    pub fn damping(&self) -> Damping {
        Damping { model: DampingModel::Constant, gamma: 0.0, c_kg_per_s: self.damping_c_kg_per_s, c_per_radius: 0.0 }
    }

    /// Checks the numbers.
    pub fn check(&self) -> Result<(), CaseCheckError> {
        for (k, v) in [
            ("r_min_m", self.r_min_m),
            ("r_max_m", self.r_max_m),
            ("box_width_m", self.box_width_m),
            ("box_height_m", self.box_height_m),
            ("wall_speed_m_per_s", self.wall_speed_m_per_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(CaseCheckError::NotPositive { key: format!("sample.{k}"), value: v });
            }
        }
        for (k, v) in [("gravity_m_per_s2", self.gravity_m_per_s2), ("damping_c_kg_per_s", self.damping_c_kg_per_s)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(CaseCheckError::Negative { key: format!("sample.{k}"), value: v });
            }
        }
        if self.r_max_m < self.r_min_m || self.n_particles < 2 {
            return Err(CaseCheckError::Rule("`sample`: needs r_max_m >= r_min_m and n_particles >= 2"));
        }
        Ok(())
    }
}

/// `[bonded_sample]` of a YADE case: the sample bdem prepares (the paper preset's protocol
/// with these values) and the loading of both codes.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BondedSampleDef {
    /// Number of sample particles.
    pub n_particles: usize,
    /// Smallest radius R_min (m); also the wall particle radius.
    pub r_min_m: Real,
    /// Largest radius R_max (m).
    pub r_max_m: Real,
    /// Inner width of the box (m).
    pub box_width_m: Real,
    /// Inner height of the box for the deposition (m).
    pub box_height_m: Real,
    /// Seed of radii and deposition.
    pub seed: u64,
    /// `confined` (side walls kept) or `unconfined` (removed after bonding).
    pub confinement: Confinement,
    /// Speed of the top row, downwards (m/s).
    pub wall_speed_m_per_s: Real,
    /// Gravity g along -y (m/s^2).
    pub gravity_m_per_s2: Real,
    /// Damping c_i = c_per_radius R_i (kg/(s m)) in the preparation and in both codes
    /// (bdem `radius-proportional`, YADE `LinearDragEngine` nu = c_per_radius / (6 pi)).
    pub damping_c_per_radius_kg_per_s_m: Real,
    /// Bond length d_crit of the preparation (m): the bonds are the pairs with
    /// delta > -d_crit at bonding; default `law.d_crit_m`. The case's `law.d_crit_m` is
    /// the break threshold of the run (a large value: no breakage).
    #[serde(default)]
    pub bonding_d_crit_m: Option<Real>,
    /// The laboratory test (`uniaxial`, the default, or `diametral`: a disc cut from the
    /// packing before bonding, docs/model.md §9); the deck's `loading.test`.
    #[serde(default, skip_serializing_if = "LoadingTest::is_uniaxial")]
    pub test: LoadingTest,
    /// The diametral test's disc diameter D (m; default the box width); the deck's
    /// `loading.diameter_m`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub diameter_m: Option<Real>,
}

impl BondedSampleDef {
    /// Checks the numbers.
    pub fn check(&self) -> Result<(), CaseCheckError> {
        for (k, v) in [
            ("r_min_m", self.r_min_m),
            ("r_max_m", self.r_max_m),
            ("box_width_m", self.box_width_m),
            ("box_height_m", self.box_height_m),
            ("wall_speed_m_per_s", self.wall_speed_m_per_s),
            ("damping_c_per_radius_kg_per_s_m", self.damping_c_per_radius_kg_per_s_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(CaseCheckError::NotPositive { key: format!("bonded_sample.{k}"), value: v });
            }
        }
        if !(self.gravity_m_per_s2.is_finite() && self.gravity_m_per_s2 >= 0.0) {
            return Err(CaseCheckError::Rule("`bonded_sample.gravity_m_per_s2` must be finite and >= 0"));
        }
        if let Some(d) = self.diameter_m {
            if !(d.is_finite() && d > 0.0) {
                return Err(CaseCheckError::NotPositive { key: "bonded_sample.diameter_m".into(), value: d });
            }
        }
        if let Some(d) = self.bonding_d_crit_m {
            if !(d.is_finite() && d > 0.0) {
                return Err(CaseCheckError::Rule("`bonded_sample.bonding_d_crit_m` must be finite and > 0"));
            }
        }
        if self.r_max_m < self.r_min_m || self.n_particles < 2 {
            return Err(CaseCheckError::Rule("`bonded_sample`: needs r_max_m >= r_min_m and n_particles >= 2"));
        }
        Ok(())
    }
}
