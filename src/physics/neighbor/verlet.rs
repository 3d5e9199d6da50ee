//! Verlet half pair list with a skin and carried history.
//!
//! A pair (i, j), i < j, is listed when |r_i - r_j| < R_i + R_j + reach + skin, with
//! `reach` the bond length d_crit (the farthest a bonded pair can be) and `skin` the
//! Verlet skin. Between builds a pair's distance changes by at most twice the largest
//! displacement, so the list stays complete while no particle has moved more than
//! skin/2 since the build ([`NeighborList::needs_rebuild`]). Pairs of two wall particles
//! (neither dynamic nor bondable) are never listed.
//!
//! The list is ordered by i, then j, which makes a run independent of the thread count,
//! and gives each particle the contiguous range of pairs where it is i
//! (`i_start`) and a list of the pairs where it is j (`j_pairs`), so forces are gathered
//! per particle in a fixed order without atomics.

use super::grid::{CellGrid, GridError, Stencil};
use crate::physics::law::PairState;
use crate::physics::math::{Real, Vec2};
use crate::physics::particles::{Motion, Particles};
use rayon::prelude::*;

/// Marks a pair that has no bond in [`crate::physics::bond::BondList`].
pub const NO_BOND: u32 = u32::MAX;

/// Which parameter set a pair uses.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PairClass {
    /// Two material (bondable) particles: the material law.
    Material = 0,
    /// A material particle and a wall particle: the unbonded law with the wall friction.
    Wall = 1,
}

/// One listed pair with its history.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pair {
    /// First particle (i < j).
    pub i: u32,
    /// Second particle.
    pub j: u32,
    /// Index of the pair's bond in the bond list, or [`NO_BOND`].
    pub bond: u32,
    /// [`PairClass`] as u32.
    pub class: u32,
    /// Tangential spring and bond state, carried across rebuilds.
    pub state: PairState,
}

/// The Verlet list.
#[derive(Clone, Debug, Default)]
pub struct NeighborList {
    /// Listed pairs, ordered by (i, j).
    pub pairs: Vec<Pair>,
    /// Pairs with first particle p are `pairs[i_start[p]..i_start[p + 1]]`.
    pub i_start: Vec<u32>,
    /// Pairs with second particle p are `j_pairs[j_start[p]..j_start[p + 1]]` (pair indices).
    pub j_start: Vec<u32>,
    /// See `j_start`.
    pub j_pairs: Vec<u32>,
    /// Positions at the last build (m).
    pub ref_pos: Vec<Vec2>,
    /// Verlet skin (m).
    pub skin: Real,
    /// Interaction reach beyond touching (m): the bond length d_crit.
    pub reach: Real,
    /// Number of builds so far.
    pub builds: u64,
    /// Intact bonds that were not found in the previous list at a rebuild (must stay 0:
    /// counted so that a broken invariant is visible, not silently repaired).
    pub lost_bonds: u64,
}

impl NeighborList {
    /// An empty list with the given skin and reach (m).
    pub fn new(skin: Real, reach: Real) -> Self {
        NeighborList { skin, reach, ..Default::default() }
    }

    /// Squared largest displacement since the last build (m^2) over active particles.
    pub fn max_displacement2(&self, p: &Particles) -> Real {
        if self.ref_pos.len() != p.len() {
            return Real::INFINITY;
        }
        p.pos
            .par_iter()
            .zip(self.ref_pos.par_iter())
            .zip(p.active.par_iter())
            .with_min_len(1024)
            .map(|((a, b), &act)| if act { (*a - *b).norm2() } else { 0.0 })
            .reduce(|| 0.0, Real::max)
    }

    /// True when some particle has moved more than skin/2 since the last build, or the
    /// list has never been built.
    pub fn needs_rebuild(&self, p: &Particles) -> bool {
        self.builds == 0 || self.max_displacement2(p) > 0.25 * self.skin * self.skin
    }

    /// Bytes held by the list (pairs with history, gather indices, build positions).
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        self.pairs.len() * size_of::<Pair>()
            + (self.i_start.len() + self.j_start.len() + self.j_pairs.len()) * size_of::<u32>()
            + self.ref_pos.len() * size_of::<Vec2>()
    }

    /// Cell side used by the grid: 2 R_max + reach + skin (m).
    pub fn cell_side(&self, p: &Particles) -> Real {
        2.0 * p.max_radius() + self.reach + self.skin
    }

    /// Rebuilds the list from the current positions, carrying over the history of every
    /// pair that was listed before. `bond_of(i, j)` gives the bond id of a pair (for pairs
    /// that are new to the list); it returns the id of an *intact* bond, else [`NO_BOND`].
    pub fn rebuild(&mut self, p: &Particles, bond_of: impl Fn(u32, u32) -> u32 + Sync) -> Result<(), GridError> {
        let n = p.len();
        let grid = CellGrid::build(&p.pos, &p.active, self.cell_side(p))?;
        let reach_skin = self.reach + self.skin;
        let is_wall = |k: usize| p.motion[k] != Motion::Dynamic && !p.bondable[k];
        // Candidates per particle, j > i, sorted by j.
        let per_i: Vec<Vec<u32>> = (0..n)
            .into_par_iter()
            .with_min_len(256)
            .map(|i| {
                let mut js = Vec::new();
                if !p.active[i] {
                    return js;
                }
                let ri = p.pos[i];
                let wi = is_wall(i);
                grid.for_each_near(ri, Stencil::Rows, |j| {
                    let ju = j as usize;
                    if ju <= i || (wi && is_wall(ju)) {
                        return;
                    }
                    let cut = p.radius[i] + p.radius[ju] + reach_skin;
                    if (p.pos[ju] - ri).norm2() < cut * cut {
                        js.push(j);
                    }
                });
                js.sort_unstable();
                js
            })
            .collect();

        let total: usize = per_i.iter().map(Vec::len).sum();

        let old = std::mem::take(&mut self.pairs);
        let old_start = std::mem::take(&mut self.i_start);
        let mut pairs: Vec<Pair> = Vec::with_capacity(total);
        for (i, js) in per_i.iter().enumerate() {
            for &j in js {
                let class = if p.bondable[i] && p.bondable[j as usize] { PairClass::Material } else { PairClass::Wall };
                pairs.push(Pair { i: i as u32, j, bond: NO_BOND, class: class as u32, state: PairState::default() });
            }
        }
        let lost: u64 = pairs
            .par_iter_mut()
            .with_min_len(1024)
            .map(|pr| {
                let (i, j) = (pr.i as usize, pr.j);
                if i + 1 < old_start.len() {
                    let range = &old[old_start[i] as usize..old_start[i + 1] as usize];
                    if let Ok(k) = range.binary_search_by_key(&j, |q| q.j) {
                        pr.bond = range[k].bond;
                        pr.state = range[k].state;
                        return 0;
                    }
                }
                // A pair new to the list. If it holds an intact bond, that bond's history
                // was lost: it cannot happen (an intact bond never leaves the cut-off),
                // so it is counted in `lost_bonds`, never hidden.
                pr.bond = bond_of(pr.i, j);
                if pr.bond != NO_BOND {
                    pr.state.bonded = 1;
                    1
                } else {
                    0
                }
            })
            .sum();
        self.lost_bonds += lost;

        self.set_pairs(pairs, n);
        self.ref_pos.clone_from(&p.pos);
        self.builds += 1;
        Ok(())
    }

    /// The full (both directions) lists of the half list: for each of the particles the
    /// list was built for (`i_start.len() - 1` of them), its neighbours by ascending
    /// index, each with the index in [`NeighborList::pairs`] of the pair it is in. The
    /// order is the one the GPU batch's slots use (`backend::batch`), and the CPU's gather
    /// order: the pairs where the particle is j, then those where it is i.
    pub fn full_lists(&self) -> Vec<Vec<(u32, usize)>> {
        let n = self.i_start.len().saturating_sub(1);
        let mut lists: Vec<Vec<(u32, usize)>> = vec![Vec::new(); n];
        for (p, list) in lists.iter_mut().enumerate() {
            for &q in &self.j_pairs[self.j_start[p] as usize..self.j_start[p + 1] as usize] {
                list.push((self.pairs[q as usize].i, q as usize));
            }
            for q in self.i_start[p] as usize..self.i_start[p + 1] as usize {
                list.push((self.pairs[q].j, q));
            }
            debug_assert!(list.windows(2).all(|w| w[0].0 < w[1].0));
        }
        lists
    }

    /// Replaces the pairs by `pairs` (ordered by (i, j), i < j, history included) for `n`
    /// particles and computes the gather indices. Positions at build and the build count
    /// are left to the caller.
    pub fn set_pairs(&mut self, pairs: Vec<Pair>, n: usize) {
        debug_assert!(pairs.windows(2).all(|w| (w[0].i, w[0].j) < (w[1].i, w[1].j)));
        let mut i_start = vec![0u32; n + 1];
        for pr in &pairs {
            i_start[pr.i as usize + 1] += 1;
        }
        for k in 0..n {
            i_start[k + 1] += i_start[k];
        }
        // Second-particle lists by counting sort (pair order preserved within a particle).
        let mut j_count = vec![0u32; n + 1];
        for pr in &pairs {
            j_count[pr.j as usize + 1] += 1;
        }
        for k in 0..n {
            j_count[k + 1] += j_count[k];
        }
        let j_start = j_count.clone();
        let mut fill = j_count;
        let mut j_pairs = vec![0u32; pairs.len()];
        for (k, pr) in pairs.iter().enumerate() {
            let slot = &mut fill[pr.j as usize];
            j_pairs[*slot as usize] = k as u32;
            *slot += 1;
        }

        self.pairs = pairs;
        self.i_start = i_start;
        self.j_start = j_start;
        self.j_pairs = j_pairs;
    }
}
