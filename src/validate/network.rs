//! The linearised spring network of a sample, for the time-step cases of the cross-code
//! validation: the candidate pairs from a cell grid and the largest angular frequency of
//! the network by power iteration (the dense form for a few particles is
//! `engine::max_angular_frequency`).

use crate::physics::math::{Real, Vec2};
use crate::physics::neighbor::grid::{Anchor, CellGrid, GridError, Stencil};

/// A spring between particles i < j: the symmetric 2 x 2 stiffness block [xx, xy, yy]
/// (N/m, or a unit block times the `k` of [`max_angular_frequency`]).
pub type Spring = (usize, usize, [Real; 3]);

/// Pairs (i, j), i < j, at most one cell apart on the lattice of cells 2 R_max + 1 nm
/// wide through the coordinate origin (every pair that can touch; positions and `r_max`
/// in m), leaving out pairs of two fixed particles (`free[i]` false for both); in the
/// order i ascending, then the 3 x 3 neighbour cells (dx, dy from -1), then j ascending
/// ([`CellGrid::for_each_near`] with [`Stencil::Columns`] on an [`Anchor::Lattice`]
/// grid). `f(i, j)` is called for each. The order fixes the rounding of the spring sums,
/// so it is part of the result.
///
/// # Errors
/// A non-finite position, or particles spread over more than
/// [`crate::physics::neighbor::grid::MAX_CELLS`] cells.
pub fn for_each_near_pair(
    pos: &[Vec2],
    r_max: Real,
    free: &[bool],
    mut f: impl FnMut(usize, usize),
) -> Result<(), GridError> {
    let cell = 2.0 * r_max + 1e-9;
    let grid = CellGrid::build_anchored(pos, &vec![true; pos.len()], cell, Anchor::Lattice)?;
    for (i, p) in pos.iter().enumerate() {
        grid.for_each_near(*p, Stencil::Columns, |j| {
            let j = j as usize;
            if j > i && (free[i] || free[j]) {
                f(i, j);
            }
        });
    }
    Ok(())
}

/// Largest angular frequency omega_max (rad/s) of the network: sqrt of the largest
/// eigenvalue of M^-1/2 K M^-1/2 over the 2 n degrees of freedom, fixed particles
/// (`free[i]` false) held at zero, K assembled from `springs` times `k`, by power
/// iteration from a fixed start vector until the Rayleigh quotient changes by at most
/// `rel_tol` (or `max_iter` iterations). Velocity Verlet is stable for omega_max tau < 2.
pub fn max_angular_frequency(
    free: &[bool],
    mass: &[Real],
    springs: &[Spring],
    k: Real,
    max_iter: usize,
    rel_tol: Real,
) -> Real {
    let n = free.len();
    let s: Vec<Real> = (0..n).map(|i| if free[i] { 1.0 / mass[i].sqrt() } else { 0.0 }).collect();
    let apply = |x: &[Real]| -> Vec<Real> {
        let mut y = vec![0.0; 2 * n];
        for &(i, j, b) in springs {
            let d = [x[2 * i] * s[i] - x[2 * j] * s[j], x[2 * i + 1] * s[i] - x[2 * j + 1] * s[j]];
            let f = [k * (b[0] * d[0] + b[1] * d[1]), k * (b[1] * d[0] + b[2] * d[1])];
            y[2 * i] += f[0] * s[i];
            y[2 * i + 1] += f[1] * s[i];
            y[2 * j] -= f[0] * s[j];
            y[2 * j + 1] -= f[1] * s[j];
        }
        y
    };
    let mut x: Vec<Real> =
        (0..2 * n).map(|q| if free[q / 2] { 1.0 + 0.37 * ((q * 7919) % 13) as Real } else { 0.0 }).collect();
    let mut lambda = 0.0;
    for _ in 0..max_iter {
        let norm = x.iter().map(|v| v * v).sum::<Real>().sqrt();
        if norm == 0.0 {
            return 0.0;
        }
        x.iter_mut().for_each(|v| *v /= norm);
        let y = apply(&x);
        let l: Real = x.iter().zip(&y).map(|(a, b)| a * b).sum();
        let done = (l - lambda).abs() <= rel_tol * l.abs();
        lambda = l;
        x = y;
        if done {
            break;
        }
    }
    lambda.max(0.0).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A free particle of mass m between two fixed ones along x, springs k each: the
    /// x mode has omega = sqrt(2 k / m) (the y mode has none).
    #[test]
    fn one_free_particle_between_two_walls() {
        let pos = [Vec2::new(0.0, 0.0), Vec2::new(2.0, 0.0), Vec2::new(4.0, 0.0)];
        let free = [false, true, false];
        let mut springs = Vec::new();
        for_each_near_pair(&pos, 1.0, &free, |i, j| springs.push((i, j, [1.0, 0.0, 0.0]))).unwrap();
        assert_eq!(springs.iter().map(|s| (s.0, s.1)).collect::<Vec<_>>(), vec![(0, 1), (1, 2)]);
        let (k, m) = (3.0, 2.0);
        let w = max_angular_frequency(&free, &[m, m, m], &springs, k, 100, 1e-14);
        assert!((w - (2.0 * k / m).sqrt()).abs() <= 1e-12, "{w}");
    }
}
