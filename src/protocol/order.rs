//! The order of the material particles in memory (`packing.particle_order`).
//!
//! The engine keeps every per-particle quantity in arrays indexed by particle, and a step
//! reads each particle's neighbours by index, so how far apart neighbours are in those
//! arrays decides how many of the reads the caches serve. Deposition
//! ([`super::deposition`]) leaves the particles in the order they were dropped: the
//! neighbours within a horizontal layer were dropped at random x, about one layer's count
//! apart in index. In a box of the paper's width a layer is ~60 particles and the caches
//! hold them; in a box 250 times wider (10^6 particles) a layer is ~16,000 particles and a
//! step costs about 1.6 times as much (docs/performance.md, "Scale (CPU)").
//!
//! [`ParticleOrder::Morton`] sorts the material particles once, after deposition and before
//! settling, along the Z-order (Morton) curve of a grid of square cells of side 2 R_max
//! counted from the deposition box's lower left corner: particles close in space end up
//! close in memory whatever the box's shape. The wall particles keep their places after
//! the material ones.
//!
//! A relabelling changes no physics: the same discs at the same centres, with the same
//! radii. What changes is the order in which each particle's pair forces are summed, i.e.
//! rounding, which the dynamics then carries (tests/particle_order.rs measures it on a
//! whole run). The default stays [`ParticleOrder::Deposition`], so every deck keeps the
//! results it had before the key existed.

use crate::physics::math::{Real, Vec2};

use crate::deck::ParticleOrder;

/// Spreads the 32 bits of `v` to the even bit places of a u64 (bit b goes to bit 2b).
fn spread_bits(v: u32) -> u64 {
    let mut x = v as u64;
    x = (x | (x << 16)) & 0x0000_FFFF_0000_FFFF;
    x = (x | (x << 8)) & 0x00FF_00FF_00FF_00FF;
    x = (x | (x << 4)) & 0x0F0F_0F0F_0F0F_0F0F;
    x = (x | (x << 2)) & 0x3333_3333_3333_3333;
    x = (x | (x << 1)) & 0x5555_5555_5555_5555;
    x
}

/// Morton (Z-order) key of cell (`cx`, `cy`): bit b of `cx` at bit 2b, bit b of `cy` at
/// bit 2b + 1. Cells sorted by key visit the grid in nested Z shapes: cells (0,0), (1,0),
/// (0,1), (1,1), then (2,0), (3,0), (2,1), (3,1), ...
pub fn morton_key(cx: u32, cy: u32) -> u64 {
    spread_bits(cx) | (spread_bits(cy) << 1)
}

/// Cell index of coordinate `t` (m) on an axis starting at `t0` (m) with cells of side
/// `cell` (m): floor((t - t0) / cell), clamped to [0, u32::MAX].
fn cell_of(t: Real, t0: Real, cell: Real) -> u32 {
    let c = ((t - t0) / cell).floor();
    if c <= 0.0 {
        0
    } else if c >= u32::MAX as Real {
        u32::MAX
    } else {
        c as u32
    }
}

/// The permutation that sorts `centres` by the Morton key of their cell (square cells of
/// side `cell`, m, counted from `origin`, m); centres in the same cell keep their order
/// (a stable sort), so the result depends on the centres alone. `perm[k]` is the index of
/// the centre that goes to place k.
///
/// # Panics
/// When `cell` is not finite and > 0 (the caller passes 2 R_max of a validated deck).
pub fn morton_permutation(centres: &[Vec2], origin: Vec2, cell: Real) -> Vec<usize> {
    assert!(cell.is_finite() && cell > 0.0, "morton_permutation: cell side {cell} m must be finite and > 0");
    let keys: Vec<u64> =
        centres.iter().map(|c| morton_key(cell_of(c.x, origin.x, cell), cell_of(c.y, origin.y, cell))).collect();
    let mut perm: Vec<usize> = (0..centres.len()).collect();
    perm.sort_by_key(|&k| keys[k]);
    perm
}

/// `values` in the order of `perm` (`out[k] = values[perm[k]]`).
pub fn permuted<T: Copy>(values: &[T], perm: &[usize]) -> Vec<T> {
    perm.iter().map(|&k| values[k]).collect()
}

/// The material particles' radii and centres (m) in the order `order` asks for, the
/// Morton cells of side 2 `r_max` (m) counted from `origin` (m), the deposition box's lower
/// left corner. [`ParticleOrder::Deposition`] returns them as they are.
pub fn reorder(
    order: ParticleOrder,
    radii: Vec<Real>,
    centres: Vec<Vec2>,
    origin: Vec2,
    r_max: Real,
) -> (Vec<Real>, Vec<Vec2>) {
    match order {
        ParticleOrder::Deposition => (radii, centres),
        ParticleOrder::Morton => {
            let perm = morton_permutation(&centres, origin, 2.0 * r_max);
            (permuted(&radii, &perm), permuted(&centres, &perm))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Z curve's first cells, and the bits of a large pair placed by hand.
    #[test]
    fn morton_keys_interleave_the_bits() {
        let first: Vec<u64> = [(0, 0), (1, 0), (0, 1), (1, 1), (2, 0), (3, 0), (2, 1), (3, 1), (0, 2)]
            .iter()
            .map(|&(x, y)| morton_key(x, y))
            .collect();
        assert_eq!(first, vec![0, 1, 2, 3, 4, 5, 6, 7, 8]);
        // cx = 0b101 -> bits 0 and 4; cy = 0b11 -> bits 1 and 3.
        assert_eq!(morton_key(0b101, 0b11), 0b11011);
        assert_eq!(morton_key(u32::MAX, 0), 0x5555_5555_5555_5555);
        assert_eq!(morton_key(0, u32::MAX), 0xAAAA_AAAA_AAAA_AAAA);
    }

    /// Coordinates below the origin go to cell 0, far beyond it to the last cell.
    #[test]
    fn cells_are_clamped() {
        assert_eq!(cell_of(-1.0, 0.0, 0.5), 0);
        assert_eq!(cell_of(0.74, 0.0, 0.5), 1);
        assert_eq!(cell_of(1e300, 0.0, 0.5), u32::MAX);
    }

    /// A permutation of every index, stable within a cell, sorted by cell key.
    #[test]
    fn permutation_sorts_by_cell_and_keeps_ties_in_order() {
        let c = |x, y| Vec2::new(x, y);
        // cells of side 1: (1,1) key 3, (0,0) key 0, (1,0) key 1, (0,0) key 0, (0,1) key 2
        let centres = [c(1.5, 1.5), c(0.2, 0.3), c(1.1, 0.9), c(0.7, 0.1), c(0.5, 1.2)];
        let perm = morton_permutation(&centres, Vec2::ZERO, 1.0);
        assert_eq!(perm, vec![1, 3, 2, 4, 0]);
        let vals = permuted(&[10, 11, 12, 13, 14], &perm);
        assert_eq!(vals, vec![11, 13, 12, 14, 10]);
    }

    /// Deposition order is the identity; Morton moves radius and centre together.
    #[test]
    fn reorder_moves_each_radius_with_its_centre() {
        let radii = vec![1.0, 2.0, 3.0];
        let centres = vec![Vec2::new(9.0, 9.0), Vec2::new(0.5, 0.5), Vec2::new(5.0, 0.5)];
        let (r, c) = reorder(ParticleOrder::Deposition, radii.clone(), centres.clone(), Vec2::ZERO, 1.0);
        assert_eq!((r, c), (radii.clone(), centres.clone()));
        let (r, c) = reorder(ParticleOrder::Morton, radii, centres, Vec2::ZERO, 1.0);
        assert_eq!(r, vec![2.0, 3.0, 1.0]);
        assert_eq!(c, vec![Vec2::new(0.5, 0.5), Vec2::new(5.0, 0.5), Vec2::new(9.0, 9.0)]);
    }

    /// Locality, the point of the order: on a wide strip of random points, the mean index
    /// distance between points less than one cell apart falls by more than 10x.
    #[test]
    fn morton_order_brings_neighbours_close_in_index() {
        use rand::Rng;
        let mut rng = crate::protocol::generate::sample_rng(5);
        // 20,000 points on a 400 x 10 strip, in random order.
        let pts: Vec<Vec2> =
            (0..20_000).map(|_| Vec2::new(400.0 * rng.gen::<Real>(), 10.0 * rng.gen::<Real>())).collect();
        let mean_gap = |p: &[Vec2]| {
            let g = close_pairs(p, 0.3);
            g.iter().map(|&(i, j)| i.abs_diff(j) as f64).sum::<f64>() / g.len() as f64
        };
        let before = mean_gap(&pts);
        let sorted = permuted(&pts, &morton_permutation(&pts, Vec2::ZERO, 1.0));
        let after = mean_gap(&sorted);
        assert!(after * 10.0 < before, "mean index gap of close pairs: {before} before, {after} after");
    }

    /// Index pairs i < j of points closer than `d` (a brute-force reference, sorted by x).
    fn close_pairs(p: &[Vec2], d: Real) -> Vec<(usize, usize)> {
        let mut by_x: Vec<usize> = (0..p.len()).collect();
        by_x.sort_by(|&a, &b| p[a].x.total_cmp(&p[b].x));
        let mut out = Vec::new();
        for (k, &i) in by_x.iter().enumerate() {
            for &j in &by_x[k + 1..] {
                if p[j].x - p[i].x >= d {
                    break;
                }
                if (p[j] - p[i]).norm() < d {
                    out.push((i.min(j), i.max(j)));
                }
            }
        }
        out
    }
}
