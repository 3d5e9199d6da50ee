//! The simulated system and one time step (docs/model.md §2-§5 put together).
//!
//! Data flow of [`System::step`]:
//! 1. half kick and drift of every dynamic particle, drift of prescribed ones (eq. 2);
//! 2. rebuild the Verlet list if some particle moved more than skin/2 (history carried);
//! 3. evaluate the law on every listed pair in parallel, each pair writing only its own
//!    force slot and history ([`crate::physics::law::evaluate_pair`], half-step velocities);
//! 4. record bond breaks in pair order (serial, only in steps where some bond broke);
//! 5. gather the pair forces per particle in a fixed order, add gravity and damping,
//!    new acceleration, final kick.
//!
//! No floating-point atomics and no order that depends on the thread count: the same
//! input gives the same bytes with 1 thread or 16.

use crate::physics::bond::BondList;
use crate::physics::damping::{local_force, Damping};
use crate::physics::integrate::{final_kick, half_kick_drift, prescribed_drift};
use crate::physics::law::{evaluate_pair, BreakMode, ContactParams};
use crate::physics::math::{Real, Vec2};
use crate::physics::neighbor::grid::GridError;
use crate::physics::neighbor::{NeighborList, PairClass, NO_BOND};
use crate::physics::particles::{Motion, Particles};
use rayon::prelude::*;
use std::time::{Duration, Instant};

/// Parameters of the dynamics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimParams {
    /// Law between two material particles.
    pub material: ContactParams,
    /// Law between a material particle and a wall particle (never bonded).
    pub wall: ContactParams,
    /// Gravity g (m/s^2), along -y in the paper.
    pub gravity: Vec2,
    /// Time step tau (s).
    pub dt: Real,
    /// Verlet skin (m).
    pub skin: Real,
}

/// Errors of the engine during a run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EngineError {
    /// The neighbour grid could not be built (non-finite or exploded positions).
    #[error(transparent)]
    Grid(#[from] GridError),
}

/// Time spent in the phases of the step (for the benchmark; never in outputs).
#[derive(Clone, Copy, Debug, Default)]
pub struct PhaseTimes {
    /// Neighbour-list rebuilds.
    pub rebuild: Duration,
    /// Everything else in `step`.
    pub other: Duration,
}

/// The whole state of a simulation.
#[derive(Clone, Debug)]
pub struct System {
    /// Particle arrays.
    pub particles: Particles,
    /// Verlet list with the pair history.
    pub neighbors: NeighborList,
    /// Bonds and their breaks.
    pub bonds: BondList,
    /// Dynamics parameters.
    pub params: SimParams,
    /// Force on i from j of each listed pair in the last evaluation (N).
    pub pair_force: Vec<Vec2>,
    /// Break event of each pair in the last evaluation (0 none, 1 tension, 2 shear).
    pub(crate) events: Vec<u8>,
    /// Steps taken.
    pub step: u64,
    /// Simulated time (s).
    pub time: Real,
    /// The strain written into break records (set by the protocol while compressing).
    pub current_strain: Real,
    /// Time spent per phase.
    pub times: PhaseTimes,
    /// alpha of the local damping (-, 0: the viscous forms through `Particles::damping`);
    /// set by [`System::set_damping`] ([`crate::physics::damping::local_force`]).
    pub local_damping: Real,
}

impl System {
    /// Builds a system, its neighbour list, and the initial accelerations f(r^0, v^0).
    pub fn new(particles: Particles, params: SimParams) -> Result<System, EngineError> {
        let reach = params.material.d_crit.max(params.wall.d_crit);
        let mut s = System {
            neighbors: NeighborList::new(params.skin, reach),
            bonds: BondList::from_pairs(particles.len(), &[]),
            particles,
            params,
            pair_force: Vec::new(),
            events: Vec::new(),
            step: 0,
            time: 0.0,
            current_strain: 0.0,
            times: PhaseTimes::default(),
            local_damping: 0.0,
        };
        s.rebuild()?;
        s.refresh_forces();
        Ok(s)
    }

    /// Bytes held by the engine's arrays: particles, pair list with history, pair forces
    /// and events, bonds.
    pub fn memory_bytes(&self) -> usize {
        self.particles.memory_bytes()
            + self.neighbors.memory_bytes()
            + self.pair_force.len() * std::mem::size_of::<Vec2>()
            + self.events.len()
            + self.bonds.memory_bytes()
    }

    /// Sets the damping coefficient c_i of every dynamic particle, and recomputes the
    /// accelerations so that the next half kick already sees the damping force of the
    /// current velocities.
    pub fn set_damping(&mut self, d: &Damping) {
        let p = &mut self.particles;
        for i in 0..p.len() {
            p.damping[i] = if p.motion[i] == Motion::Dynamic {
                d.coefficient(p.mass[i], p.radius[i], self.params.material.k_r)
            } else {
                0.0
            };
        }
        self.local_damping = d.local_alpha();
        self.refresh_forces();
    }

    /// Rebuilds the neighbour list now (history carried).
    pub fn rebuild(&mut self) -> Result<(), EngineError> {
        let t0 = Instant::now();
        let bonds = &self.bonds;
        self.neighbors.rebuild(&self.particles, |i, j| bonds.find_intact(i, j).unwrap_or(NO_BOND))?;
        let np = self.neighbors.pairs.len();
        self.pair_force.clear();
        self.pair_force.resize(np, Vec2::ZERO);
        self.events.clear();
        self.events.resize(np, 0);
        self.times.rebuild += t0.elapsed();
        Ok(())
    }

    /// Recomputes forces and accelerations at the current positions and velocities
    /// without advancing any history (used after a change made from outside: bonding,
    /// removing walls, moving the top wall).
    pub fn refresh_forces(&mut self) {
        self.evaluate(0.0, false);
    }

    /// One velocity-Verlet step of eq. (2).
    pub fn step(&mut self) -> Result<(), EngineError> {
        let t0 = Instant::now();
        let before = self.times.rebuild;
        self.begin_step()?;
        self.evaluate(self.params.dt, true);
        self.times.other += t0.elapsed() - (self.times.rebuild - before);
        Ok(())
    }

    /// The first part of [`System::step`]: half kick and drift, the neighbour-list rebuild
    /// if it is due, and the step counter and time advanced. The force evaluation of the
    /// step is left to the caller (the GPU backend takes over from here,
    /// [`crate::backend::gpu_batch`]).
    pub fn begin_step(&mut self) -> Result<(), EngineError> {
        let tau = self.params.dt;
        // Drift, fused with the rebuild criterion: the largest squared displacement since
        // the last build (max is exact and order-free, so the result is deterministic).
        let max_disp2 = {
            let p = &mut self.particles;
            let (motion, active, acc) = (&p.motion, &p.active, &p.acc);
            let refp = &self.neighbors.ref_pos;
            let have_ref = refp.len() == p.pos.len();
            p.pos
                .par_iter_mut()
                .zip(p.vel.par_iter_mut())
                .enumerate()
                .with_min_len(1024)
                .map(|(k, (r, v))| {
                    if !active[k] {
                        return 0.0;
                    }
                    match motion[k] {
                        Motion::Dynamic => half_kick_drift(r, v, acc[k], tau),
                        Motion::Prescribed => prescribed_drift(r, *v, tau),
                    }
                    if have_ref {
                        (*r - refp[k]).norm2()
                    } else {
                        Real::INFINITY
                    }
                })
                .reduce(|| 0.0, Real::max)
        };
        let half_skin = 0.5 * self.neighbors.skin;
        if self.neighbors.builds == 0 || max_disp2 > half_skin * half_skin {
            self.rebuild()?;
        }
        self.step += 1;
        self.time += tau;
        Ok(())
    }

    /// Recomputes the force of every listed pair at the current state (tau = 0: no
    /// history is advanced), leaving the particles' accelerations and contact forces as
    /// they are. Used after the pair list was set from outside ([`crate::backend::gpu_batch`]).
    pub fn recompute_pair_forces(&mut self) {
        let np = self.neighbors.pairs.len();
        self.pair_force.resize(np, Vec2::ZERO);
        self.events.resize(np, 0);
        self.eval_pairs(0.0, false);
    }

    /// Runs `n` steps.
    pub fn run(&mut self, n: u64) -> Result<(), EngineError> {
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }

    /// The law on every listed pair (in parallel, each pair writing only its own force
    /// slot, event and, with `commit`, history): `pair_force` and `events`. Returns the
    /// number of bonds that broke.
    fn eval_pairs(&mut self, tau: Real, commit: bool) -> u32 {
        let p = &self.particles;
        let prm = &self.params;
        self.neighbors
            .pairs
            .par_iter_mut()
            .zip(self.pair_force.par_iter_mut())
            .zip(self.events.par_iter_mut())
            .with_min_len(512)
            .map(|((pr, f), ev)| {
                let (i, j) = (pr.i as usize, pr.j as usize);
                let cp = if pr.class == PairClass::Material as u32 { &prm.material } else { &prm.wall };
                let mut st = pr.state;
                let o = evaluate_pair(
                    cp,
                    p.pos[i] - p.pos[j],
                    p.radius[i] + p.radius[j],
                    p.vel[i] - p.vel[j],
                    tau,
                    &mut st,
                );
                *f = o.force;
                if commit {
                    pr.state = st;
                }
                *ev = match o.broke {
                    None => 0,
                    Some(BreakMode::Tension) => 1,
                    Some(BreakMode::Shear) => 2,
                };
                u32::from(o.broke.is_some())
            })
            .sum()
    }

    /// Force evaluation: pair law, break records, gather, accelerations, and (with
    /// `commit`) the history update and the final kick.
    fn evaluate(&mut self, tau: Real, commit: bool) {
        let broke = self.eval_pairs(tau, commit);
        let p = &self.particles;
        let prm = &self.params;
        if commit && broke > 0 {
            for (k, ev) in self.events.iter().enumerate() {
                if *ev == 0 {
                    continue;
                }
                let pr = &self.neighbors.pairs[k];
                if pr.bond == NO_BOND {
                    continue;
                }
                let mode = if *ev == 1 { BreakMode::Tension } else { BreakMode::Shear };
                let mid = (p.pos[pr.i as usize] + p.pos[pr.j as usize]) * 0.5;
                self.bonds.record_break(pr.bond, mode, self.step, self.time, mid, self.current_strain);
            }
        }
        let nl = &self.neighbors;
        let pf = &self.pair_force;
        let g = prm.gravity;
        let p = &mut self.particles;
        let (motion, active, mass, inv_mass, damping) = (&p.motion, &p.active, &p.mass, &p.inv_mass, &p.damping);
        let kick = if commit { tau } else { 0.0 };
        let alpha = self.local_damping;
        p.acc
            .par_iter_mut()
            .zip(p.vel.par_iter_mut())
            .zip(p.contact_force.par_iter_mut())
            .enumerate()
            .with_min_len(512)
            .for_each(|(k, ((a, v), cf))| {
                let mut f = Vec2::ZERO;
                for q in nl.i_start[k]..nl.i_start[k + 1] {
                    f += pf[q as usize];
                }
                for &q in &nl.j_pairs[nl.j_start[k] as usize..nl.j_start[k + 1] as usize] {
                    f -= pf[q as usize];
                }
                *cf = f;
                if motion[k] == Motion::Dynamic && active[k] {
                    let total = if alpha > 0.0 {
                        let fg = f + g * mass[k];
                        fg + local_force(fg, *v, alpha)
                    } else {
                        f + g * mass[k] - *v * damping[k]
                    };
                    *a = total * inv_mass[k];
                    final_kick(v, *a, kick);
                } else {
                    *a = Vec2::ZERO;
                }
            });
    }

    /// Forms the bonds of docs/model.md §3 once: every listed pair of two bondable particles
    /// with delta > -d_crit gets a bond with xi = 0. Returns the number formed.
    ///
    /// Panics if bonds were already formed (they are formed once, never again).
    pub fn form_bonds(&mut self) -> Result<usize, EngineError> {
        assert!(self.bonds.is_empty(), "bonds are formed once");
        self.rebuild()?;
        let d_crit = self.params.material.d_crit;
        let p = &self.particles;
        let mut list = Vec::new();
        for (k, pr) in self.neighbors.pairs.iter().enumerate() {
            let (i, j) = (pr.i as usize, pr.j as usize);
            if pr.class != PairClass::Material as u32 || !p.bondable[i] || !p.bondable[j] {
                continue;
            }
            let delta = p.radius[i] + p.radius[j] - (p.pos[i] - p.pos[j]).norm();
            if delta > -d_crit {
                list.push((k, (pr.i, pr.j)));
            }
        }
        let ij: Vec<(u32, u32)> = list.iter().map(|x| x.1).collect();
        self.bonds = BondList::from_pairs(p.len(), &ij);
        for (id, (k, _)) in list.iter().enumerate() {
            let pr = &mut self.neighbors.pairs[*k];
            pr.bond = id as u32;
            pr.state.bonded = 1;
            pr.state.xi = Vec2::ZERO;
        }
        self.refresh_forces();
        Ok(list.len())
    }

    /// Removes particles from the simulation (they take part in nothing afterwards).
    pub fn deactivate(&mut self, idx: &[usize]) -> Result<(), EngineError> {
        for &i in idx {
            self.particles.active[i] = false;
        }
        self.rebuild()?;
        self.refresh_forces();
        Ok(())
    }
}
