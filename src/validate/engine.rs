//! bdem's side of a validation case, run through the library ([`System`]) with the
//! initial state of the case file, and the case quantities both sides share (energy, the
//! linearised stiffness behind the stability bound).

use super::case::Case;
use super::error::ValidateError;
use super::setup::SKIN_M;
use super::trajectory::{Frame, Trajectory};
use crate::physics::damping::Damping;
use crate::physics::law::BreakMode;
use crate::physics::law::RotationRule;
use crate::physics::math::{Real, Vec2};
use crate::physics::particles::{Group, Motion, ParticleSpec, Particles};
use crate::physics::system::{SimParams, System};

/// What bdem produced for a case.
#[derive(Clone, Debug)]
pub struct BdemRun {
    /// The state every `output_every` steps (and at step 0).
    pub trajectory: Trajectory,
    /// Bonds formed at step 0 (particle indices, i < j), in bdem's order.
    pub bonds: Vec<(usize, usize)>,
    /// Rotation rule used.
    pub rule: RotationRule,
    /// In a diverging case, the first step at which bdem's model left LIGGGHTS' (a bond
    /// broke or an unbonded pair touched); the trajectories are compared before it.
    pub models_part_at: Option<u64>,
}

/// Builds the system of a case: free particles are dynamic, driven ones prescribed (all
/// bondable material particles, so every pair is listed and bonds may form), no gravity,
/// no damping, the same law for both pair classes. Bonded cases form their bonds here.
pub fn build_system(case: &Case, rule: RotationRule) -> Result<(System, Vec<(usize, usize)>), ValidateError> {
    let masses = case.masses();
    let specs: Vec<ParticleSpec> = case
        .particles
        .iter()
        .zip(&masses)
        .map(|(p, &m)| ParticleSpec {
            pos: Vec2::new(p.position_m[0], p.position_m[1]),
            vel: Vec2::new(p.velocity_m_per_s[0], p.velocity_m_per_s[1]),
            radius: p.radius_m,
            mass: m,
            motion: if p.driven { Motion::Prescribed } else { Motion::Dynamic },
            bondable: true,
            group: Group::Material,
        })
        .collect();
    let law = case.contact_params(rule);
    let params = SimParams { material: law, wall: law, gravity: Vec2::ZERO, dt: case.dt(), skin: SKIN_M };
    let engine = |e: crate::physics::system::EngineError| ValidateError::Engine {
        case: case.name.clone(),
        message: e.to_string(),
    };
    let mut s = System::new(Particles::from_specs(&specs), params).map_err(engine)?;
    s.set_damping(&Damping::NONE);
    let mut bonds = Vec::new();
    if case.law.bonded {
        s.form_bonds().map_err(engine)?;
        bonds = s.bonds.bonds.iter().map(|b| (b.i as usize, b.j as usize)).collect();
    }
    Ok((s, bonds))
}

fn frame(s: &System) -> Frame {
    let p = &s.particles;
    Frame { step: s.step, pos: p.pos.clone(), vel: p.vel.clone(), force: p.contact_force.clone(), series: Vec::new() }
}

/// Runs a case in bdem with the given rotation rule.
///
/// Orbiting driven particles get, before each step k, the velocity (x_k - r)/tau, so that
/// bdem's drift r += tau v puts them on the circle. The run stops early (keeping the
/// frames so far, with the reason in `Trajectory::stopped`) if the engine refuses to go on
/// (an exploding run in a `diverges` case). It is an error for the comparison if a bond
/// breaks or an unbonded pair of a bonded case comes into contact: LIGGGHTS' bonds never
/// break and its bonded molecule has no granular contacts.
pub fn run_bdem(case: &Case, rule: RotationRule) -> Result<BdemRun, ValidateError> {
    let (mut s, bonds) = build_system(case, rule)?;
    let tau = case.dt();
    let orbiting: Vec<usize> = (0..case.particles.len()).filter(|&k| case.particles[k].orbit.is_some()).collect();
    let mut traj = Trajectory { frames: vec![frame(&s)], stopped: None };
    let mut models_part_at = None;
    for k in 1..=case.steps {
        for &i in &orbiting {
            let target = case.orbit_position(i, k);
            s.particles.vel[i] = (target - s.particles.pos[i]) / tau;
        }
        if let Err(e) = s.step() {
            traj.stopped = Some(format!("bdem stopped at step {k}: {e}"));
            break;
        }
        if case.law.bonded && diverging(case) {
            if models_part_at.is_none()
                && (s.bonds.broken_tension + s.bonds.broken_shear > 0 || unbonded_contact(&s).is_some())
            {
                models_part_at = Some(k);
            }
        } else if case.law.bonded {
            if s.bonds.broken_tension + s.bonds.broken_shear > 0 {
                return Err(ValidateError::Engine {
                    case: case.name.clone(),
                    message: format!(
                        "a bond broke at step {k}; LIGGGHTS bonds never break, so the case cannot compare"
                    ),
                });
            }
            if let Some((i, j)) = unbonded_contact(&s) {
                return Err(ValidateError::Engine {
                    case: case.name.clone(),
                    message: format!(
                        "unbonded particles {i} and {j} touch at step {k}; LIGGGHTS excludes every granular pair of the bonded molecule"
                    ),
                });
            }
        }
        if k % case.output_every == 0 {
            traj.frames.push(frame(&s));
        }
    }
    Ok(BdemRun { trajectory: traj, bonds, rule, models_part_at })
}

fn diverging(case: &Case) -> bool {
    case.stability.as_ref().is_some_and(|s| s.expect == super::case::Expect::Diverges)
}

fn unbonded_contact(s: &System) -> Option<(usize, usize)> {
    let p = &s.particles;
    s.neighbors.pairs.iter().find_map(|pr| {
        let (i, j) = (pr.i as usize, pr.j as usize);
        let delta = p.radius[i] + p.radius[j] - (p.pos[i] - p.pos[j]).norm();
        (pr.state.bonded == 0 && delta > 0.0).then_some((i, j))
    })
}

/// Overlap delta = R_i + R_j - |r_i - r_j| (m) of particles i and j in a frame.
pub fn overlap(case: &Case, f: &Frame, i: usize, j: usize) -> Real {
    case.particles[i].radius_m + case.particles[j].radius_m - (f.pos[i] - f.pos[j]).norm()
}

/// Energy of a frame (J): kinetic energy of the free particles, 1/2 k_n delta^2 for every
/// bond (k_a = k_r = k_n, tension and compression) and for every other overlapping pair.
/// Cases with an energy check have no tangential stiffness or no friction, so this is
/// the whole energy. Computed the same way from either code's frames.
pub fn energy(case: &Case, bonds: &[(usize, usize)], f: &Frame) -> Real {
    let m = case.masses();
    let k = case.law.k_n_n_per_m;
    let mut e = 0.0;
    for i in case.free_particles() {
        e += 0.5 * m[i] * f.vel[i].norm2();
    }
    let n = case.particles.len();
    for i in 0..n {
        for j in i + 1..n {
            let d = overlap(case, f, i, j);
            if bonds.contains(&(i, j)) || d > 0.0 {
                e += 0.5 * k * d * d;
            }
        }
    }
    e
}

/// Largest angular frequency omega_max (rad/s) of the case linearised about its initial
/// positions: the springs k_n n n^T of the bonds and of the overlapping pairs, the masses
/// of the free particles (driven ones are fixed). Velocity Verlet is stable for
/// omega_max tau < 2, and then the energy of each normal mode stays within
/// [I/2, I/(2 (1 - (omega tau/2)^2))] of its invariant I, so
/// E_k / E_0 <= 1 / (1 - (omega_max tau / 2)^2).
pub fn max_angular_frequency(case: &Case, bonds: &[(usize, usize)]) -> Real {
    let free = case.free_particles();
    let nf = free.len();
    let dof = 2 * nf;
    let slot = |p: usize| free.iter().position(|&q| q == p);
    let m = case.masses();
    let pos: Vec<Vec2> = case.particles.iter().map(|p| Vec2::new(p.position_m[0], p.position_m[1])).collect();
    let mut kmat = vec![0.0; dof * dof];
    let n = case.particles.len();
    for i in 0..n {
        for j in i + 1..n {
            let d = pos[i] - pos[j];
            let delta = case.particles[i].radius_m + case.particles[j].radius_m - d.norm();
            if !(bonds.contains(&(i, j)) || delta > 0.0) {
                continue;
            }
            let u = d / d.norm();
            let blk = [[u.x * u.x, u.x * u.y], [u.y * u.x, u.y * u.y]];
            let k = case.law.k_n_n_per_m;
            let (si, sj) = (slot(i), slot(j));
            for a in 0..2 {
                for b in 0..2 {
                    let v = k * blk[a][b];
                    if let Some(si) = si {
                        kmat[(2 * si + a) * dof + 2 * si + b] += v;
                    }
                    if let Some(sj) = sj {
                        kmat[(2 * sj + a) * dof + 2 * sj + b] += v;
                    }
                    if let (Some(si), Some(sj)) = (si, sj) {
                        kmat[(2 * si + a) * dof + 2 * sj + b] -= v;
                        kmat[(2 * sj + a) * dof + 2 * si + b] -= v;
                    }
                }
            }
        }
    }
    // Dynamical matrix M^-1/2 K M^-1/2.
    for r in 0..dof {
        for c in 0..dof {
            kmat[r * dof + c] /= (m[free[r / 2]] * m[free[c / 2]]).sqrt();
        }
    }
    largest_eigenvalue(&mut kmat, dof).max(0.0).sqrt()
}

/// Largest eigenvalue of a symmetric `n` x `n` matrix (row-major), by cyclic Jacobi
/// rotations (the matrix is overwritten).
pub fn largest_eigenvalue(a: &mut [Real], n: usize) -> Real {
    if n == 0 {
        return 0.0;
    }
    let scale: Real = a.iter().map(|v| v.abs()).fold(0.0, Real::max);
    if scale == 0.0 {
        return 0.0;
    }
    for _sweep in 0..100 {
        let off: Real = (0..n)
            .flat_map(|p| (0..n).filter(move |&q| q != p).map(move |q| (p, q)))
            .map(|(p, q)| a[p * n + q].powi(2))
            .sum();
        if off.sqrt() <= 1e-15 * scale {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = a[p * n + q];
                if apq == 0.0 {
                    continue;
                }
                let theta = (a[q * n + q] - a[p * n + p]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let akp = a[k * n + p];
                    let akq = a[k * n + q];
                    a[k * n + p] = c * akp - s * akq;
                    a[k * n + q] = s * akp + c * akq;
                }
                for k in 0..n {
                    let apk = a[p * n + k];
                    let aqk = a[q * n + k];
                    a[p * n + k] = c * apk - s * aqk;
                    a[q * n + k] = s * apk + c * aqk;
                }
            }
        }
    }
    (0..n).map(|k| a[k * n + k]).fold(Real::NEG_INFINITY, Real::max)
}

/// A bond break: step, pair (i < j) and mode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BreakEvent {
    /// Step at which the bond broke (its force is already that of the broken pair).
    pub step: u64,
    /// First particle.
    pub i: usize,
    /// Second particle.
    pub j: usize,
    /// Tension or shear.
    pub mode: BreakMode,
}

/// bdem's run of a YADE case: the system of [`build_system`] with the case's damping,
/// breaks allowed (recorded with their step and mode).
pub fn run_bdem_yade(case: &Case) -> Result<(BdemRun, Vec<BreakEvent>), ValidateError> {
    let rule = case.law.tangential_rotation;
    let (mut s, bonds) = build_system(case, rule)?;
    if let Some(d) = &case.damping {
        s.set_damping(&d.damping());
        s.refresh_forces();
    }
    let frame = |s: &System| Frame {
        step: s.step,
        pos: s.particles.pos.clone(),
        vel: s.particles.vel.clone(),
        force: s.particles.contact_force.clone(),
        series: Vec::new(),
    };
    let mut traj = Trajectory { frames: vec![frame(&s)], stopped: None };
    for k in 1..=case.steps {
        s.step().map_err(|e| ValidateError::Engine { case: case.name.clone(), message: e.to_string() })?;
        if k % case.output_every == 0 {
            traj.frames.push(frame(&s));
        }
    }
    let breaks = s
        .bonds
        .breaks
        .iter()
        .map(|b| BreakEvent { step: b.step, i: b.i.min(b.j) as usize, j: b.i.max(b.j) as usize, mode: b.mode })
        .collect();
    Ok((BdemRun { trajectory: traj, bonds, rule, models_part_at: None }, breaks))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::timestep::PAIR_STABILITY_MULTIPLE;

    /// Jacobi on a known symmetric matrix: eigenvalues of [[2, 1], [1, 2]] are 1 and 3.
    #[test]
    fn jacobi_finds_the_largest_eigenvalue() {
        let mut a = vec![2.0, 1.0, 1.0, 2.0];
        assert!((largest_eigenvalue(&mut a, 2) - 3.0).abs() < 1e-14);
        // Path graph Laplacian of 4 nodes: largest eigenvalue 2 + sqrt(2).
        let mut l = vec![1.0, -1.0, 0.0, 0.0, -1.0, 2.0, -1.0, 0.0, 0.0, -1.0, 2.0, -1.0, 0.0, 0.0, -1.0, 1.0];
        assert!((largest_eigenvalue(&mut l, 4) - (2.0 + 2f64.sqrt())).abs() < 1e-13);
    }

    /// A bonded pair of two smallest particles: omega^2 = k / m* = 2 k / m, so the
    /// critical multiple 2 / (omega tau_max) is PAIR_STABILITY_MULTIPLE (1e-12 relative).
    #[test]
    fn pair_frequency_gives_the_documented_multiple() {
        let text = r#"
description = "pair"
dt_over_bound = 1.0
steps = 1
density_kg_per_m3 = 2630.0
[law]
k_n_n_per_m = 1.28e6
k_t_n_per_m = 0.0
mu = 0.0
tangential_rotation = "project"
bonded = true
d_crit_m = 1e-6
[[particle]]
radius_m = 1e-5
position_m = [0.0, 0.0]
[[particle]]
radius_m = 1e-5
position_m = [2e-5, 0.0]
[stability]
expect = "bounded"
why = "test"
"#;
        let c = Case::from_toml("pair", text).unwrap();
        let w = max_angular_frequency(&c, &[(0, 1)]);
        let mult = 2.0 / (w * c.bound().tau_max_s);
        assert!((mult / PAIR_STABILITY_MULTIPLE - 1.0).abs() < 1e-12, "{mult}");
    }
}
