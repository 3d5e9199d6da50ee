//! The comparisons of a case of particles (`[[particle]]`: pairs and clusters): every
//! quantity of its `[[compare]]` list between bdem's run and the peer's frames, the
//! energy check of `[stability]`, and the rotation-rule difference on the orbit. The
//! generic helpers are [`crate::validate::compare`]; the samples have their own
//! ([`crate::validate::sample`], [`crate::validate::yade_sample`]).

use super::case::{Case, Expect, Quantity};
use super::compare::*;
use super::engine::{energy, max_angular_frequency, overlap, BdemRun, BreakEvent};
use super::stability::{push_energy_checks, EnergyCheck, EnergyTrace};
use super::trajectory::{Frame, Trajectory};
use crate::physics::law::BreakMode;
use crate::physics::math::{Real, Vec2};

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

/// The frames of a case of particles that both codes' checks read: the first `common`
/// of each (see [`compared_frames`]), their steps, the case and the peer's name.
struct Window<'a> {
    case: &'a Case,
    name: &'a str,
    a: &'a [Frame],
    b: &'a [Frame],
    steps: Vec<Real>,
    peer: &'a str,
}

/// The energy ratios E/E0 of bdem and of the peer, frame by frame.
type EnergyRatios = (Vec<Real>, Vec<Real>);

/// How many leading frames are compared: all that both codes share, but for a diverging
/// case only up to the first frame where either code's energy has grown by the
/// divergence ratio, and only before bdem's model leaves the peer's (a bond broke); with
/// the energy ratios E/E0 of both codes for a `[stability]` case. Notes why on `out`.
fn compared_frames(
    out: &mut CaseComparison,
    case: &Case,
    bdem: &BdemRun,
    peer_traj: &Trajectory,
    mut common: usize,
) -> (usize, Option<EnergyRatios>) {
    let (a_all, b_all) = (&bdem.trajectory.frames, &peer_traj.frames);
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
    (common, energies)
}

/// `force`, `velocity`, `displacement` and `exit_velocity`: per particle (every particle
/// for the force, the free ones otherwise), the vector series in the max norm relative to
/// the peer's peak (the exit velocity pointwise at the last step), with a plot each.
fn particle_vector_checks(out: &mut CaseComparison, w: &Window, quantity: Quantity, tol: Real) {
    let (case, name, a, b, steps, peer) = (w.case, w.name, w.a, w.b, &w.steps[..], w.peer);
    match quantity {
        Quantity::Force => {
            for p in 0..case.particles.len() {
                let (va, vb): (Vec<Vec2>, Vec<Vec2>) =
                    (a.iter().map(|f| f.force[p]).collect(), b.iter().map(|f| f.force[p]).collect());
                out.checks.push(vector_series_check(name, &format!("force p{p}"), steps, &va, &vb, tol));
                out.plots.push(vector_plot(
                    format!("force_p{p}.png"),
                    format!("{name}: force on particle {p}"),
                    "force (N)",
                    steps,
                    &va,
                    &vb,
                    peer,
                ));
            }
        }
        Quantity::Velocity | Quantity::Displacement => {
            let vel = quantity == Quantity::Velocity;
            for p in case.free_particles() {
                let pick = |fr: &[Frame]| -> Vec<Vec2> {
                    fr.iter().map(|f| if vel { f.vel[p] } else { f.pos[p] - fr[0].pos[p] }).collect()
                };
                let (va, vb) = (pick(a), pick(b));
                let (what, unit) =
                    if vel { ("velocity", "velocity (m/s)") } else { ("displacement", "displacement (m)") };
                out.checks.push(vector_series_check(name, &format!("{what} p{p}"), steps, &va, &vb, tol));
                out.plots.push(vector_plot(
                    format!("{what}_p{p}.png"),
                    format!("{name}: {what} of particle {p}"),
                    unit,
                    steps,
                    &va,
                    &vb,
                    peer,
                ));
            }
        }
        _ => {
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
    }
}

/// `overlap`, `normal_force`, `tangential_force` of the pair p0-p1: the series and its
/// plot (and f_n against the overlap for the normal force).
fn pair_series_checks(out: &mut CaseComparison, w: &Window, quantity: Quantity, tol: Real) {
    let (case, name, a, b, steps, peer) = (w.case, w.name, w.a, w.b, &w.steps[..], w.peer);
    let idx = match quantity {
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
    let (label, unit) = [("overlap", "overlap (m)"), ("normal force", "f_n (N)"), ("tangential force", "f_t (N)")][idx];
    out.checks.push(scalar_series_check(name, &format!("{label} p0-p1"), steps, &va, &vb, tol));
    if idx == 1 {
        let (da, db): (Vec<Real>, Vec<Real>) =
            (a.iter().map(|f| pair_forces(case, f).0).collect(), b.iter().map(|f| pair_forces(case, f).0).collect());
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
        steps,
        va,
        vb,
        peer,
    ));
}

/// `friction_ratio` of the pair: |f_t| / (mu f_n) as a series, and how many output steps
/// stick and slide in each code.
fn friction_checks(out: &mut CaseComparison, w: &Window, tol: Real) {
    let (case, name, a, b, steps, peer) = (w.case, w.name, w.a, w.b, &w.steps[..], w.peer);
    let (va, vb): (Vec<Real>, Vec<Real>) =
        (a.iter().map(|f| friction_ratio(case, f)).collect(), b.iter().map(|f| friction_ratio(case, f)).collect());
    out.checks.push(scalar_series_check(name, "|f_t|/(mu f_n) p0-p1", steps, &va, &vb, tol));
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
        steps,
        va,
        vb,
        peer,
    ));
}

/// `rotation_rule_difference`: bdem with the other rule (keep-norm) against the peer on
/// the orbit, the difference reported and the ratio of the last step's tangential forces
/// checked against the closed form N (1 - cos theta) / (1 - cos^N theta), with the plot.
fn rotation_rule_checks(out: &mut CaseComparison, w: &Window, other_rule: Option<&BdemRun>, common: usize, tol: Real) {
    let (case, name, a, b, steps, peer) = (w.case, w.name, w.a, w.b, &w.steps[..], w.peer);
    let Some(alt) = other_rule else {
        out.checks.push(Check::failed(name, "rotation_rule_difference: no run with the other rule".into()));
        return;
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
    let closed_m1: Vec<Real> =
        k_alt.iter().map(|f| if f.step > 0 { orbit_rule_ratio(f.step as Real, theta) - 1.0 } else { 0.0 }).collect();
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
            Curve { label: "bdem keep-norm".into(), x: xs.clone(), y: ratio_m1(&ft_alt), color: BDEM_Y, width: 3 },
            Curve { label: "bdem project".into(), x: xs, y: ratio_m1(&ft_main), color: BDEM_X, width: 3 },
        ],
    });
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
    let name = case.name.as_str();
    let mut out = CaseComparison::default();
    let Some(common) = common_frames(&mut out, case, &bdem.trajectory, peer_traj, peer) else {
        return out;
    };
    let (a_all, b_all) = (&bdem.trajectory.frames, &peer_traj.frames);
    let (common, energies) = compared_frames(&mut out, case, bdem, peer_traj, common);
    let a = &a_all[..common];
    let b = &b_all[..common];
    let steps: Vec<Real> = a.iter().map(|f| f.step as Real).collect();
    let w = Window { case, name, a, b, steps, peer };

    for c in &case.compares {
        let tol = c.tolerance;
        match c.quantity {
            Quantity::Force | Quantity::Velocity | Quantity::Displacement | Quantity::ExitVelocity => {
                particle_vector_checks(&mut out, &w, c.quantity, tol)
            }
            Quantity::Overlap | Quantity::NormalForce | Quantity::TangentialForce => {
                pair_series_checks(&mut out, &w, c.quantity, tol)
            }
            Quantity::FrictionRatio => friction_checks(&mut out, &w, tol),
            Quantity::Energy => {
                if let Some((ra, rb)) = &energies {
                    out.checks.push(scalar_series_check(name, "E/E0", &w.steps, &ra[..common], &rb[..common], tol));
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
            | Quantity::BrokenBonds
            | Quantity::FirstBreaks => {
                // Refused at load for particle cases.
                out.checks.push(Check::failed(name, format!("`{}` is for sample cases", c.quantity.name())));
            }
            Quantity::RotationRuleDifference => rotation_rule_checks(&mut out, &w, other_rule, common, tol),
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

/// Sum of theta_k^2 / 2, theta_k the turn of the pair's normal in step k, over the steps
/// where the tangential spring is elastic in bdem (the bond intact, or a contact with
/// 0 < |f_t| < mu f_n): the bound on the relative excess of YADE's first-order rotated
/// shear force over bdem's keep-norm one (each step multiplies it by
/// sqrt(1 + sin^2 theta) <= 1 + theta^2/2; a sliding step rescales both to mu f_n).
/// From bdem's frames, so `None` unless a two-particle case with `output_every = 1`.
pub fn rotation_bound(case: &Case, bdem: &BdemRun, breaks: &[BreakEvent]) -> Option<Real> {
    if case.particles.len() != 2 || case.output_every != 1 {
        return None;
    }
    let broke_at = breaks.first().map_or(u64::MAX, |b| b.step);
    let f = &bdem.trajectory.frames;
    let mut sum = 0.0;
    for w in f.windows(2) {
        let (a, b) = (w[0].pos[0] - w[0].pos[1], w[1].pos[0] - w[1].pos[1]);
        let (_, fn_, ft) = pair_forces(case, &w[1]);
        let bonded = case.law.bonded && w[1].step < broke_at;
        let sticking = fn_ > 0.0 && ft != 0.0 && ft.abs() < case.law.mu * fn_ * (1.0 - 1e-6);
        if bonded || sticking {
            let theta = a.cross(b).atan2(a.dot(b));
            sum += 0.5 * theta * theta;
        }
    }
    Some(sum)
}

/// The break checks of a case: for every bond broken in either code, the break step
/// (error = |difference| in steps) and the mode (error 0 when the same).
pub fn break_checks(case: &Case, tol: Real, bdem: &[BreakEvent], yade: &[BreakEvent]) -> Vec<Check> {
    let mut pairs: Vec<(usize, usize)> = bdem.iter().chain(yade).map(|b| (b.i, b.j)).collect();
    pairs.sort();
    pairs.dedup();
    let mut out = Vec::new();
    if pairs.is_empty() {
        out.push(Check::info(&case.name, "bond breaks (none in either code)".into(), 0.0, 0.0, 0.0));
    }
    let mode = |m: BreakMode| if m == BreakMode::Tension { 1.0 } else { 2.0 };
    for (i, j) in pairs {
        let a = bdem.iter().find(|b| (b.i, b.j) == (i, j));
        let b = yade.iter().find(|b| (b.i, b.j) == (i, j));
        let (sa, sb) = (a.map_or(Real::NAN, |e| e.step as Real), b.map_or(Real::NAN, |e| e.step as Real));
        out.push(Check::relative(&case.name, format!("break step p{i}-p{j} (error in steps)"), sa, sb, 1.0, tol));
        let (ma, mb) = (a.map_or(Real::NAN, |e| mode(e.mode)), b.map_or(Real::NAN, |e| mode(e.mode)));
        out.push(Check::relative(&case.name, format!("break mode p{i}-p{j} (1 tension, 2 shear)"), ma, mb, 1.0, 0.0));
    }
    out
}

/// Compares bdem with YADE on a case: the shared comparison ([`compare_case`]), the
/// break checks and, for a pair with k_t > 0, the rotation bound against the force
/// tolerances.
pub fn compare_yade_case(
    case: &Case,
    bdem: &BdemRun,
    bdem_breaks: &[BreakEvent],
    peer_traj: &Trajectory,
    peer_breaks: &[BreakEvent],
    peer: &str,
) -> CaseComparison {
    let mut out = compare_case(case, bdem, peer_traj, peer, None);
    for c in &case.compares {
        if c.quantity == Quantity::BreakStep {
            out.checks.extend(break_checks(case, c.tolerance, bdem_breaks, peer_breaks));
        }
    }
    if case.law.k_t_n_per_m > 0.0 {
        if let Some(b) = rotation_bound(case, bdem, bdem_breaks) {
            let tol = case
                .compares
                .iter()
                .filter(|c| matches!(c.quantity, Quantity::Force | Quantity::TangentialForce))
                .map(|c| c.tolerance)
                .fold(Real::INFINITY, Real::min);
            if tol.is_finite() {
                out.checks.push(Check::at_most(
                    &case.name,
                    format!("{peer} rotation bound sum theta^2/2 = {b:.2e}, over force tol {tol:.0e}"),
                    b / tol,
                    b / tol,
                    1.0,
                ));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The orbit ratio tends to 1 for a small turn and is N(1-cos)/(1-cos^N).
    #[test]
    fn orbit_ratio_closed_form() {
        let (n, t): (Real, Real) = (150.0, 0.01);
        let direct = n * (1.0 - t.cos()) / (1.0 - t.cos().powi(150));
        assert!((orbit_rule_ratio(n, t) / direct - 1.0).abs() < 1e-9);
        assert!((orbit_rule_ratio(10.0, 1e-6) - 1.0).abs() < 1e-9);
    }
}
