//! The bond list (docs/model.md §3.4): bonds are created once, after packing, and only ever
//! break afterwards.
//!
//! A bond is formed for every pair of bondable (material) particles with
//! delta > -d_crit at that moment; its spring xi starts at zero and its normal force
//! follows the bonded law from the current delta (no separate rest length). Each bond
//! keeps its particles, its state and, once broken, the step and mode of the break; the
//! pair list stores the bond's id, so the bond of a pair is found in O(1).

use crate::physics::law::BreakMode;
use crate::physics::math::{Real, Vec2};
use serde::Serialize;

/// State of one bond.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum BondState {
    /// Holding.
    Intact,
    /// Broken in tension (delta <= -d_crit).
    Tension,
    /// Broken in shear (|xi| >= d_crit).
    Shear,
}

/// One bond between particles i < j.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bond {
    /// First particle.
    pub i: u32,
    /// Second particle.
    pub j: u32,
    /// Current state.
    pub state: BondState,
    /// Step of the break (u64::MAX while intact).
    pub broken_step: u64,
}

/// A recorded break: step, time, pair, mode and where (the midpoint of the centres).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BreakRecord {
    /// Step number at which the bond broke.
    pub step: u64,
    /// Simulated time (s).
    pub time_s: Real,
    /// First particle.
    pub i: u32,
    /// Second particle.
    pub j: u32,
    /// Tension or shear.
    pub mode: BreakMode,
    /// Midpoint x of the two centres (m).
    pub x_m: Real,
    /// Midpoint y of the two centres (m).
    pub y_m: Real,
    /// Strain eps_yy at the break (0 before compression starts).
    pub eps_yy: Real,
}

/// All bonds, with per-particle adjacency for look-ups by pair.
#[derive(Clone, Debug, Default)]
pub struct BondList {
    /// The bonds, in creation order (pair-list order at formation).
    pub bonds: Vec<Bond>,
    /// Every break so far, in the order they happened (step, then pair order).
    pub breaks: Vec<BreakRecord>,
    /// `adj[adj_start[p]..adj_start[p + 1]]` are the bond ids of particle p.
    adj_start: Vec<u32>,
    adj: Vec<u32>,
    /// Bonds broken in tension.
    pub broken_tension: usize,
    /// Bonds broken in shear.
    pub broken_shear: usize,
}

impl BondList {
    /// Builds the list from (i, j) pairs (i < j) for `n` particles.
    pub fn from_pairs(n: usize, pairs: &[(u32, u32)]) -> Self {
        let bonds: Vec<Bond> =
            pairs.iter().map(|&(i, j)| Bond { i, j, state: BondState::Intact, broken_step: u64::MAX }).collect();
        let mut count = vec![0u32; n + 1];
        for b in &bonds {
            count[b.i as usize + 1] += 1;
            count[b.j as usize + 1] += 1;
        }
        for k in 0..n {
            count[k + 1] += count[k];
        }
        let adj_start = count.clone();
        let mut fill = count;
        let mut adj = vec![0u32; 2 * bonds.len()];
        for (id, b) in bonds.iter().enumerate() {
            for p in [b.i, b.j] {
                adj[fill[p as usize] as usize] = id as u32;
                fill[p as usize] += 1;
            }
        }
        BondList { bonds, breaks: Vec::new(), adj_start, adj, broken_tension: 0, broken_shear: 0 }
    }

    /// Rebuilds a list from its bonds (with their states) and break records, as saved in a
    /// checkpoint: the per-particle index and the counts are derived again.
    pub fn restore(n: usize, bonds: Vec<Bond>, breaks: Vec<BreakRecord>) -> Self {
        let pairs: Vec<(u32, u32)> = bonds.iter().map(|b| (b.i, b.j)).collect();
        let mut list = BondList::from_pairs(n, &pairs);
        list.broken_tension = bonds.iter().filter(|b| b.state == BondState::Tension).count();
        list.broken_shear = bonds.iter().filter(|b| b.state == BondState::Shear).count();
        list.bonds = bonds;
        list.breaks = breaks;
        list
    }

    /// Number of bonds ever formed.
    pub fn len(&self) -> usize {
        self.bonds.len()
    }

    /// True when no bond was formed.
    pub fn is_empty(&self) -> bool {
        self.bonds.is_empty()
    }

    /// Bytes held by the bonds, their per-particle index and the break records.
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        self.bonds.len() * size_of::<Bond>()
            + (self.adj_start.len() + self.adj.len()) * size_of::<u32>()
            + self.breaks.len() * size_of::<BreakRecord>()
    }

    /// Number of intact bonds.
    pub fn intact(&self) -> usize {
        self.bonds.len() - self.broken_tension - self.broken_shear
    }

    /// The id of the bond between i and j, if any (intact or broken), in O(bonds of i).
    pub fn find(&self, i: u32, j: u32) -> Option<u32> {
        let (a, b) = if i < j { (i, j) } else { (j, i) };
        if a as usize + 1 >= self.adj_start.len() {
            return None;
        }
        let r = &self.adj[self.adj_start[a as usize] as usize..self.adj_start[a as usize + 1] as usize];
        r.iter().copied().find(|&id| self.bonds[id as usize].j == b && self.bonds[id as usize].i == a)
    }

    /// The id of the *intact* bond between i and j, if any.
    pub fn find_intact(&self, i: u32, j: u32) -> Option<u32> {
        self.find(i, j).filter(|&id| self.bonds[id as usize].state == BondState::Intact)
    }

    /// Records the break of bond `id` (idempotent: a broken bond stays as it broke).
    pub fn record_break(&mut self, id: u32, mode: BreakMode, step: u64, time_s: Real, mid: Vec2, eps_yy: Real) {
        let b = &mut self.bonds[id as usize];
        if b.state != BondState::Intact {
            return;
        }
        b.state = match mode {
            BreakMode::Tension => BondState::Tension,
            BreakMode::Shear => BondState::Shear,
        };
        b.broken_step = step;
        match mode {
            BreakMode::Tension => self.broken_tension += 1,
            BreakMode::Shear => self.broken_shear += 1,
        }
        self.breaks.push(BreakRecord { step, time_s, i: b.i, j: b.j, mode, x_m: mid.x, y_m: mid.y, eps_yy });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Look-up by pair in either order, and break bookkeeping by mode.
    #[test]
    fn find_and_break() {
        let mut b = BondList::from_pairs(4, &[(0, 1), (1, 2), (0, 3)]);
        assert_eq!(b.find(1, 0), Some(0));
        assert_eq!(b.find(2, 1), Some(1));
        assert_eq!(b.find(2, 3), None);
        b.record_break(1, BreakMode::Shear, 7, 1e-9, Vec2::ZERO, 0.0);
        b.record_break(1, BreakMode::Tension, 8, 1e-9, Vec2::ZERO, 0.0);
        assert_eq!((b.intact(), b.broken_shear, b.broken_tension), (2, 1, 0));
        assert_eq!(b.find_intact(1, 2), None);
        assert_eq!(b.breaks.len(), 1);
    }
}
