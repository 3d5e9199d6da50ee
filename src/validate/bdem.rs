//! bdem's side of a case, in one place: the run(s) every peer is compared with, chosen by
//! the kind of the case ([`CaseKind`]) and the peer it is written for. A case of particles
//! runs through [`engine`] (with the other rotation rule too for
//! `rotation_rule_difference`; breaks and damping for YADE cases), a granular sample
//! through [`sample`], a bonded sample through [`yade_sample`].

use super::case::{Case, CaseKind, PeerName, Quantity};
use super::engine::{self, BdemRun, BreakEvent};
use super::error::ValidateError;
use super::{sample, yade_sample};
use crate::physics::law::RotationRule;
use crate::physics::math::Real;

/// bdem's runs of one case.
#[derive(Clone, Debug)]
pub struct BdemSide {
    /// The run with the case's rule.
    pub run: BdemRun,
    /// The run with the other rotation rule, for `rotation_rule_difference`.
    pub other: Option<BdemRun>,
    /// The bond breaks of the run (YADE cases of particles), with step and mode.
    pub breaks: Vec<BreakEvent>,
    /// Energy at step 0 of a bonded sample (J; U_0 + E_k0), which its YADE script needs;
    /// 0 for the other kinds.
    pub e0: Real,
    /// Wall time of the run(s) (s).
    pub seconds: f64,
}

/// Runs bdem's side of a case. An engine that refuses the case (or a bond that breaks in
/// a LIGGGHTS case) is [`ValidateError::Engine`].
pub fn run(case: &Case) -> Result<BdemSide, ValidateError> {
    let t0 = std::time::Instant::now();
    let (run, other, breaks, e0) = match case.kind() {
        CaseKind::Sample => (sample::run_bdem_sample(case)?, None, Vec::new(), 0.0),
        CaseKind::BondedSample => {
            let (run, e0) = yade_sample::run_bdem_bonded(case)?;
            (run, None, Vec::new(), e0)
        }
        CaseKind::Pair if case.peer == PeerName::Yade => {
            let (run, breaks) = engine::run_bdem_yade(case)?;
            (run, None, breaks, 0.0)
        }
        CaseKind::Pair => {
            let main = engine::run_bdem(case, case.law.tangential_rotation)?;
            let other = if case.compares.iter().any(|c| c.quantity == Quantity::RotationRuleDifference) {
                let rule = match case.law.tangential_rotation {
                    RotationRule::Project => RotationRule::KeepNorm,
                    RotationRule::KeepNorm => RotationRule::Project,
                };
                Some(engine::run_bdem(case, rule)?)
            } else {
                None
            };
            (main, other, Vec::new(), 0.0)
        }
    };
    Ok(BdemSide { run, other, breaks, e0, seconds: t0.elapsed().as_secs_f64() })
}
