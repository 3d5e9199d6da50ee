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

use super::case::{Case, Expect, Quantity};
use super::engine::{energy, max_angular_frequency, overlap, BdemRun};
use super::stability::{push_energy_checks, EnergyCheck, EnergyTrace};
use super::trajectory::{Frame, Trajectory};
use crate::math::{Real, Vec2};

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

const BDEM_X: (u8, u8, u8) = (120, 170, 230);
const PEER_X: (u8, u8, u8) = (20, 40, 140);
const BDEM_Y: (u8, u8, u8) = (240, 160, 100);
const PEER_Y: (u8, u8, u8) = (150, 40, 10);

fn scalar_plot(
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

fn vector_plot(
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
fn series_error(a: &[Vec2], b: &[Vec2]) -> (Real, usize) {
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
fn worst_at(e: Real, steps: &[Real], k: usize) -> String {
    if e == 0.0 {
        format!("equal at all {} output steps", steps.len())
    } else {
        format!("worst step {}", steps[k])
    }
}

/// [`series_error`] of scalar series.
fn scalar_series_error(a: &[Real], b: &[Real]) -> (Real, usize) {
    let wrap = |v: &[Real]| -> Vec<Vec2> { v.iter().map(|&x| Vec2::new(x, 0.0)).collect() };
    series_error(&wrap(a), &wrap(b))
}

fn scalar_series_check(case: &str, label: &str, steps: &[Real], a: &[Real], b: &[Real], tol: Real) -> Check {
    let (e, k) = scalar_series_error(a, b);
    Check::from_error(case, format!("{label} ({})", worst_at(e, steps, k)), a[k], b[k], e, tol)
}

fn vector_series_check(case: &str, label: &str, steps: &[Real], a: &[Vec2], b: &[Vec2], tol: Real) -> Check {
    let (e, k) = series_error(a, b);
    Check::from_error(case, format!("{label} |.| ({})", worst_at(e, steps, k)), a[k].norm(), b[k].norm(), e, tol)
}

/// Pair quantities of particle 0 against particle 1 in a frame: (overlap, f_n, f_t) with
/// n = (r_0 - r_1)/|r_0 - r_1|, f_n = f_0 . n (> 0 repulsive), f_t = f_0 . t, t = n turned
/// by +90 degrees.
pub fn pair_forces(case: &Case, f: &Frame) -> (Real, Real, Real) {
    let d = f.pos[0] - f.pos[1];
    let n = d / d.norm();
    (overlap(case, f, 0, 1), f.force[0].dot(n), f.force[0].dot(n.perp()))
}

/// |f_t| / (mu f_n) of the pair in contact (f_n > 0), else 0.
fn friction_ratio(case: &Case, f: &Frame) -> Real {
    let (_, fn_, ft) = pair_forces(case, f);
    if fn_ > 0.0 {
        ft.abs() / (case.law.mu * fn_)
    } else {
        0.0
    }
}

/// Closed form of the orbit: |xi_keep-norm| / |xi_project| after N sticking steps of a
/// turn theta each, N (1 - cos theta) / (1 - cos^N theta) (see `tests/analytic.rs`),
/// written without cancellation.
pub fn orbit_rule_ratio(n: Real, theta: Real) -> Real {
    let one_minus_cos = 2.0 * (0.5 * theta).sin().powi(2);
    let one_minus_cos_n = -(n * (-one_minus_cos).ln_1p()).exp_m1();
    n * one_minus_cos / one_minus_cos_n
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

/// Compares bdem's run of a case with the peer's trajectory (`peer` names the peer in
/// labels), and, for `rotation_rule_difference`, bdem's run with the other rotation rule.
pub fn compare_case(
    case: &Case,
    bdem: &BdemRun,
    peer_traj: &Trajectory,
    peer: &str,
    other_rule: Option<&BdemRun>,
) -> CaseComparison {
    if case.sample.is_some() {
        return super::sample::compare_sample(case, bdem, peer_traj, peer);
    }
    let name = case.name.as_str();
    let mut out = CaseComparison::default();
    let Some(mut common) = common_frames(&mut out, case, &bdem.trajectory, peer_traj, peer) else {
        return out;
    };
    let (a_all, b_all) = (&bdem.trajectory.frames, &peer_traj.frames);
    // Diverging cases: compare the trajectories only up to the first frame where either
    // code's energy has grown by the divergence ratio.
    let mut energies = None;
    if let Some(st) = &case.stability {
        let ea: Vec<Real> = a_all[..common].iter().map(|f| energy(case, &bdem.bonds, f)).collect();
        let eb: Vec<Real> = b_all[..common].iter().map(|f| energy(case, &bdem.bonds, f)).collect();
        let ra: Vec<Real> = ea.iter().map(|e| e / ea[0]).collect();
        let rb: Vec<Real> = eb.iter().map(|e| e / eb[0]).collect();
        if st.expect == Expect::Diverges {
            // NaN (an energy that overflowed) counts as diverged.
            if let Some(k) = (0..common).find(|&k| !(ra[k] < st.diverge_ratio && rb[k] < st.diverge_ratio)) {
                common = k + 1;
                out.notes.push(format!(
                    "trajectories compared up to step {} (first output step with E/E0 >= {:.0e} in either code)",
                    a_all[k].step, st.diverge_ratio
                ));
            }
        }
        energies = Some((ra, rb));
    }
    if let Some(step) = bdem.models_part_at {
        if let Some(k) = a_all[..common].iter().position(|f| f.step >= step) {
            common = k.max(1);
            out.notes.push(format!(
                "bdem's model leaves LIGGGHTS' at step {step} (a bond broke or unbonded particles touched): \
                 trajectories compared before it"
            ));
        }
    }
    let a = &a_all[..common];
    let b = &b_all[..common];
    let steps: Vec<Real> = a.iter().map(|f| f.step as Real).collect();

    for c in &case.compares {
        let tol = c.tolerance;
        match c.quantity {
            Quantity::Force => {
                for p in 0..case.particles.len() {
                    let (va, vb): (Vec<Vec2>, Vec<Vec2>) =
                        (a.iter().map(|f| f.force[p]).collect(), b.iter().map(|f| f.force[p]).collect());
                    out.checks.push(vector_series_check(name, &format!("force p{p}"), &steps, &va, &vb, tol));
                    out.plots.push(vector_plot(
                        format!("force_p{p}.png"),
                        format!("{name}: force on particle {p}"),
                        "force (N)",
                        &steps,
                        &va,
                        &vb,
                        peer,
                    ));
                }
            }
            Quantity::Velocity | Quantity::Displacement => {
                let vel = c.quantity == Quantity::Velocity;
                for p in case.free_particles() {
                    let pick = |fr: &[Frame]| -> Vec<Vec2> {
                        fr.iter().map(|f| if vel { f.vel[p] } else { f.pos[p] - fr[0].pos[p] }).collect()
                    };
                    let (va, vb) = (pick(a), pick(b));
                    let (what, unit) =
                        if vel { ("velocity", "velocity (m/s)") } else { ("displacement", "displacement (m)") };
                    out.checks.push(vector_series_check(name, &format!("{what} p{p}"), &steps, &va, &vb, tol));
                    out.plots.push(vector_plot(
                        format!("{what}_p{p}.png"),
                        format!("{name}: {what} of particle {p}"),
                        unit,
                        &steps,
                        &va,
                        &vb,
                        peer,
                    ));
                }
            }
            Quantity::ExitVelocity => {
                let (fa, fb) = (&a[a.len() - 1], &b[b.len() - 1]);
                for p in case.free_particles() {
                    let (va, vb) = (fa.vel[p], fb.vel[p]);
                    let e = relative_error(0.0, (va - vb).norm(), vb.norm());
                    out.checks.push(Check::from_error(
                        name,
                        format!("exit velocity p{p} |.| (step {})", fa.step),
                        va.norm(),
                        vb.norm(),
                        e,
                        tol,
                    ));
                }
            }
            Quantity::Overlap | Quantity::NormalForce | Quantity::TangentialForce => {
                let idx = match c.quantity {
                    Quantity::Overlap => 0,
                    Quantity::NormalForce => 1,
                    _ => 2,
                };
                let pick = |fr: &[Frame]| -> Vec<Real> {
                    fr.iter()
                        .map(|f| {
                            let t = pair_forces(case, f);
                            [t.0, t.1, t.2][idx]
                        })
                        .collect()
                };
                let (va, vb) = (pick(a), pick(b));
                let (label, unit) =
                    [("overlap", "overlap (m)"), ("normal force", "f_n (N)"), ("tangential force", "f_t (N)")][idx];
                out.checks.push(scalar_series_check(name, &format!("{label} p0-p1"), &steps, &va, &vb, tol));
                if idx == 1 {
                    let (da, db): (Vec<Real>, Vec<Real>) = (
                        a.iter().map(|f| pair_forces(case, f).0).collect(),
                        b.iter().map(|f| pair_forces(case, f).0).collect(),
                    );
                    out.plots.push(PlotData {
                        file: "normal_force_vs_overlap.png".into(),
                        title: format!("{name}: normal force against overlap"),
                        x_label: "overlap delta (m)".into(),
                        y_label: "f_n (N)".into(),
                        curves: vec![
                            Curve { label: "bdem".into(), x: da, y: va.clone(), color: BDEM_X, width: 5 },
                            Curve { label: peer.into(), x: db, y: vb.clone(), color: PEER_X, width: 2 },
                        ],
                    });
                }
                out.plots.push(scalar_plot(
                    format!("{}.png", label.replace(' ', "_")),
                    format!("{name}: {label} of the pair"),
                    unit,
                    &steps,
                    va,
                    vb,
                    peer,
                ));
            }
            Quantity::FrictionRatio => {
                let (va, vb): (Vec<Real>, Vec<Real>) = (
                    a.iter().map(|f| friction_ratio(case, f)).collect(),
                    b.iter().map(|f| friction_ratio(case, f)).collect(),
                );
                out.checks.push(scalar_series_check(name, "|f_t|/(mu f_n) p0-p1", &steps, &va, &vb, tol));
                let sliding = |v: &[Real]| v.iter().filter(|&&r| r >= 1.0 - 1e-9).count();
                let sticking = |v: &[Real]| v.iter().filter(|&&r| r > 0.0 && r < 1.0 - 1e-9).count();
                out.checks.push(Check::info(
                    name,
                    "output steps sticking (0 < ratio < 1)".into(),
                    sticking(&va) as Real,
                    sticking(&vb) as Real,
                    0.0,
                ));
                out.checks.push(Check::info(
                    name,
                    "output steps sliding (ratio = 1)".into(),
                    sliding(&va) as Real,
                    sliding(&vb) as Real,
                    0.0,
                ));
                out.plots.push(scalar_plot(
                    "friction_ratio.png".into(),
                    format!("{name}: |f_t| / (mu f_n)"),
                    "|f_t| / (mu f_n)",
                    &steps,
                    va,
                    vb,
                    peer,
                ));
            }
            Quantity::Energy => {
                if let Some((ra, rb)) = &energies {
                    out.checks.push(scalar_series_check(name, "E/E0", &steps, &ra[..common], &rb[..common], tol));
                }
            }
            // Checked by the YADE module from both codes' break records (`yade::break_checks`).
            Quantity::BreakStep => {}
            Quantity::WallForces
            | Quantity::Virial
            | Quantity::StressStrain
            | Quantity::PeakStress
            | Quantity::PlateauStress
            | Quantity::YoungsModulus
            | Quantity::BrokenBonds => {
                // Refused at load for particle cases.
                out.checks.push(Check::failed(name, format!("`{}` is for sample cases", c.quantity.name())));
            }
            Quantity::RotationRuleDifference => {
                let Some(alt) = other_rule else {
                    out.checks.push(Check::failed(name, "rotation_rule_difference: no run with the other rule".into()));
                    continue;
                };
                let k_alt = &alt.trajectory.frames[..common.min(alt.trajectory.frames.len())];
                let ft_alt: Vec<Real> = k_alt.iter().map(|f| pair_forces(case, f).2).collect();
                let ft_peer: Vec<Real> = b[..k_alt.len()].iter().map(|f| pair_forces(case, f).2).collect();
                let (worst, at) = scalar_series_error(&ft_alt, &ft_peer);
                out.checks.push(Check::info(
                    name,
                    format!("f_t keep-norm vs {peer}, max over steps (step {})", steps[at]),
                    ft_alt[at],
                    ft_peer[at],
                    worst,
                ));
                let last = k_alt.len() - 1;
                let theta = case.particles[1].orbit.as_ref().map(|o| o.rad_per_step).unwrap_or(0.0);
                let n_steps = k_alt[last].step as Real;
                let ratio = ft_alt[last] / ft_peer[last];
                let closed = orbit_rule_ratio(n_steps, theta);
                out.checks.push(Check::relative(
                    name,
                    format!("f_t keep-norm / {peer} at step {} vs N(1-cos)/(1-cos^N)", k_alt[last].step),
                    ratio,
                    closed,
                    closed,
                    tol,
                ));
                // The difference is 0.4 % at most: plot the ratios to the peer minus 1.
                let ft_main: Vec<Real> = a[..k_alt.len()].iter().map(|f| pair_forces(case, f).2).collect();
                let ratio_m1 = |v: &[Real]| -> Vec<Real> {
                    v.iter().zip(&ft_peer).map(|(x, y)| if *y != 0.0 { x / y - 1.0 } else { 0.0 }).collect()
                };
                let closed_m1: Vec<Real> = k_alt
                    .iter()
                    .map(|f| if f.step > 0 { orbit_rule_ratio(f.step as Real, theta) - 1.0 } else { 0.0 })
                    .collect();
                let xs = steps[..k_alt.len()].to_vec();
                out.plots.push(PlotData {
                    file: "tangential_force_rules.png".into(),
                    title: format!("{name}: f_t of bdem / f_t of {peer} - 1, both rotation rules"),
                    x_label: "step".into(),
                    y_label: format!("f_t bdem / f_t {peer} - 1"),
                    curves: vec![
                        Curve {
                            label: "closed form N(1-cos)/(1-cos^N) - 1".into(),
                            x: xs.clone(),
                            y: closed_m1,
                            color: (200, 200, 200),
                            width: 8,
                        },
                        Curve {
                            label: "bdem keep-norm".into(),
                            x: xs.clone(),
                            y: ratio_m1(&ft_alt),
                            color: BDEM_Y,
                            width: 3,
                        },
                        Curve { label: "bdem project".into(), x: xs, y: ratio_m1(&ft_main), color: BDEM_X, width: 3 },
                    ],
                });
            }
        }
    }

    if let (Some(st), Some((ra, rb))) = (&case.stability, &energies) {
        let net = EnergyCheck::of_case(case, max_angular_frequency(case, &bdem.bonds), "bonded network", "E/E0");
        // Both ratios run over the same `common` frames.
        let steps: Vec<Real> = a_all[..ra.len()].iter().map(|f| f.step as Real).collect();
        let (ta, tb) = (EnergyTrace::of(&steps, ra, &bdem.trajectory), EnergyTrace::of(&steps, rb, peer_traj));
        push_energy_checks(&mut out, name, st, &net, ta, peer, tb);
    }
    out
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

    /// The orbit ratio tends to 1 for a small turn and is N(1-cos)/(1-cos^N).
    #[test]
    fn orbit_ratio_closed_form() {
        let (n, t): (Real, Real) = (150.0, 0.01);
        let direct = n * (1.0 - t.cos()) / (1.0 - t.cos().powi(150));
        assert!((orbit_rule_ratio(n, t) / direct - 1.0).abs() < 1e-9);
        assert!((orbit_rule_ratio(10.0, 1e-6) - 1.0).abs() < 1e-9);
    }
}
