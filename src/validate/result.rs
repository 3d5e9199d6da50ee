//! One case compared ([`CaseResult`]): the case, both codes' frames, the checks and the
//! run times; what the driver returns and the report writes.

use super::case::Case;
use super::compare::{CaseComparison, Check};
use super::engine::BdemRun;
use super::trajectory::Trajectory;

/// One case compared.
#[derive(Clone, Debug)]
pub struct CaseResult {
    /// The case.
    pub case: Case,
    /// bdem's run.
    pub bdem: BdemRun,
    /// The peer's frames.
    pub peer: Trajectory,
    /// The checks, plots and notes.
    pub comparison: CaseComparison,
    /// Wall time of bdem's run(s) (s).
    pub bdem_seconds: f64,
    /// Wall time of the peer's run (s), when it ran live.
    pub peer_seconds: Option<f64>,
}

/// The first check of case `case` in `results` whose quantity (the table's line label)
/// starts with `quantity`; how the tests read the issues' statements from a comparison.
pub fn find_check<'a>(results: &'a [CaseResult], case: &str, quantity: &str) -> Option<&'a Check> {
    results.iter().find(|r| r.case.name == case)?.comparison.checks.iter().find(|c| c.quantity.starts_with(quantity))
}

impl CaseResult {
    /// True when every check passed.
    pub fn passed(&self) -> bool {
        self.comparison.checks.iter().all(|c| c.pass)
    }
}

/// A bdem run with no frames, for a case whose bdem side could not run.
pub(crate) fn empty_run(case: &Case) -> BdemRun {
    BdemRun {
        trajectory: Trajectory::default(),
        bonds: Vec::new(),
        rule: case.law.tangential_rotation,
        models_part_at: None,
    }
}

/// The result of a case that could not be compared: one failed check with the message.
pub(crate) fn failed_result(case: &Case, bdem: BdemRun, secs: f64, message: String) -> CaseResult {
    let mut comparison = CaseComparison::default();
    comparison.checks.push(Check::failed(&case.name, format!("run failed: {message}")));
    CaseResult {
        case: case.clone(),
        bdem,
        peer: Trajectory::default(),
        comparison,
        bdem_seconds: secs,
        peer_seconds: None,
    }
}
