//! The stress and force measures of a system's state (docs/model.md §7): the force a
//! wall group carries ([`group_force`], whose y component over w t is the wall stress of
//! the curve), the Potyondy & Cundall average stress of the material ([`pc_stress_sum`],
//! [`material_stress`]) and the raw pair virial the YADE comparison reads
//! ([`pair_virial`]). Pure functions of the state: the compression's records
//! (`protocol::LoadingPhase::record`), the validation and the tests call them;
//! the GPU computes the same sums on the device (kernels/reduce.cuh, another order of
//! addition: equal to rounding).

use crate::physics::math::{Real, Tensor2, Vec2};
use crate::physics::particles::Group;
use crate::physics::system::System;

/// Sum of the contact and bond forces on the active particles of a group (N).
pub fn group_force(sys: &System, g: Group) -> Vec2 {
    let p = &sys.particles;
    let mut s = Vec2::ZERO;
    for i in 0..p.len() {
        if p.group[i] == g && p.active[i] {
            s += p.contact_force[i];
        }
    }
    s
}

/// The Potyondy & Cundall sum S = -sum_p sum_c sym[(x^c - x^p) (x) f^c] over the
/// particles p selected by `include` (docs/model.md §7), in N m; the average stress is
/// S / V. LoadingPhase is positive. The contact point x^c is the middle of the overlap
/// (or gap) on the line of centres: x^c = r_i - (R_i - delta/2) n_ij.
pub fn pc_stress_sum(sys: &System, include: impl Fn(usize) -> bool) -> Tensor2 {
    let p = &sys.particles;
    let mut s = Tensor2::default();
    for (k, pr) in sys.neighbors.pairs.iter().enumerate() {
        let f = sys.pair_force[k];
        if f == Vec2::ZERO {
            continue;
        }
        let (i, j) = (pr.i as usize, pr.j as usize);
        let (ii, ij) = (include(i), include(j));
        if !ii && !ij {
            continue;
        }
        let d = p.pos[i] - p.pos[j];
        let dist = d.norm();
        let n = d / dist;
        let delta = p.radius[i] + p.radius[j] - dist;
        let mut branch = Vec2::ZERO; // sum over included ends of -(x^c - x^p), paired with f on i
        if ii {
            branch += n * (p.radius[i] - 0.5 * delta);
        }
        if ij {
            branch += n * (p.radius[j] - 0.5 * delta);
        }
        s = s + Tensor2::outer(branch, f);
    }
    s.sym()
}

/// The P&C average stress (Pa) of the active material particles for a volume V (m^3).
pub fn material_stress(sys: &System, volume: Real) -> Tensor2 {
    let p = &sys.particles;
    pc_stress_sum(sys, |i| p.group[i] == Group::Material && p.active[i]).scale(1.0 / volume)
}

/// The raw virial sum_pairs f_ij (x) (r_i - r_j) over every listed pair, walls
/// included (N m): what YADE's `getStress(1.0)` returns, with the opposite sign.
pub fn pair_virial(sys: &System) -> Tensor2 {
    let p = &sys.particles;
    let mut s = Tensor2::default();
    for (k, pr) in sys.neighbors.pairs.iter().enumerate() {
        let f = sys.pair_force[k];
        if f != Vec2::ZERO {
            s = s + Tensor2::outer(f, p.pos[pr.i as usize] - p.pos[pr.j as usize]);
        }
    }
    s
}
