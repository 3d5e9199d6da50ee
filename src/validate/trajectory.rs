//! What both codes give for a case: the frames of a run ([`Frame`], [`Trajectory`]), and
//! the number format of every generated peer input ([`num`]).

use crate::physics::math::{Real, Vec2};

/// The state of every particle at one output step.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Step number (0 = the initial state, forces evaluated without advancing history).
    pub step: u64,
    /// Centres (m).
    pub pos: Vec<Vec2>,
    /// Velocities (m/s) at the end of the step.
    pub vel: Vec<Vec2>,
    /// Net contact and bond force of the step (N).
    pub force: Vec<Vec2>,
    /// Scalar outputs of the step of a sample case, named by [`crate::validate::sample::SERIES`] (wall
    /// force sums, contact virial, kinetic energy); empty for particle cases. In a sample
    /// case `pos`, `vel` and `force` are filled at the first and last step only.
    pub series: Vec<Real>,
}

/// The frames of one code for one case.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trajectory {
    /// Frames in step order.
    pub frames: Vec<Frame>,
    /// Why the run stopped early, if it did (only diverging cases may).
    pub stopped: Option<String>,
}

/// Shortest round-trip text of a number (Rust's `{:e}`, e.g. `6.486909896090743e-10`), the
/// form every generated peer input uses: LIGGGHTS and Python (YADE) both read it back to
/// the same double.
pub fn num(v: Real) -> String {
    format!("{v:e}")
}
