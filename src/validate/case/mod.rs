//! A validation case: one TOML file under `validation/cases/<peer>/`, the single source
//! from which bdem builds its own run and writes the peer's input deck.
//!
//! A case gives the particles (radius, position, velocity, driven or free), the law
//! (hooke/stiffness with tangential history, optionally harmonic bonds), the time step,
//! the number of steps and the output interval, and the comparisons with their
//! tolerances, each with the reason for its size (`why`). Unknown keys are refused
//! (`deny_unknown_fields`), and every number is checked before anything runs.
//!
//! ```toml
//! description = "..."
//! dt_s = 5e-10                # or dt_over_bound = 1.0 (bdem's TimeStepBound)
//! steps = 40
//! output_every = 1
//! density_kg_per_m3 = 2630.0
//!
//! [law]
//! k_n_n_per_m = 1.28e6        # k_r = k_a (LIGGGHTS kn; harmonic bond K = k_n/2)
//! k_t_n_per_m = 1.28e6
//! mu = 0.5
//! tangential_rotation = "project"
//!
//! [[particle]]
//! radius_m = 10e-6
//! position_m = [0.0, 0.0]
//! velocity_m_per_s = [1.0, 0.0]
//!
//! [[compare]]
//! quantity = "force"
//! tolerance = 1e-9
//! why = "..."
//! ```

mod compares;
mod error;
mod samples;

pub use compares::{CompareDef, Expect, Quantity, StabilityDef, FIRST_BREAKS_COMPARED};
pub use error::{CaseCheckError, CaseError};
pub use samples::{BondedSampleDef, SampleDef};

use crate::physics::law::{ContactParams, RotationRule};
use crate::physics::math::{Real, Vec2};
use crate::physics::particles::{sphere_mass, Group};
use crate::physics::timestep::TimeStepBound;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A case as read from its TOML file (see the module documentation for the layout).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Case name: the file stem (not a key of the file).
    #[serde(skip)]
    pub name: String,
    /// What the case checks and why it is built as it is (free text, several lines).
    pub description: String,
    /// Time step tau (s). Exactly one of `dt_s` and `dt_over_bound` is given.
    #[serde(default)]
    pub dt_s: Option<Real>,
    /// Time step as a multiple of bdem's stability bound
    /// ([`TimeStepBound`] of the smallest radius, the density and max(k_n, k_t)).
    #[serde(default)]
    pub dt_over_bound: Option<Real>,
    /// Number of steps run.
    pub steps: u64,
    /// Both codes write their state every `output_every` steps, and at step 0 (default 1).
    #[serde(default = "one")]
    pub output_every: u64,
    /// Particle density rho (kg/m^3); masses are the 3D m = 4/3 pi R^3 rho.
    pub density_kg_per_m3: Real,
    /// The contact (and bond) law.
    pub law: LawDef,
    /// The particles, in order (LIGGGHTS atom id = index + 1). A sample case gives none:
    /// [`crate::validate::setup::prepare`] generates them from `[sample]` or
    /// `[bonded_sample]`.
    #[serde(rename = "particle", default)]
    pub particles: Vec<ParticleDef>,
    /// A granular sample built by bdem (replaces `[[particle]]`, see
    /// [`crate::validate::sample`]).
    #[serde(default)]
    pub sample: Option<SampleDef>,
    /// The group of each particle: all [`Group::Material`] except the walls of a sample
    /// (empty for a sample until [`crate::validate::setup::prepare`]).
    #[serde(skip)]
    pub groups: Vec<Group>,
    /// The comparisons between the two codes.
    #[serde(rename = "compare", default)]
    pub compares: Vec<CompareDef>,
    /// The energy check of the time-step cases (optional).
    #[serde(default)]
    pub stability: Option<StabilityDef>,
    /// The peer the case is written for (default `liggghts`); `yade` cases live under
    /// `validation/cases/yade/` and may use what only YADE computes (bond breaking,
    /// bonded k_t, viscous damping, keep-norm rule).
    #[serde(default)]
    pub peer: PeerName,
    /// Viscous damping -c_i v_i of the free particles (YADE cases only; default none).
    #[serde(default)]
    pub damping: Option<DampingDef>,
    /// A bonded sample prepared by bdem's protocol (YADE cases; replaces `[[particle]]`,
    /// see [`crate::validate::yade_sample`]; its state: [`crate::validate::setup`]).
    #[serde(default)]
    pub bonded_sample: Option<BondedSampleDef>,
    /// A long case: `tests/yade_live.rs` runs it only with `--ignored`; `bdem validate`
    /// and the stored-reference test run it always (default false).
    #[serde(default)]
    pub slow: bool,
}

/// What a case is made of, which decides how its state is built
/// ([`crate::validate::setup`]) and how it is compared.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CaseKind {
    /// Particles given one by one (`[[particle]]`): pairs, clusters.
    Pair,
    /// An unbonded granular sample generated from `[sample]`.
    Sample,
    /// A bonded sample prepared from `[bonded_sample]`.
    BondedSample,
}

/// The peer code a case is written for.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PeerName {
    /// LIGGGHTS-PUBLIC 3.8.0 (`src/validate/peer/liggghts.rs`).
    #[default]
    Liggghts,
    /// YADE 2023.02a (`src/validate/peer/yade.rs`).
    Yade,
}

/// Viscous damping of a YADE case: bdem's `constant` (YADE: `PyRunner` adding -c v) or
/// `radius-proportional` (YADE: `LinearDragEngine`, nu = c_per_radius / (6 pi)) model.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DampingDef {
    /// `constant` or `radius-proportional` (bdem `damping.model`).
    pub model: crate::physics::damping::DampingModel,
    /// c (kg/s) of `constant`.
    #[serde(default)]
    pub c_kg_per_s: Real,
    /// c_per_radius (kg/(s m)) of `radius-proportional`: c_i = c_per_radius R_i.
    #[serde(default)]
    pub c_per_radius_kg_per_s_m: Real,
}

impl DampingDef {
    /// bdem's damping of the case.
    pub fn damping(&self) -> crate::physics::damping::Damping {
        crate::physics::damping::Damping {
            model: self.model,
            gamma: 0.0,
            c_kg_per_s: self.c_kg_per_s,
            c_per_radius: self.c_per_radius_kg_per_s_m,
        }
    }
}

fn one() -> u64 {
    1
}

/// The law of a case: LIGGGHTS `hooke/stiffness` + `tangential history`, no damping, and
/// for bonded cases harmonic bonds.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LawDef {
    /// Normal stiffness k_n (N/m): bdem k_r = k_a = k_n, LIGGGHTS `kn`, harmonic K = k_n/2.
    pub k_n_n_per_m: Real,
    /// Tangential stiffness k_t (N/m): bdem k_t, LIGGGHTS `kt`.
    pub k_t_n_per_m: Real,
    /// Friction coefficient mu (-): bdem mu, LIGGGHTS `coefficientFriction`.
    pub mu: Real,
    /// bdem's rotation rule; LIGGGHTS only has `project`, which every case must name.
    pub tangential_rotation: RotationRule,
    /// Bonds: bdem forms them with `System::form_bonds` (every pair with
    /// delta > -d_crit) and the same list is written as LIGGGHTS harmonic bonds
    /// (default false).
    #[serde(default)]
    pub bonded: bool,
    /// Bond length d_crit (m) of bonded cases (default 0: no bonds).
    #[serde(default)]
    pub d_crit_m: Real,
}

/// One particle of a case.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleDef {
    /// Radius R (m).
    pub radius_m: Real,
    /// Initial centre (m).
    pub position_m: [Real; 2],
    /// Initial velocity (m/s); for a driven particle without `orbit`, its constant
    /// prescribed velocity (default 0).
    #[serde(default)]
    pub velocity_m_per_s: [Real; 2],
    /// Driven: the motion is prescribed (bdem `Motion::Prescribed`; LIGGGHTS no
    /// integrator when at rest, `fix move linear` when moving, `fix move variable` on an
    /// orbit). Free particles are integrated (bdem velocity Verlet, LIGGGHTS `fix nve`).
    /// Default false.
    #[serde(default)]
    pub driven: bool,
    /// A driven particle moving on a circle (optional).
    #[serde(default)]
    pub orbit: Option<OrbitDef>,
}

/// Circular prescribed motion: the centre of the particle at step k is
/// c + r (cos(phi0 + k theta), sin(phi0 + k theta)), with r and phi0 from the initial
/// position; its velocity during step k is the chord (x_k - x_{k-1}) / tau, which is what
/// bdem's r += tau v of a prescribed particle needs to land on the circle.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct OrbitDef {
    /// Centre c of the circle (m).
    pub center_m: [Real; 2],
    /// Turn theta per step (rad).
    pub rad_per_step: Real,
}

impl Case {
    /// Reads and checks a case file; the name is the file stem.
    pub fn load(path: &Path) -> Result<Case, CaseError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| CaseError::Read { file: file.clone(), message: e.to_string() })?;
        let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        Case::from_toml(&name, &text).map_err(|error| CaseError::Invalid { file, error })
    }

    /// Parses and checks a case from TOML text; runs nothing (a generated sample's
    /// particles are built by [`crate::validate::setup::prepare`]).
    pub fn from_toml(name: &str, text: &str) -> Result<Case, CaseCheckError> {
        let value: toml::Value = toml::from_str(text).map_err(CaseCheckError::Syntax)?;
        let mut case: Case =
            crate::deck::deserialize_keyed(value).map_err(|(path, message)| CaseCheckError::Key { path, message })?;
        case.name = name.to_string();
        if let Some(def) = &case.sample {
            if case.bonded_sample.is_some() {
                return Err(CaseCheckError::Rule("give `[sample]` or `[bonded_sample]`, not both"));
            }
            if !case.particles.is_empty() {
                return Err(CaseCheckError::Rule("a case with `[sample]` gives no `[[particle]]`: they are generated"));
            }
            def.check()?;
            if case.law.bonded {
                return Err(CaseCheckError::Rule("a `[sample]` case is unbonded (d_crit = 0)"));
            }
            if case.output_every == 0 || case.steps % case.output_every != 0 {
                return Err(CaseCheckError::Rule(
                    "a `[sample]` case needs `steps` to be a multiple of `output_every` (the last record closes an interval of the mean top-row force)",
                ));
            }
        } else if let Some(def) = &case.bonded_sample {
            if !case.particles.is_empty() {
                return Err(CaseCheckError::Rule(
                    "a case with `[bonded_sample]` gives no `[[particle]]`: they are generated",
                ));
            }
            if case.peer != PeerName::Yade || !case.law.bonded {
                return Err(CaseCheckError::Rule("`[bonded_sample]` is for YADE cases with `law.bonded = true`"));
            }
            def.check()?;
        } else {
            case.groups = vec![Group::Material; case.particles.len()];
        }
        case.check()?;
        Ok(case)
    }

    fn check(&self) -> Result<(), CaseCheckError> {
        let pos = |key: &str, v: Real| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(CaseCheckError::NotPositive { key: key.to_string(), value: v })
            }
        };
        let nonneg = |key: &str, v: Real| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(CaseCheckError::Negative { key: key.to_string(), value: v })
            }
        };
        if !valid_name(&self.name) {
            return Err(CaseCheckError::Name(self.name.clone()));
        }
        match (self.dt_s, self.dt_over_bound) {
            (Some(dt), None) => pos("dt_s", dt)?,
            (None, Some(f)) => pos("dt_over_bound", f)?,
            _ => return Err(CaseCheckError::Rule("give exactly one of `dt_s` and `dt_over_bound`")),
        }
        if self.steps == 0 || self.output_every == 0 || self.steps % self.output_every != 0 {
            return Err(CaseCheckError::Steps { steps: self.steps, output_every: self.output_every });
        }
        pos("density_kg_per_m3", self.density_kg_per_m3)?;
        let l = &self.law;
        pos("law.k_n_n_per_m", l.k_n_n_per_m)?;
        nonneg("law.k_t_n_per_m", l.k_t_n_per_m)?;
        nonneg("law.mu", l.mu)?;
        nonneg("law.d_crit_m", l.d_crit_m)?;
        let yade = self.peer == PeerName::Yade;
        if yade {
            self.check_yade()?;
        } else if self.damping.is_some() {
            return Err(CaseCheckError::Rule("`[damping]` is only for YADE cases (`peer = \"yade\"`)"));
        }
        if !yade && l.tangential_rotation != RotationRule::Project {
            return Err(CaseCheckError::Rule(
                "`law.tangential_rotation` must be \"project\": it is the only rule LIGGGHTS has \
                 (compare the keep-norm rule with quantity = \"rotation_rule_difference\")",
            ));
        }
        if l.bonded {
            pos("law.d_crit_m", l.d_crit_m)?;
            if !yade && l.k_t_n_per_m != 0.0 {
                return Err(CaseCheckError::Rule(
                    "a bonded case needs `law.k_t_n_per_m` = 0: LIGGGHTS' harmonic bond has no tangential stiffness",
                ));
            }
        } else if l.d_crit_m != 0.0 {
            return Err(CaseCheckError::Rule("`law.d_crit_m` is only for bonded cases (`law.bonded = true`)"));
        }
        // The particles of a generated sample are checked by their generator.
        let pair = self.kind() == CaseKind::Pair;
        if pair && self.particles.len() < 2 {
            return Err(CaseCheckError::Rule("a case needs at least two `[[particle]]`"));
        }
        for (k, p) in self.particles.iter().enumerate() {
            pos(&format!("particle[{k}].radius_m"), p.radius_m)?;
            for (c, v) in p.position_m.iter().chain(p.velocity_m_per_s.iter()).enumerate() {
                if !v.is_finite() {
                    return Err(CaseCheckError::NotFinite { particle: k, component: c });
                }
            }
            if let Some(o) = &p.orbit {
                if !p.driven {
                    return Err(CaseCheckError::OrbitNotDriven { particle: k });
                }
                if !(o.rad_per_step.is_finite() && o.rad_per_step != 0.0 && o.center_m.iter().all(|v| v.is_finite())) {
                    return Err(CaseCheckError::BadOrbit { particle: k });
                }
                if p.velocity_m_per_s != [0.0, 0.0] {
                    return Err(CaseCheckError::OrbitVelocity { particle: k });
                }
                if self.orbit_radius_phase(k).0 <= 0.0 {
                    return Err(CaseCheckError::OrbitOnCentre { particle: k });
                }
            }
        }
        if pair
            && self.particles.iter().all(|p| p.driven)
            && self
                .compares
                .iter()
                .any(|c| matches!(c.quantity, Quantity::Velocity | Quantity::Displacement | Quantity::ExitVelocity))
        {
            return Err(CaseCheckError::Rule("velocity/displacement comparisons need a free particle"));
        }
        if self.compares.is_empty() && self.stability.is_none() {
            return Err(CaseCheckError::Rule("a case needs at least one `[[compare]]` or a `[stability]`"));
        }
        for (k, c) in self.compares.iter().enumerate() {
            pos(&format!("compare[{k}].tolerance"), c.tolerance)?;
            if c.why.trim().is_empty() {
                return Err(CaseCheckError::NoWhy { compare: k });
            }
            let sampled = self.sample.is_some() || self.bonded_sample.is_some();
            if c.quantity.is_sample_quantity() != sampled {
                return Err(CaseCheckError::SampleQuantity { compare: k, quantity: c.quantity.name(), sampled });
            }
            if c.quantity.is_pair_quantity() && self.particles.len() != 2 {
                return Err(CaseCheckError::PairQuantity { compare: k, quantity: c.quantity.name() });
            }
            if c.quantity == Quantity::FrictionRatio && l.mu == 0.0 {
                return Err(CaseCheckError::Compare { compare: k, rule: "`friction_ratio` needs mu > 0" });
            }
            if c.quantity == Quantity::RotationRuleDifference {
                let ok = self.particles[0].driven
                    && self.particles[0].velocity_m_per_s == [0.0, 0.0]
                    && self.particles[0].orbit.is_none()
                    && self.particles[1].orbit.as_ref().is_some_and(|o| o.center_m == self.particles[0].position_m);
                if !ok || l.bonded {
                    return Err(CaseCheckError::Compare {
                        compare: k,
                        rule: "`rotation_rule_difference` needs an unbonded pair where particle 1 orbits the fixed particle 0",
                    });
                }
            }
            if c.quantity == Quantity::BreakStep && !yade {
                return Err(CaseCheckError::Compare { compare: k, rule: "`break_step` is for YADE cases" });
            }
            if c.quantity == Quantity::Energy && self.stability.is_none() {
                return Err(CaseCheckError::Compare { compare: k, rule: "`energy` needs a `[stability]` section" });
            }
        }
        if let Some(s) = &self.stability {
            if (self.sample.is_some() || self.bonded_sample.is_some()) && self.output_every != 1 {
                return Err(CaseCheckError::Rule("`[stability]` of a sample case needs `output_every` = 1 (the work of the top row is summed step by step)"));
            }
            if self.sample.is_none() && self.bonded_sample.is_none() && l.k_t_n_per_m != 0.0 && l.mu != 0.0 {
                return Err(CaseCheckError::Rule(
                    "`[stability]` needs k_t = 0 or mu = 0: the energy has no tangential part",
                ));
            }
            nonneg("stability.bound_slack", s.bound_slack)?;
            if !(s.diverge_ratio.is_finite() && s.diverge_ratio > 1.0) {
                return Err(CaseCheckError::Rule("`stability.diverge_ratio` must be finite and > 1"));
            }
            if s.why.trim().is_empty() {
                return Err(CaseCheckError::Rule("`stability.why` must say why the bound holds"));
            }
            if pair && self.particles.iter().all(|p| p.driven) {
                return Err(CaseCheckError::Rule("`[stability]` needs a free particle"));
            }
        }
        Ok(())
    }

    /// The restrictions of a YADE case (`peer = "yade"`): the keep-norm rule (closest to
    /// YADE's first-order rotation), no orbit, no sample, no `[stability]`, damping
    /// `constant` or `radius-proportional` with a coefficient > 0, `break_step` only
    /// when bonded.
    fn check_yade(&self) -> Result<(), CaseCheckError> {
        use crate::physics::damping::DampingModel;
        if self.law.tangential_rotation != RotationRule::KeepNorm {
            return Err(CaseCheckError::Rule(
                "a YADE case uses `law.tangential_rotation` = \"keep-norm\": YADE's first-order rotation \
                 of the shear force keeps its norm to O(theta^2) per step, the projection does not",
            ));
        }
        if self.sample.is_some() || (self.stability.is_some() && self.bonded_sample.is_none()) {
            return Err(CaseCheckError::Rule(
                "`[sample]`, and `[stability]` without `[bonded_sample]`, are not supported in YADE cases",
            ));
        }
        if self.particles.iter().any(|p| p.orbit.is_some()) {
            return Err(CaseCheckError::Rule("`orbit` is not supported in YADE cases"));
        }
        if let Some(d) = &self.damping {
            let c = match d.model {
                DampingModel::Constant => d.c_kg_per_s,
                DampingModel::RadiusProportional => d.c_per_radius_kg_per_s_m,
                _ => {
                    return Err(CaseCheckError::Rule("`damping.model` must be \"constant\" or \"radius-proportional\""))
                }
            };
            if !(c.is_finite() && c > 0.0) {
                return Err(CaseCheckError::Rule("the coefficient of `damping.model` must be given, finite and > 0"));
            }
        }
        for c in &self.compares {
            if matches!(c.quantity, Quantity::Energy | Quantity::RotationRuleDifference) {
                return Err(CaseCheckError::NotForYade { quantity: c.quantity.name() });
            }
            if c.quantity == Quantity::BreakStep && !self.law.bonded {
                return Err(CaseCheckError::Rule("`break_step` needs `law.bonded = true`"));
            }
        }
        Ok(())
    }

    /// What the case is made of: given particles, `[sample]` or `[bonded_sample]`.
    pub fn kind(&self) -> CaseKind {
        match (&self.sample, &self.bonded_sample) {
            (Some(_), _) => CaseKind::Sample,
            (None, Some(_)) => CaseKind::BondedSample,
            (None, None) => CaseKind::Pair,
        }
    }

    /// Masses m = 4/3 pi R^3 rho (kg), in particle order.
    pub fn masses(&self) -> Vec<Real> {
        self.particles.iter().map(|p| sphere_mass(p.radius_m, self.density_kg_per_m3)).collect()
    }

    /// bdem's time-step bound for this case: smallest radius, the density and
    /// k_max = max(k_n, k_t) (k_a = k_r = k_n).
    pub fn bound(&self) -> TimeStepBound {
        let r_min = self.particles.iter().map(|p| p.radius_m).fold(Real::INFINITY, Real::min);
        TimeStepBound::new(r_min, self.density_kg_per_m3, self.law.k_n_n_per_m.max(self.law.k_t_n_per_m))
    }

    /// The time step tau (s).
    pub fn dt(&self) -> Real {
        match (self.dt_s, self.dt_over_bound) {
            (Some(dt), _) => dt,
            (None, Some(f)) => f * self.bound().tau_max_s,
            (None, None) => unreachable!("checked at load"),
        }
    }

    /// bdem's law for the case: k_r = k_a = k_n, k_t, d_crit, mu and the given rule.
    pub fn contact_params(&self, rule: RotationRule) -> ContactParams {
        let l = &self.law;
        ContactParams {
            k_r: l.k_n_n_per_m,
            k_a: l.k_n_n_per_m,
            k_t: l.k_t_n_per_m,
            d_crit: l.d_crit_m,
            mu: l.mu,
            rotation: rule as u32,
            _pad: 0,
        }
    }

    /// Radius r and initial phase phi0 (rad) of particle `k`'s orbit.
    pub fn orbit_radius_phase(&self, k: usize) -> (Real, Real) {
        let p = &self.particles[k];
        let o = p.orbit.as_ref().expect("an orbiting particle");
        let d = Vec2::new(p.position_m[0] - o.center_m[0], p.position_m[1] - o.center_m[1]);
        (d.norm(), d.y.atan2(d.x))
    }

    /// Centre of orbiting particle `k` at step `step` (m):
    /// c + r (cos(phi0 + step theta), sin(phi0 + step theta)).
    pub fn orbit_position(&self, k: usize, step: u64) -> Vec2 {
        let o = self.particles[k].orbit.as_ref().expect("an orbiting particle");
        let (r, phi0) = self.orbit_radius_phase(k);
        let phi = phi0 + o.rad_per_step * step as Real;
        Vec2::new(o.center_m[0] + r * phi.cos(), o.center_m[1] + r * phi.sin())
    }

    /// Indices of the free (integrated) particles.
    pub fn free_particles(&self) -> Vec<usize> {
        (0..self.particles.len()).filter(|&k| !self.particles[k].driven).collect()
    }
}

/// Case names are used as folder names: letters, digits, `_` and `-` only.
pub fn valid_name(s: &str) -> bool {
    !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
description = "two spheres"
dt_s = 5e-10
steps = 4
density_kg_per_m3 = 2630.0
[law]
k_n_n_per_m = 1.28e6
k_t_n_per_m = 1.28e6
mu = 0.5
tangential_rotation = "project"
[[particle]]
radius_m = 1e-5
position_m = [0.0, 0.0]
velocity_m_per_s = [1.0, 0.0]
[[particle]]
radius_m = 1.2e-5
position_m = [2.201e-5, 0.0]
[[compare]]
quantity = "force"
tolerance = 1e-9
why = "rounding"
"#;

    /// A good case loads, with the defaults filled in.
    #[test]
    fn good_case_loads_with_defaults() {
        let c = Case::from_toml("t", GOOD).unwrap();
        assert_eq!(c.output_every, 1);
        assert_eq!(c.dt(), 5e-10);
        assert!(!c.particles[1].driven);
        assert_eq!(c.free_particles(), vec![0, 1]);
    }

    /// An unknown key is refused with its path.
    #[test]
    fn unknown_key_is_refused() {
        let e = Case::from_toml("t", &GOOD.replace("mu = 0.5", "mu = 0.5\nmuu = 1")).unwrap_err().to_string();
        assert!(e.contains("key `law.muu`") && e.contains("unknown field `muu`"), "{e}");
    }

    /// The keep-norm rule is refused (LIGGGHTS cannot compute it), and so is a bonded
    /// case with a tangential stiffness.
    #[test]
    fn cases_liggghts_cannot_express_are_refused() {
        let e = Case::from_toml("t", &GOOD.replace("\"project\"", "\"keep-norm\"")).unwrap_err().to_string();
        assert!(e.contains("must be \"project\""), "{e}");
        let e = Case::from_toml("t", &GOOD.replace("mu = 0.5", "mu = 0.5\nbonded = true\nd_crit_m = 1e-6"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("k_t_n_per_m` = 0"), "{e}");
    }

    /// Both time-step keys, or none, are refused.
    #[test]
    fn exactly_one_time_step_key() {
        let e = Case::from_toml("t", &GOOD.replace("dt_s = 5e-10", "dt_s = 5e-10\ndt_over_bound = 1.0"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("exactly one"), "{e}");
        let e = Case::from_toml("t", &GOOD.replace("dt_s = 5e-10", "")).unwrap_err().to_string();
        assert!(e.contains("exactly one"), "{e}");
    }

    /// The orbit position at step 0 is the initial position (to rounding).
    #[test]
    fn orbit_starts_at_the_initial_position() {
        let t = GOOD.replace(
            "position_m = [2.201e-5, 0.0]",
            "position_m = [2.201e-5, 0.0]\ndriven = true\norbit = { center_m = [0.0, 0.0], rad_per_step = 0.01 }",
        );
        let c = Case::from_toml("t", &t).unwrap();
        let p = c.orbit_position(1, 0);
        assert!((p.x - 2.201e-5).abs() < 1e-20 && p.y.abs() < 1e-20);
    }
}
