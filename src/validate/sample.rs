//! The granular sample cases: a few hundred unbonded frictional particles in bdem's box of
//! wall particles (fixed bottom row and side columns, a top row moving down at constant
//! speed), with gravity and constant viscous damping, run in both codes from the same
//! initial state.
//!
//! The state is built by bdem's own protocol pieces ([`crate::validate::setup::build_sample`]),
//! never read from a peer: radii drawn with [`crate::protocol::generate::draw_radii`], the
//! walls of [`crate::physics::boundary::WallLayout`] (touching wall particles of radius R_min), the
//! geometric "drop and roll" [`crate::protocol::deposition::deposit`] (a mechanically stable packing with
//! every contact at delta = 0 to rounding, so no settling is needed) and the top row put
//! on the highest particle, as `protocol::compress` does. The positions and radii
//! are written to the LIGGGHTS data file with the shortest round-trip decimal, so both codes
//! start from the same doubles.
//!
//! Outputs per output step (both codes, [`SERIES`]): the contact force sums of the four
//! wall rows, the contact virial W = -sum_pairs (r_i - r_j) (x) f_ij (LIGGGHTS: the sum of
//! `compute stress/atom virial` over every atom), the kinetic energy and the centre of
//! mass height of the sample particles. LIGGGHTS writes them with `thermo` at `%.17g`;
//! its dump holds every atom at the first and last step only.
//!
//! Why the comparisons are built as they are. A granular packing is chaotic: a difference
//! of one ulp in a position grows at each contact that opens, closes or starts to slide,
//! so after enough steps the two codes follow different (equally valid) trajectories and
//! only statistical quantities can agree. Early on the codes agree to rounding: positions
//! stay bit-identical as long as the per-step increments round the same way, and the
//! only systematic difference is the top row, which LIGGGHTS places at y0 - v n tau while
//! bdem adds -v tau each step (removed by [`start_for`]), and LIGGGHTS' default of
//! keeping the tangential spring of a contact that opened (removed by LIGGGHTS'
//! [`crate::validate::peer::liggghts::CONTACT_DISTANCE_FACTOR`]). So the wall forces and
//! the virial are compared to rounding over the first steps (`sample_early`: 1000), and the stress-strain curve
//! sigma_yy = F_top,y / (w t), with F_top,y averaged over each record interval in both
//! codes (the slip events of the flowing packing come at different steps once the
//! trajectories part), within 2 % up to eps = 0.02, its peak and plateau within 5 %
//! (`sample_curve`; validation/README.md has the measurements).

use super::case::{Case, SampleDef};
use super::compare::{
    common_frames, component_info, max_norm_error, norm_check, two_code_plot, wall_row_check, CaseComparison, Check,
};
use super::engine::BdemRun;
use super::error::ValidateError;
use super::network::{for_each_near_pair, max_angular_frequency, Spring};
use super::setup::SKIN_M;
use super::stability::{push_energy_checks, EnergyCheck, EnergyTrace};
use super::trajectory::{Frame, Trajectory};
use crate::physics::law::RotationRule;
use crate::physics::math::{Real, Vec2};
use crate::physics::measure::stress;
use crate::physics::neighbor::grid::GridError;
use crate::physics::particles::{Group, Motion, ParticleSpec, Particles};
use crate::physics::system::{SimParams, System};

/// Names of the per-step outputs of a sample case, in [`Frame::series`] order.
pub const SERIES: [&str; 14] = [
    "top_fx",
    "top_fy",
    "bottom_fx",
    "bottom_fy",
    "left_fx",
    "left_fy",
    "right_fx",
    "right_fy",
    "w_xx",
    "w_yy",
    "w_xy",
    "ke",
    "y_cm",
    "top_fy_mean",
];
/// Index of the virial xx in [`SERIES`] (then yy, xy).
const W0: usize = 8;
/// Index of the kinetic energy in [`SERIES`].
const KE: usize = 11;
/// Index of the centre-of-mass height in [`SERIES`].
const YCM: usize = 12;
/// Index in [`SERIES`] of the mean of the top row's F_y over the steps of the record
/// interval (n - N, n] (LIGGGHTS `fix ave/time 1 N N`); at step 0 the force of step 0.
const TOP_MEAN: usize = 13;
/// The wall rows in [`SERIES`] order.
pub(crate) const ROWS: [(Group, &str); 4] =
    [(Group::Top, "top"), (Group::Bottom, "bottom"), (Group::Left, "left"), (Group::Right, "right")];

fn sample_of(case: &Case) -> &SampleDef {
    case.sample.as_ref().expect("a sample case")
}

/// The system of a sample case: sample particles dynamic, walls prescribed (never
/// bonded, so wall-wall pairs are not listed), gravity, constant damping, the case's law
/// (project rule) for both pair classes.
pub fn build_sample_system(case: &Case) -> Result<System, ValidateError> {
    let def = sample_of(case);
    let masses = case.masses();
    let specs: Vec<ParticleSpec> = case
        .particles
        .iter()
        .zip(&masses)
        .zip(&case.groups)
        .map(|((p, &m), &g)| ParticleSpec {
            pos: Vec2::new(p.position_m[0], p.position_m[1]),
            vel: Vec2::new(p.velocity_m_per_s[0], p.velocity_m_per_s[1]),
            radius: p.radius_m,
            mass: m,
            motion: if p.driven { Motion::Prescribed } else { Motion::Dynamic },
            bondable: g == Group::Material,
            group: g,
        })
        .collect();
    let law = case.contact_params(RotationRule::Project);
    let params = SimParams {
        material: law,
        wall: law,
        gravity: Vec2::new(0.0, -def.gravity_m_per_s2),
        dt: case.dt(),
        skin: SKIN_M,
    };
    let mut s = System::new(Particles::from_specs(&specs), params)
        .map_err(|e| ValidateError::Engine { case: case.name.clone(), message: e.to_string() })?;
    s.set_damping(&def.damping());
    // System::new evaluated the initial accelerations before the damping was set: with
    // v0 != 0 the first half kick would miss -c v0 (LIGGGHTS' fix viscous acts at setup).
    s.refresh_forces();
    Ok(s)
}

fn series(s: &System, top_mean: Real) -> Vec<Real> {
    let mut out = Vec::with_capacity(SERIES.len());
    for (g, _) in ROWS {
        let f = stress::group_force(s, g);
        out.extend([f.x, f.y]);
    }
    // LIGGGHTS' stress/atom virial summed over all atoms: -sum (r_i - r_j)_a f_b, with
    // xy = -sum dx f_y. bdem's pair_virial is sum f (x) d (xy = f_x d_y).
    let w = stress::pair_virial(s);
    out.extend([-w.xx, -w.yy, -w.yx]);
    let p = &s.particles;
    let (mut ke, mut my, mut m) = (0.0, 0.0, 0.0);
    for i in 0..p.len() {
        if p.group[i] == Group::Material {
            ke += 0.5 * p.mass[i] * p.vel[i].norm2();
            my += p.mass[i] * p.pos[i].y;
            m += p.mass[i];
        }
    }
    out.extend([ke, my / m, top_mean]);
    out
}

fn full_frame(s: &System, top_mean: Real) -> Frame {
    let p = &s.particles;
    Frame {
        step: s.step,
        pos: p.pos.clone(),
        vel: p.vel.clone(),
        force: p.contact_force.clone(),
        series: series(s, top_mean),
    }
}

/// Runs a sample case in bdem: the series every `output_every` steps, every particle
/// at the first and last step. Stops early (keeping the frames) if the engine refuses
/// to go on (an exploding run).
pub fn run_bdem_sample(case: &Case) -> Result<BdemRun, ValidateError> {
    let mut s = build_sample_system(case)?;
    let def = sample_of(case);
    let top: Vec<usize> = (0..case.groups.len()).filter(|&k| case.groups[k] == Group::Top).collect();
    let (tau, v) = (case.dt(), -def.wall_speed_m_per_s);
    let y0: Vec<Real> = top.iter().map(|&k| case.particles[k].position_m[1]).collect();
    // LIGGGHTS' `fix ave/time 1 N N` holds 0 until its first interval ends, and the force
    // of the step itself for N = 1.
    let mean0 = if case.output_every == 1 { stress::group_force(&s, Group::Top).y } else { 0.0 };
    let mut traj = Trajectory { frames: vec![full_frame(&s, mean0)], stopped: None };
    // Sum of the top row's F_y over the steps since the last record (its mean is recorded).
    let (mut top_sum, mut top_n) = (0.0, 0u64);
    for k in 1..=case.steps {
        for (q, &i) in top.iter().enumerate() {
            s.particles.pos[i].y = start_for(y0[q] + v * (k as Real * tau), v * tau);
        }
        if let Err(e) = s.step() {
            traj.stopped = Some(format!("bdem stopped at step {k}: {e}"));
            break;
        }
        top_sum += stress::group_force(&s, Group::Top).y;
        top_n += 1;
        let record = k % case.output_every == 0;
        let mean = top_sum / top_n as Real;
        if record {
            (top_sum, top_n) = (0.0, 0);
        }
        if k == case.steps {
            traj.frames.push(full_frame(&s, mean));
        } else if record {
            traj.frames.push(Frame { step: k, pos: vec![], vel: vec![], force: vec![], series: series(&s, mean) });
        }
    }
    Ok(BdemRun { trajectory: traj, bonds: Vec::new(), rule: RotationRule::Project, models_part_at: None })
}

/// The position p from which bdem's drift of a prescribed particle, p + (v tau), lands
/// exactly on `target`: LIGGGHTS' `fix move linear` puts the top row at
/// y0 + v (n tau) each step, bdem adds v tau to the previous position, and the two differ
/// by a drift of up to n/2 ulp (18 ulp, 2e-18 m, at step 100 here). Putting bdem's top
/// row before each step where its own drift lands on LIGGGHTS' position removes that
/// difference; the velocity (v, in the tangential increment) is untouched.
pub fn start_for(target: Real, step: Real) -> Real {
    let mut p = target - step;
    for _ in 0..8 {
        let got = p + step;
        if got == target {
            return p;
        }
        p = next_ulp(p, got < target);
    }
    target - step
}

/// The neighbouring double of `p` towards +inf (`up`) or -inf (`f64::next_up` and
/// `next_down`, which need Rust 1.86; the crate's MSRV is 1.82).
fn next_ulp(p: Real, up: bool) -> Real {
    if p.is_nan() || p.is_infinite() {
        return p;
    }
    if p == 0.0 {
        let t = Real::from_bits(1);
        return if up { t } else { -t };
    }
    let b = p.to_bits();
    Real::from_bits(if (p > 0.0) == up { b + 1 } else { b - 1 })
}

/// Largest angular frequency omega_max (rad/s) of the sample's contact network at its
/// initial positions: springs k_n n n^T on every pair closer than touching + 1e-9 m (the
/// deposited contacts, at delta = 0 to rounding), walls fixed, sample masses; power
/// iteration on M^-1/2 K M^-1/2 (sparse). Velocity Verlet is stable for omega_max tau < 2.
///
/// # Errors
/// The contact network's grid cannot be built (a non-finite or absurdly spread position).
pub fn sample_max_angular_frequency(case: &Case) -> Result<Real, GridError> {
    let m = case.masses();
    let free: Vec<bool> = case.particles.iter().map(|p| !p.driven).collect();
    let pos: Vec<Vec2> = case.particles.iter().map(|p| Vec2::new(p.position_m[0], p.position_m[1])).collect();
    let r_max = case.particles.iter().map(|p| p.radius_m).fold(0.0, Real::max);
    let mut springs: Vec<Spring> = Vec::new();
    for_each_near_pair(&pos, r_max, &free, |i, j| {
        let d = pos[i] - pos[j];
        let gap = d.norm() - case.particles[i].radius_m - case.particles[j].radius_m;
        if gap < 1e-9 {
            let u = d / d.norm();
            springs.push((i, j, [u.x * u.x, u.x * u.y, u.y * u.y]));
        }
    })?;
    Ok(max_angular_frequency(&free, &m, &springs, case.law.k_n_n_per_m, 2000, 1e-10))
}

/// Kinetic energy over the energy put in, E_k / (E_k(0) + W_top + W_g), per frame (0
/// where nothing was put in yet). W_top = sum over steps of tau v F_top,y (trapezoid; the
/// frames must be every step), W_g = M g (y_cm(0) - y_cm).
fn energy_ratio(case: &Case, fr: &[Frame]) -> Vec<Real> {
    let def = sample_of(case);
    let mass: Real =
        case.masses().iter().zip(&case.groups).filter(|(_, g)| **g == Group::Material).map(|(m, _)| m).sum();
    let tau = case.dt();
    let mut w = 0.0;
    let mut out = Vec::with_capacity(fr.len());
    for (k, f) in fr.iter().enumerate() {
        if k > 0 {
            let steps = (f.step - fr[k - 1].step) as Real;
            w += steps * tau * def.wall_speed_m_per_s * 0.5 * (f.series[1] + fr[k - 1].series[1]);
        }
        let wg = mass * def.gravity_m_per_s2 * (fr[0].series[YCM] - f.series[YCM]);
        let input = fr[0].series[KE] + w + wg;
        out.push(if input > 0.0 {
            f.series[KE] / input
        } else if f.series[KE] == 0.0 {
            0.0
        } else {
            Real::INFINITY
        });
    }
    out
}

/// Compares bdem's run of a sample case with the peer's.
pub fn compare_sample(case: &Case, bdem: &BdemRun, peer_traj: &Trajectory, peer: &str) -> CaseComparison {
    use super::case::Quantity;
    let name = case.name.as_str();
    let def = sample_of(case);
    let mut out = CaseComparison::default();
    let Some(common) = common_frames(&mut out, case, &bdem.trajectory, peer_traj, peer) else {
        return out;
    };
    let (a_all, b_all) = (&bdem.trajectory.frames, &peer_traj.frames);
    let (a, b) = (&a_all[..common], &b_all[..common]);
    let steps: Vec<Real> = a.iter().map(|f| f.step as Real).collect();
    let sel = |fr: &[Frame], r: std::ops::Range<usize>| -> Vec<Vec<Real>> {
        fr.iter().map(|f| f.series[r.clone()].to_vec()).collect()
    };
    let w_t = def.box_width_m * def.thickness();
    let eps: Vec<Real> = a.iter().map(|f| def.wall_speed_m_per_s * case.dt() * f.step as Real / h0(case)).collect();
    let sigma = |fr: &[Frame]| -> Vec<Real> { fr.iter().map(|f| f.series[1] / w_t).collect() };
    // The curve: sigma_yy from the mean top-row force of each record interval (frames 1..,
    // at the strain of the interval's middle); frame 0 is the state before loading.
    let n_rec = case.output_every as Real;
    let eps_mid: Vec<Real> =
        eps.iter().skip(1).map(|e| e - 0.5 * (n_rec - 1.0) * def.wall_speed_m_per_s * case.dt() / h0(case)).collect();
    let sigma_mean = |fr: &[Frame]| -> Vec<Real> { fr.iter().skip(1).map(|f| f.series[TOP_MEAN] / w_t).collect() };
    for c in &case.compares {
        let tol = c.tolerance;
        match c.quantity {
            Quantity::WallForces => {
                for (r, (_, row)) in ROWS.iter().enumerate() {
                    let (va, vb) = (sel(a, 2 * r..2 * r + 2), sel(b, 2 * r..2 * r + 2));
                    wall_row_check(&mut out, name, row, &steps, &va, &vb, tol, peer);
                }
            }
            Quantity::Virial => {
                let (va, vb) = (sel(a, W0..W0 + 3), sel(b, W0..W0 + 3));
                norm_check(&mut out, name, "contact virial (xx,yy,xy)", &steps, &va, &vb, tol);
                component_info(&mut out, name, "virial", &["xx", "yy", "xy"], &steps, &va, &vb);
                out.plots.push(two_code_plot(
                    "virial_yy.png",
                    format!("{name}: contact virial W_yy"),
                    "step",
                    "W_yy (N m)",
                    (&steps, va.iter().map(|v| v[1]).collect()),
                    peer,
                    (&steps, vb.iter().map(|v| v[1]).collect()),
                ));
            }
            Quantity::StressStrain => {
                let wrap = |v: &[Real]| -> Vec<Vec<Real>> { v.iter().map(|x| vec![*x]).collect() };
                let (sa, sb) = (sigma_mean(a), sigma_mean(b));
                if sa.is_empty() {
                    out.checks.push(Check::failed(name, "stress_strain: no record interval".into()));
                    continue;
                }
                let (e, k) = max_norm_error(&wrap(&sa), &wrap(&sb));
                out.checks.push(Check::from_error(
                    name,
                    format!(
                        "sigma_yy(eps), mean over each {} steps, up to eps {:.4} (worst eps {:.5})",
                        case.output_every,
                        eps[eps.len() - 1],
                        eps_mid[k]
                    ),
                    sa[k],
                    sb[k],
                    e,
                    tol,
                ));
                // The instantaneous force at the record steps (what the curve would be
                // without the interval mean), reported.
                let (ia, ib) = (sigma(a), sigma(b));
                let (e, k) = max_norm_error(&wrap(&ia), &wrap(&ib));
                out.checks.push(Check::info(
                    name,
                    format!("sigma_yy(eps) at the record steps, no mean (worst eps {:.5})", eps[k]),
                    ia[k],
                    ib[k],
                    e,
                ));
                out.plots.push(two_code_plot(
                    "stress_strain.png",
                    format!("{name}: sigma_yy = mean F_top / (w t) over each {} steps", case.output_every),
                    "eps_yy",
                    "sigma_yy (Pa)",
                    (&eps_mid, sa),
                    peer,
                    (&eps_mid, sb),
                ));
                out.plots.push(two_code_plot(
                    "stress_strain_instantaneous.png",
                    format!("{name}: sigma_yy = F_top / (w t) at the record steps"),
                    "eps_yy",
                    "sigma_yy (Pa)",
                    (&eps, ia),
                    peer,
                    (&eps, ib),
                ));
            }
            Quantity::PeakStress => {
                let (sa, sb) = (sigma_mean(a), sigma_mean(b));
                if sa.is_empty() {
                    out.checks.push(Check::failed(name, "peak_stress: no record interval".into()));
                    continue;
                }
                let peak = |v: &[Real]| {
                    v.iter().enumerate().fold((Real::NEG_INFINITY, 0), |m, (k, &x)| if x > m.0 { (x, k) } else { m })
                };
                let ((pa, ka), (pb, kb)) = (peak(&sa), peak(&sb));
                out.checks.push(Check::relative(
                    name,
                    format!("peak of the mean sigma_yy (at eps {:.5} / {:.5})", eps_mid[ka], eps_mid[kb]),
                    pa,
                    pb,
                    pb.abs(),
                    tol,
                ));
            }
            Quantity::PlateauStress => {
                let (sa, sb) = (sigma_mean(a), sigma_mean(b));
                let from = def.plateau_from_eps.unwrap_or(0.002);
                let mean = |v: &[Real]| {
                    let sel: Vec<Real> = v.iter().zip(&eps_mid).filter(|(_, e)| **e >= from).map(|(x, _)| *x).collect();
                    (sel.iter().sum::<Real>() / sel.len() as Real, sel.len())
                };
                let ((pa, n), (pb, _)) = (mean(&sa), mean(&sb));
                if n == 0 {
                    out.checks.push(Check::failed(name, format!("plateau_stress: no record at eps >= {from}")));
                    continue;
                }
                out.checks.push(Check::relative(
                    name,
                    format!("plateau: mean sigma_yy over eps {from} to {:.4} ({n} records)", eps[eps.len() - 1]),
                    pa,
                    pb,
                    pb.abs(),
                    tol,
                ));
            }
            _ => {
                out.checks.push(Check::failed(name, format!("`{}` is not defined for sample cases", c.quantity.name())))
            }
        }
    }
    // Positions of every particle at the last common full frame: how far the trajectories
    // have parted (reported).
    if let Some(k) = (0..common).rev().find(|&k| !a[k].pos.is_empty() && !b[k].pos.is_empty()) {
        let d = a[k].pos.iter().zip(&b[k].pos).map(|(x, y)| (*x - *y).norm()).fold(0.0, Real::max);
        let same = a[k].pos.iter().zip(&b[k].pos).filter(|(x, y)| x == y).count();
        out.checks.push(Check::info(
            name,
            format!("max |r_bdem - r_peer| / R_min at step {} ({same} of {} bit-equal)", a[k].step, a[k].pos.len()),
            d,
            0.0,
            d / def.r_min_m,
        ));
    }
    if let Some(st) = &case.stability {
        match sample_max_angular_frequency(case) {
            Ok(omega) => {
                let (ra, rb) = (energy_ratio(case, a), energy_ratio(case, b));
                let net = EnergyCheck::of_case(case, omega, "contact network", "E_k / (E_k0 + W_top + W_g)");
                let (ta, tb) =
                    (EnergyTrace::of(&steps, &ra, &bdem.trajectory), EnergyTrace::of(&steps, &rb, peer_traj));
                push_energy_checks(&mut out, name, st, &net, ta, peer, tb);
            }
            Err(e) => out.checks.push(Check::failed(name, format!("contact network: {e}"))),
        }
    }
    out
}

/// Initial inner height h0 (m) of a sample case: the top row's lower surface over the
/// bottom row's upper surface.
pub fn h0(case: &Case) -> Real {
    let rw = sample_of(case).r_min_m;
    let y = |g: Group| case.groups.iter().position(|&x| x == g).map(|k| case.particles[k].position_m[1]).unwrap_or(0.0);
    (y(Group::Top) - rw) - (y(Group::Bottom) + rw)
}
