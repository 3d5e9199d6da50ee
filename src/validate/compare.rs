//! The comparison of bdem against a peer: one helper for the relative error and its
//! tolerance ([`Check::relative`]), one report line ([`Check::line`]), used by every
//! comparison of every case.
//!
//! Norms. A series (one value per output step) is compared in the max norm relative to
//! the peak of the peer's series: error = max_k |a_k - b_k| / max_k |b_k| (vectors by
//! their Euclidean length). A pointwise relative error is meaningless where a series
//! crosses zero (the force at the first and last contact step, a velocity reversing);
//! relative to the peak it bounds the error of every step at the scale of the quantity.
//! A single value (exit velocity, a ratio at the last step) is compared pointwise:
//! |a - b| / |b|.

use super::case::{Case, Expect};
use super::trajectory::Trajectory;
use crate::physics::math::{Real, Vec2};

/// What a check asserts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Criterion {
    /// error <= tolerance, error a relative error from [`relative_error`].
    Relative {
        /// Largest accepted relative error.
        tolerance: Real,
    },
    /// Both values <= bound (an energy bound).
    AtMost {
        /// Upper bound.
        bound: Real,
    },
    /// Both values >= threshold (divergence).
    AtLeast {
        /// Lower bound.
        threshold: Real,
    },
    /// Reported, not asserted.
    Info,
}

/// One line of the comparison table.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    /// Case name.
    pub case: String,
    /// What was compared (with the particle and the worst step where it applies).
    pub quantity: String,
    /// bdem's value (at the worst step for series).
    pub bdem: Real,
    /// The peer's value (at the worst step for series).
    pub peer: Real,
    /// The error (relative), or for bound checks the worse of the two values.
    pub error: Real,
    /// What is asserted.
    pub criterion: Criterion,
    /// Whether it holds.
    pub pass: bool,
}

/// Relative error |a - b| / scale; with scale = 0 it is 0 when a = b, else infinite.
/// Non-finite inputs give infinity (never a pass).
pub fn relative_error(a: Real, b: Real, scale: Real) -> Real {
    if !(a.is_finite() && b.is_finite() && scale.is_finite()) {
        return Real::INFINITY;
    }
    let d = (a - b).abs();
    if d == 0.0 {
        0.0
    } else if scale > 0.0 {
        d / scale
    } else {
        Real::INFINITY
    }
}

/// Max over k of |a_k - b_k| (vectors of components) relative to the peak norm of b:
/// (error, worst index); infinite where a component is not finite.
pub fn max_norm_error(a: &[Vec<Real>], b: &[Vec<Real>]) -> (Real, usize) {
    let norm = |v: &[Real]| v.iter().map(|x| x * x).sum::<Real>().sqrt();
    let scale = b.iter().map(|v| norm(v)).fold(0.0, Real::max);
    let mut worst = (0.0, 0);
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        let d: Vec<Real> = x.iter().zip(y).map(|(p, q)| p - q).collect();
        let e = if x.iter().chain(y).all(|v| v.is_finite()) {
            relative_error(0.0, norm(&d), scale)
        } else {
            Real::INFINITY
        };
        if e > worst.0 || e.is_nan() {
            worst = (e, k);
        }
    }
    worst
}

impl Check {
    /// The relative comparison every case uses: error = |bdem - peer| / scale
    /// ([`relative_error`]), pass when error <= tolerance.
    pub fn relative(case: &str, quantity: String, bdem: Real, peer: Real, scale: Real, tolerance: Real) -> Check {
        Check::from_error(case, quantity, bdem, peer, relative_error(bdem, peer, scale), tolerance)
    }

    /// A relative check whose error was computed by [`relative_error`] elsewhere (the
    /// max over a series).
    pub fn from_error(case: &str, quantity: String, bdem: Real, peer: Real, error: Real, tolerance: Real) -> Check {
        let pass = error <= tolerance;
        Check { case: case.into(), quantity, bdem, peer, error, criterion: Criterion::Relative { tolerance }, pass }
    }

    /// Both values at most `bound`.
    pub fn at_most(case: &str, quantity: String, bdem: Real, peer: Real, bound: Real) -> Check {
        let worse = if bdem.is_nan() || peer.is_nan() { Real::NAN } else { bdem.max(peer) };
        Check {
            case: case.into(),
            quantity,
            bdem,
            peer,
            error: worse,
            criterion: Criterion::AtMost { bound },
            pass: worse <= bound,
        }
    }

    /// Both values at least `threshold`.
    pub fn at_least(case: &str, quantity: String, bdem: Real, peer: Real, threshold: Real) -> Check {
        let worse = if bdem.is_nan() || peer.is_nan() { Real::NAN } else { bdem.min(peer) };
        Check {
            case: case.into(),
            quantity,
            bdem,
            peer,
            error: worse,
            criterion: Criterion::AtLeast { threshold },
            pass: worse >= threshold,
        }
    }

    /// A reported value, not asserted (always passes).
    pub fn info(case: &str, quantity: String, bdem: Real, peer: Real, error: Real) -> Check {
        Check { case: case.into(), quantity, bdem, peer, error, criterion: Criterion::Info, pass: true }
    }

    /// A failed check with a reason in the quantity (frames missing and the like).
    pub fn failed(case: &str, quantity: String) -> Check {
        Check {
            case: case.into(),
            quantity,
            bdem: Real::NAN,
            peer: Real::NAN,
            error: Real::INFINITY,
            criterion: Criterion::Relative { tolerance: 0.0 },
            pass: false,
        }
    }

    /// Header of the table, aligned with [`Check::line`]; `peer` names the peer column.
    pub fn header(peer: &str) -> String {
        format!(
            "{:<20} {:<62} {:>24} {:>24} {:>11} {:>14} {:>5}",
            "case", "quantity", "bdem", peer, "error", "tolerance", "pass"
        )
    }

    /// The report line: case, quantity, bdem, peer, error, tolerance, pass.
    pub fn line(&self) -> String {
        let (err, tol) = match self.criterion {
            Criterion::Relative { tolerance } => (format!("{:.2e}", self.error), format!("{tolerance:.1e}")),
            Criterion::AtMost { bound } => (format!("{:.8}", self.error), format!("<= {bound:.8}")),
            Criterion::AtLeast { threshold } => (format!("{:.3e}", self.error), format!(">= {threshold:.1e}")),
            Criterion::Info => (format!("{:.2e}", self.error), "(info)".into()),
        };
        let pass = match (self.criterion, self.pass) {
            (Criterion::Info, _) => "info",
            (_, true) => "ok",
            (_, false) => "FAIL",
        };
        format!(
            "{:<20} {:<62} {:>24.16e} {:>24.16e} {:>11} {:>14} {:>5}",
            self.case, self.quantity, self.bdem, self.peer, err, tol, pass
        )
    }
}

/// One curve of a plot (owned data; the report turns it into a plot series).
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    /// Legend label.
    pub label: String,
    /// Abscissae.
    pub x: Vec<Real>,
    /// Ordinates.
    pub y: Vec<Real>,
    /// RGB colour.
    pub color: (u8, u8, u8),
    /// Line width (px).
    pub width: u32,
}

/// A plot of a pair (or two pairs) of curves: bdem's and the peer's.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotData {
    /// File name in the case's report folder (`.png`).
    pub file: String,
    /// Title.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// The curves.
    pub curves: Vec<Curve>,
}

/// Everything compared for one case.
#[derive(Clone, Debug, Default)]
pub struct CaseComparison {
    /// The table lines.
    pub checks: Vec<Check>,
    /// The plots.
    pub plots: Vec<PlotData>,
    /// Free-text notes (stopped runs, sliding phases).
    pub notes: Vec<String>,
}

pub(crate) const BDEM_X: (u8, u8, u8) = (120, 170, 230);
pub(crate) const PEER_X: (u8, u8, u8) = (20, 40, 140);
pub(crate) const BDEM_Y: (u8, u8, u8) = (240, 160, 100);
pub(crate) const PEER_Y: (u8, u8, u8) = (150, 40, 10);

pub(crate) fn scalar_plot(
    file: String,
    title: String,
    y_label: &str,
    steps: &[Real],
    a: Vec<Real>,
    b: Vec<Real>,
    peer: &str,
) -> PlotData {
    two_code_plot(&file, title, "step", y_label, (steps, a), peer, (steps, b))
}

/// One quantity of two codes on one plot: bdem thick and light, the peer thin and dark,
/// each over its own x.
pub fn two_code_plot(
    file: &str,
    title: String,
    x_label: &str,
    y_label: &str,
    (xa, a): (&[Real], Vec<Real>),
    peer: &str,
    (xb, b): (&[Real], Vec<Real>),
) -> PlotData {
    PlotData {
        file: file.into(),
        title,
        x_label: x_label.into(),
        y_label: y_label.into(),
        curves: vec![
            Curve { label: "bdem".into(), x: xa.to_vec(), y: a, color: BDEM_X, width: 5 },
            Curve { label: peer.into(), x: xb.to_vec(), y: b, color: PEER_X, width: 2 },
        ],
    }
}

/// The force sum of one wall row in two codes (`va`, `vb`: [F_x, F_y] per frame at
/// `steps`): a check of the max-norm error against `tol` and a plot of F_y
/// (`<row>_force_y.png`).
#[allow(clippy::too_many_arguments)]
pub fn wall_row_check(
    out: &mut CaseComparison,
    name: &str,
    row: &str,
    steps: &[Real],
    va: &[Vec<Real>],
    vb: &[Vec<Real>],
    tol: Real,
    peer: &str,
) {
    norm_check(out, name, &format!("{row} row force"), steps, va, vb, tol);
    out.plots.push(two_code_plot(
        &format!("{row}_force_y.png"),
        format!("{name}: {row} row force, y"),
        "step",
        "F_y (N)",
        (steps, va.iter().map(|v| v[1]).collect()),
        peer,
        (steps, vb.iter().map(|v| v[1]).collect()),
    ));
}

/// A check of two codes' vector series by the max-norm error against `tol`, labelled
/// "`what` |.| (worst step ..)", with the two norms at the worst step.
pub fn norm_check(
    out: &mut CaseComparison,
    name: &str,
    what: &str,
    steps: &[Real],
    va: &[Vec<Real>],
    vb: &[Vec<Real>],
    tol: Real,
) {
    let (e, k) = max_norm_error(va, vb);
    let nrm = |v: &[Real]| v.iter().map(|x| x * x).sum::<Real>().sqrt();
    out.checks.push(Check::from_error(
        name,
        format!("{what} |.| (worst step {})", steps[k]),
        nrm(&va[k]),
        nrm(&vb[k]),
        e,
        tol,
    ));
}

/// Information lines (no tolerance): each component `comps[q]` of two vector series
/// against its own peak, labelled `"<what> <comp> vs its own peak (worst step ..)"`.
pub fn component_info(
    out: &mut CaseComparison,
    name: &str,
    what: &str,
    comps: &[&str],
    steps: &[Real],
    va: &[Vec<Real>],
    vb: &[Vec<Real>],
) {
    for (q, comp) in comps.iter().enumerate() {
        let ca: Vec<Vec<Real>> = va.iter().map(|v| vec![v[q]]).collect();
        let cb: Vec<Vec<Real>> = vb.iter().map(|v| vec![v[q]]).collect();
        let (e, k) = max_norm_error(&ca, &cb);
        out.checks.push(Check::info(
            name,
            format!("{what} {comp} vs its own peak (worst step {})", steps[k]),
            ca[k][0],
            cb[k][0],
            e,
        ));
    }
}

pub(crate) fn vector_plot(
    file: String,
    title: String,
    y_label: &str,
    steps: &[Real],
    a: &[Vec2],
    b: &[Vec2],
    peer: &str,
) -> PlotData {
    let c = |v: &[Vec2], x: bool| v.iter().map(|p| if x { p.x } else { p.y }).collect::<Vec<_>>();
    PlotData {
        file,
        title,
        x_label: "step".into(),
        y_label: y_label.into(),
        curves: vec![
            Curve { label: "bdem x".into(), x: steps.to_vec(), y: c(a, true), color: BDEM_X, width: 5 },
            Curve { label: format!("{peer} x"), x: steps.to_vec(), y: c(b, true), color: PEER_X, width: 2 },
            Curve { label: "bdem y".into(), x: steps.to_vec(), y: c(a, false), color: BDEM_Y, width: 5 },
            Curve { label: format!("{peer} y"), x: steps.to_vec(), y: c(b, false), color: PEER_Y, width: 2 },
        ],
    }
}

/// Max-norm error of a vector series relative to the peak of the peer's:
/// (error, index of the worst sample).
pub(crate) fn series_error(a: &[Vec2], b: &[Vec2]) -> (Real, usize) {
    let scale = b.iter().map(|v| v.norm()).fold(0.0, Real::max);
    let mut worst = (0.0, 0);
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        let e = relative_error(0.0, (*x - *y).norm(), scale);
        let e = if x.is_finite() && y.is_finite() { e } else { Real::INFINITY };
        if e > worst.0 {
            worst = (e, k);
        }
        if e.is_infinite() {
            break;
        }
    }
    worst
}

/// "worst step K", or "equal at all N steps" when the series agree exactly.
pub(crate) fn worst_at(e: Real, steps: &[Real], k: usize) -> String {
    if e == 0.0 {
        format!("equal at all {} output steps", steps.len())
    } else {
        format!("worst step {}", steps[k])
    }
}

/// [`series_error`] of scalar series.
pub(crate) fn scalar_series_error(a: &[Real], b: &[Real]) -> (Real, usize) {
    let wrap = |v: &[Real]| -> Vec<Vec2> { v.iter().map(|&x| Vec2::new(x, 0.0)).collect() };
    series_error(&wrap(a), &wrap(b))
}

pub(crate) fn scalar_series_check(case: &str, label: &str, steps: &[Real], a: &[Real], b: &[Real], tol: Real) -> Check {
    let (e, k) = scalar_series_error(a, b);
    Check::from_error(case, format!("{label} ({})", worst_at(e, steps, k)), a[k], b[k], e, tol)
}

pub(crate) fn vector_series_check(case: &str, label: &str, steps: &[Real], a: &[Vec2], b: &[Vec2], tol: Real) -> Check {
    let (e, k) = series_error(a, b);
    Check::from_error(case, format!("{label} |.| ({})", worst_at(e, steps, k)), a[k].norm(), b[k].norm(), e, tol)
}

/// The frames of bdem's trajectory `a` and the peer's `b` that can be compared: notes
/// why either run stopped, then returns how many leading frames they share, all at the
/// same steps. A case that is not expected to diverge must have `steps / output_every +
/// 1` frames in each code. `None` (with the failed check pushed onto `out`) when the frame
/// counts or steps disagree, or there are no frames.
pub fn common_frames(
    out: &mut CaseComparison,
    case: &Case,
    a: &Trajectory,
    b: &Trajectory,
    peer: &str,
) -> Option<usize> {
    let name = case.name.as_str();
    for s in [&a.stopped, &b.stopped].into_iter().flatten() {
        out.notes.push(s.clone());
    }
    let (fa, fb) = (&a.frames, &b.frames);
    let diverging = case.stability.as_ref().is_some_and(|s| s.expect == Expect::Diverges);
    let expected = (case.steps / case.output_every + 1) as usize;
    if !diverging && (fa.len() != expected || fb.len() != expected) {
        out.checks.push(Check::failed(
            name,
            format!("frames: bdem {} and {peer} {}, expected {expected}", fa.len(), fb.len()),
        ));
        return None;
    }
    let common = fa.len().min(fb.len());
    if common == 0 {
        out.checks.push(Check::failed(name, format!("frames: bdem {} and {peer} {}", fa.len(), fb.len())));
        return None;
    }
    if let Some(k) = (0..common).find(|&k| fa[k].step != fb[k].step) {
        out.checks
            .push(Check::failed(name, format!("frame {k}: bdem step {} but {peer} step {}", fa[k].step, fb[k].step)));
        return None;
    }
    Some(common)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The relative error: zero scale with equal values is 0, otherwise infinite; NaN
    /// never passes.
    #[test]
    fn relative_error_edge_cases() {
        assert_eq!(relative_error(1.0, 1.0, 0.0), 0.0);
        assert_eq!(relative_error(1.0, 2.0, 0.0), Real::INFINITY);
        assert_eq!(relative_error(1.5, 1.0, 2.0), 0.25);
        assert!(!Check::relative("c", "q".into(), Real::NAN, 1.0, 1.0, 1.0).pass);
        assert!(!Check::at_most("c", "q".into(), Real::NAN, 1.0, 2.0).pass);
    }

    /// The series error is relative to the peak of the peer's series, not pointwise.
    #[test]
    fn series_error_is_relative_to_the_peak() {
        let b = [Vec2::new(0.0, 0.0), Vec2::new(10.0, 0.0)];
        let a = [Vec2::new(1e-8, 0.0), Vec2::new(10.0, 0.0)];
        let (e, k) = series_error(&a, &b);
        assert_eq!(k, 0);
        assert!((e - 1e-9).abs() < 1e-24);
    }
}
