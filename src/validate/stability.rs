//! The energy check of a time-step case (`[stability]`), one for every case kind (bonded
//! pairs and clusters against LIGGGHTS, LIGGGHTS samples, YADE bonded samples).
//!
//! Velocity Verlet keeps a modified energy invariant per normal mode of a linear network
//! while omega_max tau < 2 (omega_max the network's largest angular frequency, rad/s; tau
//! the time step, s), so the energy relative to the start stays below the linear bound
//!
//! ```text
//! E / E_0 <= 1 / (1 - (omega_max tau / 2)^2)        (times 1 + bound_slack)
//! ```
//!
//! and grows without bound once omega_max tau > 2. A `bounded` case asserts the bound in
//! both codes (and that omega_max tau < 2, else the case contradicts itself); a
//! `diverges` case asserts that both codes' energy ratio reaches `diverge_ratio` (a run the
//! engine stopped as blown up before the ratio got there counts as infinite) and that
//! omega_max tau > 2.

use super::case::{Case, Expect, StabilityDef};
use super::compare::{two_code_plot, CaseComparison, Check};
use super::trajectory::Trajectory;
use crate::physics::math::Real;

/// The case's network and step, and how its energy ratio is named in the report.
#[derive(Clone, Copy, Debug)]
pub struct EnergyCheck<'a> {
    /// Largest angular frequency of the network at the start, omega_max (rad/s).
    pub omega_max: Real,
    /// The case's time step tau (s).
    pub dt: Real,
    /// bdem's stability bound on the time step, tau_max (s).
    pub tau_max: Real,
    /// What the network is, for the report's note (e.g. "bonded network").
    pub network: &'a str,
    /// The ratio's name in check rows and on the plot (e.g. "E/E0").
    pub ratio: &'a str,
}

impl<'a> EnergyCheck<'a> {
    /// The check of `case`: its time step and bdem's bound for it, with the network's
    /// `omega_max` (rad/s) and the report's names.
    pub fn of_case(case: &Case, omega_max: Real, network: &'a str, ratio: &'a str) -> Self {
        EnergyCheck { omega_max, dt: case.dt(), tau_max: case.bound().tau_max_s, network, ratio }
    }
}

/// One code's energy ratio at its output steps.
#[derive(Clone, Copy, Debug)]
pub struct EnergyTrace<'a> {
    /// Output steps (as reals, for the plot).
    pub steps: &'a [Real],
    /// The energy ratio at each of them (NaN: the energy overflowed).
    pub ratio: &'a [Real],
    /// Whether the run was stopped early as blown up.
    pub stopped: bool,
}

impl<'a> EnergyTrace<'a> {
    /// The ratio of a code's run `traj` at `steps`, stopped if the run was.
    pub fn of(steps: &'a [Real], ratio: &'a [Real], traj: &Trajectory) -> Self {
        EnergyTrace { steps, ratio, stopped: traj.stopped.is_some() }
    }
}

/// Pushes the stability note, rows and plot of case `name` onto `out`: the critical
/// multiple 2 / (omega_max tau_max), the step as a multiple of the bound, the bounded or
/// diverging expectation of `st` checked in bdem (`a`) and the peer (`b`), the first
/// output step at `diverge_ratio` (diverging cases), and `energy.png` (log10 of the ratio
/// when diverging).
pub fn push_energy_checks(
    out: &mut CaseComparison,
    name: &str,
    st: &StabilityDef,
    net: &EnergyCheck,
    a: EnergyTrace,
    peer: &str,
    b: EnergyTrace,
) {
    let wt = net.omega_max * net.dt;
    let half = 0.5 * wt;
    let crit = 2.0 / (net.omega_max * net.tau_max);
    let r = net.ratio;
    out.notes.push(format!(
        "{} at the start: omega_max = {:.4e} rad/s, omega_max tau = {wt:.4}, critical multiple of the bound \
         2/(omega_max tau_max) = {crit:.3}",
        net.network, net.omega_max
    ));
    let multiple = net.dt / net.tau_max;
    out.checks.push(Check::info(
        name,
        format!("dt / bdem bound (critical multiple {crit:.4})"),
        multiple,
        multiple,
        0.0,
    ));
    // The largest ratio; NaN (an overflowed energy) counts as infinite.
    let max = |t: &EnergyTrace| {
        t.ratio.iter().fold(Real::NEG_INFINITY, |m, &v| if v.is_nan() { Real::INFINITY } else { m.max(v) })
    };
    // A run the engine stopped as blown up before its recorded ratio reached the
    // threshold has diverged all the same: infinite.
    let diverged = |t: &EnergyTrace| {
        let m = max(t);
        if t.stopped && m < st.diverge_ratio {
            Real::INFINITY
        } else {
            m
        }
    };
    match st.expect {
        Expect::Bounded => {
            if half >= 1.0 {
                out.checks
                    .push(Check::failed(name, format!("case says bounded but omega_max tau / 2 = {half:.4} >= 1")));
            } else {
                let lin = 1.0 / (1.0 - half * half);
                out.checks.push(Check::at_most(
                    name,
                    format!("max {r} (linear bound {lin:.6} x (1 + {:.0e}))", st.bound_slack),
                    max(&a),
                    max(&b),
                    lin * (1.0 + st.bound_slack),
                ));
            }
        }
        Expect::Diverges => {
            if half < 1.0 {
                out.checks
                    .push(Check::failed(name, format!("case says diverges but omega_max tau / 2 = {half:.4} < 1")));
            }
            let first = |t: &EnergyTrace| {
                t.ratio
                    .iter()
                    .position(|v| v.is_nan() || *v >= st.diverge_ratio)
                    .map(|k| t.steps[k])
                    .unwrap_or(Real::NAN)
            };
            out.checks.push(Check::at_least(
                name,
                format!("max {r} (diverges; stopped below it: inf)"),
                diverged(&a),
                diverged(&b),
                st.diverge_ratio,
            ));
            out.checks.push(Check::info(
                name,
                format!("first output step with {r} >= {:.0e}", st.diverge_ratio),
                first(&a),
                first(&b),
                0.0,
            ));
        }
    }
    let (y, ya, yb): (String, Vec<Real>, Vec<Real>) = if st.expect == Expect::Diverges {
        (
            format!("log10({r})"),
            a.ratio.iter().map(|v| v.log10()).collect(),
            b.ratio.iter().map(|v| v.log10()).collect(),
        )
    } else {
        (r.to_string(), a.ratio.to_vec(), b.ratio.to_vec())
    };
    out.plots.push(two_code_plot(
        "energy.png",
        format!("{name}: energy relative to the start"),
        "step",
        &y,
        (a.steps, ya),
        peer,
        (b.steps, yb),
    ));
}

#[cfg(test)]
mod tests {
    use super::*;

    fn def(expect: Expect) -> StabilityDef {
        StabilityDef { expect, bound_slack: 0.0, diverge_ratio: 1e6, why: "test".into() }
    }

    /// A bounded case at omega_max tau = 1: the bound is 1 / (1 - 1/4) = 4/3; a ratio just
    /// under it passes, one just over fails; a diverging case whose run was stopped counts
    /// as diverged, and one at omega_max tau < 2 is refused as inconsistent.
    #[test]
    fn bound_and_divergence() {
        let net = EnergyCheck { omega_max: 1e6, dt: 1e-6, tau_max: 1e-6, network: "pair", ratio: "E/E0" };
        let steps = [0.0, 1.0, 2.0];
        let trace = |ratio: &'static [Real], stopped| EnergyTrace { steps: &steps, ratio, stopped };
        let checks = |expect, net: &EnergyCheck, a, b| {
            let mut out = CaseComparison::default();
            push_energy_checks(&mut out, "c", &def(expect), net, a, "P", b);
            out.checks
        };
        let ok = checks(Expect::Bounded, &net, trace(&[1.0, 1.3], false), trace(&[1.0, 1.33], false));
        assert!(ok.iter().all(|c| c.pass), "{ok:?}");
        let over = checks(Expect::Bounded, &net, trace(&[1.0, 1.34], false), trace(&[1.0], false));
        assert!(over.iter().any(|c| !c.pass), "{over:?}");

        let fast = EnergyCheck { dt: 3e-6, ..net };
        let (a, b) = (trace(&[1.0, 10.0], true), trace(&[1.0, 1e3, Real::NAN], false));
        let diverged = checks(Expect::Diverges, &fast, a, b);
        assert!(diverged.iter().all(|c| c.pass), "{diverged:?}");
        let inconsistent = checks(Expect::Diverges, &net, a, b);
        assert!(inconsistent.iter().any(|c| !c.pass), "{inconsistent:?}");
    }
}
