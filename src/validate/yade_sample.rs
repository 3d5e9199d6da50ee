//! Bonded samples in YADE: a sample prepared by bdem's own protocol (deposition, settling,
//! bonding, relaxation, seating, top row placed and moving), exported with its positions,
//! radii, walls and bond list into a YADE script written by our code
//! ([`crate::validate::peer::yade::bonded_script`]), and run in both codes from the same
//! state. This module is bdem's run of the case ([`run_bdem_bonded`]) and its comparison
//! ([`compare_bonded`]); the script and its parser are YADE's side.
//!
//! The state ([`BondedState`], built by [`setup::bonded_state`]) is taken from bdem's
//! [`crate::protocol::LoadingPhase::start`] system; both
//! codes then start from it (bdem: a fresh
//! [`System`] with the bond list and the tangential springs xi set,
//! [`BondedState::to_system`]; YADE: the bonding evaluation of `yade.rs` with the bond list,
//! then every interaction's `shearForce` set to bdem's tangential force of step 0) and with
//! the sample at rest, the top row moving down at the wall speed. (Starting with every
//! spring at 0 instead releases the shear forces that hold the relaxed sample: net forces
//! of ~2e-2 N per particle at step 0, a shock of up to 10 m/s.)
//!
//! How YADE computes the sample (on top of the two-particle recipe of [`crate::validate::peer::yade`]):
//!
//! * walls are `fixed` spheres (`'xyzXYZ'`, the top row with `state.vel`), sample spheres
//!   `'zXYZ'`; `groupMask` 3 for walls and 1 for the sample with the collider's
//!   `avoidSelfInteractionMask = 2`, so that wall-wall pairs never interact (bdem lists
//!   none);
//! * the bonding evaluation detects every pair closer than the largest bond gap
//!   (detection factor 1 + 1.01 g_max / (2 R_min)); the pairs of bdem's list get the
//!   adhesions k_n d_crit and k_t d_crit, every other detected pair is made unbonded and,
//!   if it has a gap, its (tensile) bonding-step force is zeroed: it is erased at the next
//!   step, and bdem has no force on an unbonded gap;
//! * damping: `LinearDragEngine` (F = -6 pi nu R v), bdem's `radius-proportional` model
//!   with c_per_radius = 6 pi nu; gravity by `NewtonIntegrator(gravity=...)`;
//! * per output step the script writes the contact force sums of the four wall rows
//!   (`O.forces.f` of the wall bodies: walls get no drag and gravity is not a force in
//!   YADE), `utils.getStress(1.0)` (sum over real interactions of
//!   (F_n + F_s) (x) (x_1 - x_2), F on body 2, the negative of bdem's
//!   [`crate::physics::measure::stress::pair_virial`]: the parser negates it), the kinetic energy and the centre of
//!   mass height of the sample at the full step (velocities (v_{n-1/2} + v_{n+1/2}) / 2),
//!   and the number of intact bonds (real interactions with `cohesionBroken == False`).
//!
//! The same generator writes the benchmark script of `scripts/bench-vs-peers.sh`
//! ([`crate::validate::peer::yade::Mode::Bench`]): the prepared paper sample, timed over a number of steps.

use super::case::{BondedSampleDef, Case, Expect, Quantity, FIRST_BREAKS_COMPARED};
use super::compare::{
    common_frames, component_info, norm_check, relative_error, two_code_plot, wall_row_check, CaseComparison, Check,
};
use super::engine::BdemRun;
use super::error::ValidateError;
use super::network::{self, for_each_near_pair, Spring};
use super::result::CaseResult;
use super::setup::{self, BondedState};
use super::stability::{push_energy_checks, EnergyCheck, EnergyTrace};
use super::trajectory::{Frame, Trajectory};
use crate::io_error::IoError;
use crate::output::csv::{sci_seq, write_table};
use crate::physics::law::{ContactParams, RotationRule};
use crate::physics::math::Real;
use crate::physics::measure::curve_properties;
use crate::physics::measure::stress;
use crate::physics::neighbor::grid::GridError;
use crate::physics::particles::Group;
use crate::physics::system::System;
use serde::Serialize;
use std::path::Path;

/// Names of the per-step outputs of a bonded-sample case, in [`Frame::series`] order.
/// The virial is bdem's [`crate::physics::measure::stress::pair_virial`] (YADE: minus `getStress(1.0)`).
pub const SERIES: [&str; 16] = [
    "top_fx",
    "top_fy",
    "bottom_fx",
    "bottom_fy",
    "left_fx",
    "left_fy",
    "right_fx",
    "right_fy",
    "w_xx",
    "w_xy",
    "w_yx",
    "w_yy",
    "ke",
    "y_cm",
    "bonds_intact",
    "step_seconds",
];
const W0: usize = 8;
const KE: usize = 12;
const YCM: usize = 13;
const INTACT: usize = 14;
/// The wall rows in [`SERIES`] order, with the group code of the script.
const ROWS: [(Group, &str, u8); 4] =
    [(Group::Top, "top", 2), (Group::Bottom, "bottom", 1), (Group::Left, "left", 3), (Group::Right, "right", 4)];

pub(crate) fn group_code(g: Group) -> u8 {
    ROWS.iter().find(|r| r.0 == g).map_or(0, |r| r.2)
}

/// The prepared state of a bonded-sample case (built by [`setup::prepare`] when the case
/// was loaded, then taken from its cache).
pub(crate) fn state_of(case: &Case) -> std::sync::Arc<BondedState> {
    setup::bonded_state(case).expect("a bonded-sample case prepared by setup::prepare")
}

/// The laws of a bonded-sample case: k_r = k_a = k_n, k_t, mu, the case's d_crit (the
/// break threshold), keep-norm; walls the same, unbonded.
pub fn case_laws(case: &Case) -> (ContactParams, ContactParams) {
    let m = case.contact_params(RotationRule::KeepNorm);
    (m, ContactParams { d_crit: 0.0, ..m })
}

/// Elastic energy at step 0 (J): 1/2 k_n delta^2 + 1/2 k_t |xi|^2 over the bonds and the
/// overlapping unbonded pairs.
pub fn initial_elastic_energy(s: &System) -> Real {
    let p = &s.particles;
    let mut e = 0.0;
    for pr in &s.neighbors.pairs {
        let (i, j) = (pr.i as usize, pr.j as usize);
        let d = p.radius[i] + p.radius[j] - (p.pos[i] - p.pos[j]).norm();
        let k = if pr.class == 0 { s.params.material.k_r } else { s.params.wall.k_r };
        let kt = if pr.class == 0 { s.params.material.k_t } else { s.params.wall.k_t };
        if pr.state.bonded == 1 || d > 0.0 {
            e += 0.5 * k * d * d + 0.5 * kt * pr.state.xi.norm2();
        }
    }
    e
}

fn series(s: &System) -> Vec<Real> {
    let mut out = Vec::with_capacity(SERIES.len());
    for (g, _, _) in ROWS {
        let f = stress::group_force(s, g);
        out.extend([f.x, f.y]);
    }
    let w = stress::pair_virial(s);
    out.extend([w.xx, w.xy, w.yx, w.yy]);
    let p = &s.particles;
    let (mut ke, mut my, mut m) = (0.0, 0.0, 0.0);
    for i in 0..p.len() {
        if p.group[i] == Group::Material {
            ke += 0.5 * p.mass[i] * p.vel[i].norm2();
            my += p.mass[i] * p.pos[i].y;
            m += p.mass[i];
        }
    }
    out.extend([ke, my / m, s.bonds.intact() as Real, 0.0]);
    out
}

/// E_k / (E_k0 + U_0 + W_top + W_g) of each frame (see [`energy_ratio`]), computed on the
/// fly by both codes to stop a diverging run.
struct EnergyInput {
    e0: Real,
    mass: Real,
    w_top: Real,
    last_fy: Option<Real>,
    y0: Option<Real>,
}

impl EnergyInput {
    fn ratio(&mut self, fr: &[Real], steps: Real, tau: Real, v: Real, g: Real) -> Real {
        if let Some(f) = self.last_fy {
            self.w_top += steps * tau * v * 0.5 * (f + fr[1]);
        }
        self.last_fy = Some(fr[1]);
        let y0 = *self.y0.get_or_insert(fr[YCM]);
        let input = self.e0 + self.w_top + self.mass * g * (y0 - fr[YCM]);
        if input > 0.0 {
            fr[KE] / input
        } else if fr[KE] == 0.0 {
            0.0
        } else {
            Real::INFINITY
        }
    }
}

/// The energy put in and its ratio: E_k / (E_k0 + U_0 + W_top + W_g) per frame, W_top the
/// work of the top row (trapezoid over the frames, which must be every step), W_g the
/// work of gravity, U_0 the elastic energy at step 0 (from bdem: both codes start from
/// the same state).
pub fn energy_ratio(case: &Case, e0: Real, frames: &[Frame]) -> Vec<Real> {
    let st = state_of(case);
    let mass: Real = (0..st.len()).filter(|&k| st.group[k] == Group::Material).map(|k| st.mass[k]).sum();
    let mut acc = EnergyInput { e0, mass, w_top: 0.0, last_fy: None, y0: None };
    let mut prev = 0;
    frames
        .iter()
        .map(|f| {
            let r =
                acc.ratio(&f.series, (f.step - prev) as Real, case.dt(), st.wall_speed, def_of(case).gravity_m_per_s2);
            prev = f.step;
            r
        })
        .collect()
}

fn def_of(case: &Case) -> &BondedSampleDef {
    case.bonded_sample.as_ref().expect("a bonded-sample case")
}

/// The energy ratio above which a diverging case stops (both codes): 10 x its
/// `diverge_ratio` (the check needs `diverge_ratio`), `None` for other cases.
pub(crate) fn stop_ratio(case: &Case) -> Option<Real> {
    case.stability.as_ref().filter(|s| s.expect == Expect::Diverges).map(|s| 10.0 * s.diverge_ratio)
}

/// Runs a bonded-sample case in bdem: the series every `output_every` steps. A diverging
/// case stops once its energy ratio passes the stop ratio (or the engine refuses to go
/// on). Returns the run and U_0.
pub fn run_bdem_bonded(case: &Case) -> Result<(BdemRun, Real), ValidateError> {
    let st = state_of(case);
    let (m, w) = case_laws(case);
    let mut s = st
        .to_system(m, w, case.dt())
        .map_err(|e| ValidateError::Engine { case: case.name.clone(), message: e.to_string() })?;
    let e0 = initial_elastic_energy(&s);
    let bonds = st.bonds.clone();
    let mut traj = Trajectory {
        frames: vec![Frame { step: 0, pos: vec![], vel: vec![], force: vec![], series: series(&s) }],
        stopped: None,
    };
    let mass: Real = (0..st.len()).filter(|&k| st.group[k] == Group::Material).map(|k| st.mass[k]).sum();
    let mut acc = EnergyInput { e0, mass, w_top: 0.0, last_fy: None, y0: None };
    let (tau, v, g) = (case.dt(), st.wall_speed, def_of(case).gravity_m_per_s2);
    acc.ratio(&traj.frames[0].series, 0.0, tau, v, g);
    let stop = stop_ratio(case);
    for k in 1..=case.steps {
        if let Err(e) = s.step() {
            traj.stopped = Some(format!("bdem stopped at step {k}: {e}"));
            break;
        }
        if k % case.output_every == 0 {
            let fr = series(&s);
            let r = acc.ratio(&fr, case.output_every as Real, tau, v, g);
            traj.frames.push(Frame { step: k, pos: vec![], vel: vec![], force: vec![], series: fr });
            if let Some(limit) = stop {
                if r.is_nan() || r >= limit {
                    traj.stopped =
                        Some(format!("bdem stopped at step {k}: E_k / energy put in = {r:.3e} >= {limit:.1e}"));
                    break;
                }
            }
        }
    }
    Ok((BdemRun { trajectory: traj, bonds, rule: RotationRule::KeepNorm, models_part_at: None }, e0))
}

// Two curves and their labels: one argument per plot field reads best at the call sites.
/// Largest angular frequency omega_max (rad/s) of the bonded network at the initial
/// positions: every bond and every overlapping pair is a spring k_n n n^T + k_t t t^T
/// (a sticking contact's tangential spring included), walls fixed, sample masses; by
/// power iteration on M^-1/2 K M^-1/2. Velocity Verlet is stable for omega_max tau < 2.
///
/// # Errors
/// The network's grid cannot be built (a non-finite or absurdly spread position).
pub fn max_angular_frequency(case: &Case) -> Result<Real, GridError> {
    let st = state_of(case);
    let free: Vec<bool> = st.group.iter().map(|g| *g == Group::Material).collect();
    let (kn, kt) = (case.law.k_n_n_per_m, case.law.k_t_n_per_m);
    let bonded: std::collections::HashSet<(usize, usize)> = st.bonds.iter().copied().collect();
    let r_max = st.radius.iter().copied().fold(0.0, Real::max);
    let mut springs: Vec<Spring> = Vec::new();
    for_each_near_pair(&st.pos, r_max, &free, |i, j| {
        let d = st.pos[i] - st.pos[j];
        let delta = st.radius[i] + st.radius[j] - d.norm();
        if bonded.contains(&(i, j)) || delta > 0.0 {
            let u = d / d.norm();
            // k_n u u^T + k_t t t^T with t = u turned by 90 degrees.
            let b = [kn * u.x * u.x + kt * u.y * u.y, (kn - kt) * u.x * u.y, kn * u.y * u.y + kt * u.x * u.x];
            springs.push((i, j, b));
        }
    })?;
    Ok(network::max_angular_frequency(&free, &st.mass, &springs, 1.0, 5000, 1e-12))
}

/// Compares bdem's run of a bonded-sample case with YADE's (`e0`: U_0 at step 0).
pub fn compare_bonded(case: &Case, bdem: &Trajectory, peer_traj: &Trajectory, e0: Real, peer: &str) -> CaseComparison {
    let name = case.name.as_str();
    let st = state_of(case);
    let mut out = CaseComparison::default();
    let Some(common) = common_frames(&mut out, case, bdem, peer_traj, peer) else {
        return out;
    };
    let (fa, fb) = (&bdem.frames, &peer_traj.frames);
    let (a, b) = (&fa[..common], &fb[..common]);
    let steps: Vec<Real> = a.iter().map(|f| f.step as Real).collect();
    let sel = |fr: &[Frame], r: std::ops::Range<usize>| -> Vec<Vec<Real>> {
        fr.iter().map(|f| f.series[r.clone()].to_vec()).collect()
    };
    let wt = st.width * st.thickness;
    let eps_of =
        |fr: &[Frame]| -> Vec<Real> { fr.iter().map(|f| st.wall_speed * case.dt() * f.step as Real / st.h0).collect() };
    let sigma = |fr: &[Frame]| -> Vec<Real> { fr.iter().map(|f| f.series[1] / wt).collect() };
    let (ea, eb) = (eps_of(fa), eps_of(fb));
    let (sa, sb) = (sigma(fa), sigma(fb));
    let (pa, pb) = (curve_properties(&ea, &sa), curve_properties(&eb, &sb));
    let n_bonds = st.bonds.len() as Real;
    for c in &case.compares {
        let tol = c.tolerance;
        match c.quantity {
            Quantity::WallForces => {
                for (r, (g, row, _)) in ROWS.iter().enumerate() {
                    if !st.group.contains(g) {
                        continue;
                    }
                    let (va, vb) = (sel(a, 2 * r..2 * r + 2), sel(b, 2 * r..2 * r + 2));
                    wall_row_check(&mut out, name, row, &steps, &va, &vb, tol, peer);
                }
            }
            Quantity::Virial => {
                let (va, vb) = (sel(a, W0..W0 + 4), sel(b, W0..W0 + 4));
                norm_check(&mut out, name, "contact stress sum pair_virial vs -getStress(1)", &steps, &va, &vb, tol);
                component_info(&mut out, name, "stress sum", &["xx", "xy", "yx", "yy"], &steps, &va, &vb);
                out.plots.push(two_code_plot(
                    "stress_sum_yy.png",
                    format!("{name}: contact stress sum W_yy"),
                    "step",
                    "W_yy (N m)",
                    (&steps, va.iter().map(|v| v[3]).collect()),
                    peer,
                    (&steps, vb.iter().map(|v| v[3]).collect()),
                ));
            }
            Quantity::StressStrain => {
                // Up to the peer's peak: max |sigma_a - sigma_b| / sigma_c(peer).
                let kmax = pb.map_or(common - 1, |p| p.peak_index.min(common - 1));
                let peak = sb[..=kmax].iter().copied().fold(0.0, Real::max);
                let mut worst = (0.0, 0);
                for k in 0..=kmax {
                    let e = relative_error(sa[k], sb[k], peak);
                    if e > worst.0 || e.is_nan() {
                        worst = (e, k);
                    }
                }
                let k = worst.1;
                out.checks.push(Check::from_error(
                    name,
                    format!("sigma_yy(eps) up to {peer}'s peak at eps {:.5} (worst eps {:.5})", eb[kmax], eb[k]),
                    sa[k],
                    sb[k],
                    worst.0,
                    tol,
                ));
                out.plots.push(two_code_plot(
                    "stress_strain.png",
                    format!("{name}: sigma_yy = F_top / (w t)"),
                    "eps_yy",
                    "sigma_yy (Pa)",
                    (&ea, sa.clone()),
                    peer,
                    (&eb, sb.clone()),
                ));
            }
            Quantity::PeakStress => {
                let (va, vb) = (pa.map_or(Real::NAN, |p| p.sigma_c_pa), pb.map_or(Real::NAN, |p| p.sigma_c_pa));
                let (ka, kb) = (pa.map_or(0.0, |p| p.eps_at_peak), pb.map_or(0.0, |p| p.eps_at_peak));
                out.checks.push(Check::relative(
                    name,
                    format!("sigma_c (at eps {ka:.5} / {kb:.5})"),
                    va,
                    vb,
                    vb.abs(),
                    tol,
                ));
            }
            Quantity::YoungsModulus => {
                let e = |p: Option<crate::physics::measure::CurveProperties>| {
                    p.and_then(|p| p.youngs_modulus_pa).unwrap_or(Real::NAN)
                };
                let (va, vb) = (e(pa), e(pb));
                out.checks.push(Check::relative(
                    name,
                    "E (fit sigma_c/4..3 sigma_c/4 before the peak)".into(),
                    va,
                    vb,
                    vb.abs(),
                    tol,
                ));
            }
            Quantity::BrokenBonds => {
                let broken = |f: &Frame| n_bonds - f.series[INTACT];
                let kb = pb.map_or(common - 1, |p| p.peak_index.min(common - 1));
                for (label, k) in [(format!("at {peer}'s peak"), kb), ("at the end".to_string(), common - 1)] {
                    let (x, y) = (broken(&a[k]), broken(&b[k]));
                    out.checks.push(Check::relative(
                        name,
                        format!("broken bonds {label} (step {})", a[k].step),
                        x,
                        y,
                        y.abs(),
                        tol,
                    ));
                }
                out.plots.push(two_code_plot(
                    "broken_bonds.png",
                    format!("{name}: broken bonds"),
                    "eps_yy",
                    "bonds broken",
                    (&ea, fa.iter().map(broken).collect()),
                    peer,
                    (&eb, fb.iter().map(broken).collect()),
                ));
            }
            Quantity::FirstBreaks => {
                // The k-th break: the first output step with at least k bonds broken.
                let step_of = |fr: &[Frame], k: usize| {
                    fr.iter().find(|f| n_bonds - f.series[INTACT] >= k as Real).map_or(Real::NAN, |f| f.step as Real)
                };
                for k in 1..=FIRST_BREAKS_COMPARED {
                    let (x, y) = (step_of(a, k), step_of(b, k));
                    out.checks.push(Check::relative(
                        name,
                        format!("step of break {k} (error in steps)"),
                        x,
                        y,
                        1.0,
                        tol,
                    ));
                }
            }
            _ => out
                .checks
                .push(Check::failed(name, format!("`{}` is not defined for bonded-sample cases", c.quantity.name()))),
        }
    }
    if let Some(stab) = &case.stability {
        match max_angular_frequency(case) {
            Ok(omega) => {
                let (ra, rb) = (energy_ratio(case, e0, a), energy_ratio(case, e0, b));
                let net = EnergyCheck::of_case(case, omega, "bonded network", "E_k / (E_0 + W_top + W_g)");
                let (ta, tb) = (EnergyTrace::of(&steps, &ra, bdem), EnergyTrace::of(&steps, &rb, peer_traj));
                push_energy_checks(&mut out, name, stab, &net, ta, peer, tb);
            }
            Err(e) => out.checks.push(Check::failed(name, format!("bonded network: {e}"))),
        }
    }
    out
}

/// One row of a bonded-sample case's series table (`bdem_series.csv`, `yade_series.csv`):
/// an output step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SeriesRow<'a> {
    /// `step`: the output step.
    pub step: u64,
    /// One column per name of [`SERIES`], `{:e}`: the walls' forces (N), the virial (N m),
    /// `ke` (J), `y_cm` (m), `bonds_intact` (count), `step_seconds` (s).
    #[serde(serialize_with = "sci_seq")]
    pub series: &'a [Real],
}

/// The series of a code's frames as CSV ([`SeriesRow`]), one row per output step.
pub fn series_csv(t: &Trajectory) -> String {
    let rows = t.frames.iter().map(|f| SeriesRow { step: f.step, series: &f.series });
    write_table(std::iter::once("step").chain(SERIES), rows)
}

/// Writes both codes' series of a bonded-sample case as `bdem_series.csv` and
/// `yade_series.csv` in `dir` ([`SeriesRow`]: step, then the [`SERIES`] columns).
pub fn write_series(dir: &Path, r: &CaseResult) -> Result<(), ValidateError> {
    for (file, t) in [("bdem_series.csv", &r.bdem.trajectory), ("yade_series.csv", &r.peer)] {
        crate::output::write_atomic(&dir.join(file), series_csv(t).as_bytes())
            .map_err(|e| ValidateError::Io(IoError::at(&dir.join(file), e)))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::validate::peer::yade::case_script;
    use std::fmt::Write as _;

    const SMALL: &str = r#"
description = "small bonded sample"
peer = "yade"
dt_over_bound = 0.8
steps = 20
output_every = 10
density_kg_per_m3 = 2630.0
[law]
k_n_n_per_m = 1.28e6
k_t_n_per_m = 1.28e6
mu = 0.1
tangential_rotation = "keep-norm"
bonded = true
d_crit_m = 5e-6
[bonded_sample]
n_particles = 60
r_min_m = 10e-6
r_max_m = 15e-6
box_width_m = 160e-6
box_height_m = 320e-6
seed = 2
confinement = "confined"
wall_speed_m_per_s = 0.2
gravity_m_per_s2 = 9.81
damping_c_per_radius_kg_per_s_m = 300.0
bonding_d_crit_m = 0.75e-6
[[compare]]
quantity = "wall_forces"
tolerance = 1e-6
why = "test"
"#;

    /// The case is built from bdem's preparation: walls driven, the sample free, every
    /// bond and spring of the state in the rebuilt system (its forces at step 0 equal the
    /// prepared system's), and the script carries every particle, bond and spring.
    #[test]
    fn bonded_sample_case_carries_the_prepared_state() {
        let c = setup::prepare(Case::from_toml("small", SMALL).unwrap()).unwrap();
        let st = setup::bonded_state(&c).unwrap();
        assert_eq!(st.n_material(), 60);
        assert_eq!(c.particles.len(), st.len());
        assert!(c.particles.iter().zip(&st.group).all(|(p, g)| p.driven == (*g != Group::Material)));
        assert!(!st.bonds.is_empty() && !st.springs.is_empty());
        let (m, w) = case_laws(&c);
        let s = st.to_system(m, w, c.dt()).unwrap();
        assert_eq!(s.bonds.intact(), st.bonds.len());
        let script = case_script(&c, initial_elastic_energy(&s));
        let bonds = script.split("BONDS = [\n").nth(1).unwrap().split("\n]").next().unwrap();
        assert_eq!(bonds.matches('(').count(), st.bonds.len());
        let shear = script.split("SHEAR = {\n").nth(1).unwrap().split("\n}").next().unwrap();
        assert!(shear.lines().count() > 0 && shear.lines().count() <= st.springs.len());
        assert!(script.contains("avoidSelfInteractionMask=2") && script.contains("MODE = 'case'"));
        // bdem's run: the frames at 0, 10, 20 with every series.
        let (run, _) = run_bdem_bonded(&c).unwrap();
        assert_eq!(run.trajectory.frames.iter().map(|f| f.step).collect::<Vec<_>>(), vec![0, 10, 20]);
        assert!(run.trajectory.frames.iter().all(|f| f.series.len() == SERIES.len()));
    }

    /// The series table through `csv` keeps the bytes of the hand-written format it
    /// replaces (commit fb742aa: `step`, then `{:e}` of each series value).
    #[test]
    fn series_table_keeps_the_hand_written_bytes() {
        let old = |t: &Trajectory| {
            let mut s = format!("step,{}\n", SERIES.join(","));
            for f in &t.frames {
                let vals: Vec<String> = f.series.iter().map(|v| format!("{v:e}")).collect();
                let _ = writeln!(s, "{},{}", f.step, vals.join(","));
            }
            s
        };
        let reals = [0.0, -0.0, 1e-3, -2.5e9, 587.0, 5e-324, f64::MAX, f64::NAN, f64::INFINITY];
        let frame = |step: u64| Frame {
            step,
            pos: vec![],
            vel: vec![],
            force: vec![],
            series: (0..SERIES.len()).map(|k| reals[(k + step as usize) % reals.len()]).collect(),
        };
        let mut t = Trajectory::default();
        assert_eq!(series_csv(&t), old(&t));
        t.frames = (0..20).map(frame).collect();
        assert_eq!(series_csv(&t), old(&t));
    }
}
