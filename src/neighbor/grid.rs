//! Uniform cell grid built by a parallel sort.
//!
//! Each active particle gets the key (cell index << 32 | particle index); the keys are
//! sorted in parallel (unique keys, so the order is the same whatever the thread count)
//! and the start of each cell is found by binary search. A particle's partners within
//! the cut-off are then in its own cell and the 8 around it (the 3 x 3 stencil), because
//! the cell side is at least the largest cut-off distance.

use crate::math::{Real, Vec2};
use rayon::prelude::*;

/// Largest number of cells a grid may have; more means the particles have spread over an
/// absurd area (an unstable run), which is reported rather than allocated.
pub const MAX_CELLS: usize = 1 << 28;

/// Errors of the grid build.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GridError {
    /// A position is NaN or infinite.
    #[error("particle {0} has a non-finite position: the run has become unstable (time step above the bound, or stiffness too high)")]
    NonFinite(usize),
    /// The particles cover too many cells.
    #[error("particles spread over {0} grid cells (more than {MAX_CELLS}): the run has become unstable")]
    TooLarge(usize),
}

/// A cell grid over the active particles.
#[derive(Clone, Debug, Default)]
pub struct CellGrid {
    /// Lower-left corner of cell (0, 0) (m).
    pub origin: Vec2,
    /// Cell side h (m).
    pub cell: Real,
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
    /// Particle indices sorted by cell.
    pub sorted: Vec<u32>,
    /// `sorted[cell_start[c]..cell_start[c + 1]]` are the particles of cell c.
    pub cell_start: Vec<u32>,
}

impl CellGrid {
    /// Bins the active particles into cells of side `cell` (m).
    pub fn build(pos: &[Vec2], active: &[bool], cell: Real) -> Result<CellGrid, GridError> {
        if let Some(bad) = pos.par_iter().position_first(|p| !p.is_finite()) {
            return Err(GridError::NonFinite(bad));
        }
        let (lo, hi) = pos.par_iter().zip(active.par_iter()).filter(|(_, &a)| a).map(|(p, _)| (*p, *p)).reduce(
            || (Vec2::new(Real::INFINITY, Real::INFINITY), Vec2::new(-Real::INFINITY, -Real::INFINITY)),
            |a, b| (Vec2::new(a.0.x.min(b.0.x), a.0.y.min(b.0.y)), Vec2::new(a.1.x.max(b.1.x), a.1.y.max(b.1.y))),
        );
        if !lo.x.is_finite() {
            // No active particle.
            return Ok(CellGrid { origin: Vec2::ZERO, cell, nx: 1, ny: 1, sorted: vec![], cell_start: vec![0, 0] });
        }
        let nxf = ((hi.x - lo.x) / cell).floor() + 1.0;
        let nyf = ((hi.y - lo.y) / cell).floor() + 1.0;
        if nxf * nyf > MAX_CELLS as Real {
            return Err(GridError::TooLarge((nxf * nyf) as usize));
        }
        let (nx, ny) = (nxf as usize, nyf as usize);
        let origin = lo;
        let mut keys: Vec<u64> = pos
            .par_iter()
            .enumerate()
            .filter(|(i, _)| active[*i])
            .map(|(i, p)| {
                let cx = (((p.x - origin.x) / cell) as usize).min(nx - 1);
                let cy = (((p.y - origin.y) / cell) as usize).min(ny - 1);
                (((cy * nx + cx) as u64) << 32) | i as u64
            })
            .collect();
        keys.par_sort_unstable();
        let ncell = nx * ny;
        let cell_start: Vec<u32> =
            (0..=ncell).into_par_iter().map(|c| keys.partition_point(|k| (k >> 32) < c as u64) as u32).collect();
        let sorted = keys.par_iter().map(|k| (*k & 0xffff_ffff) as u32).collect();
        Ok(CellGrid { origin, cell, nx, ny, sorted, cell_start })
    }

    /// Cell coordinates (cx, cy) of a point, clamped to the grid.
    #[inline]
    pub fn cell_of(&self, p: Vec2) -> (usize, usize) {
        let cx = (((p.x - self.origin.x) / self.cell).max(0.0) as usize).min(self.nx - 1);
        let cy = (((p.y - self.origin.y) / self.cell).max(0.0) as usize).min(self.ny - 1);
        (cx, cy)
    }

    /// The particles of cell (cx, cy).
    #[inline]
    pub fn members(&self, cx: usize, cy: usize) -> &[u32] {
        let c = cy * self.nx + cx;
        &self.sorted[self.cell_start[c] as usize..self.cell_start[c + 1] as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every active particle is in exactly one cell, the one holding its centre.
    #[test]
    fn every_active_particle_is_binned_once() {
        let pos: Vec<Vec2> =
            (0..500).map(|k| Vec2::new((k * 37 % 101) as Real * 0.1, (k * 53 % 97) as Real * 0.1)).collect();
        let mut active = vec![true; pos.len()];
        active[3] = false;
        let g = CellGrid::build(&pos, &active, 0.7).unwrap();
        let mut seen = vec![0; pos.len()];
        for cy in 0..g.ny {
            for cx in 0..g.nx {
                for &i in g.members(cx, cy) {
                    seen[i as usize] += 1;
                    assert_eq!(g.cell_of(pos[i as usize]), (cx, cy));
                }
            }
        }
        for (i, s) in seen.iter().enumerate() {
            assert_eq!(*s, if i == 3 { 0 } else { 1 });
        }
    }

    /// A NaN position is reported, not binned.
    #[test]
    fn nan_position_is_an_error() {
        let pos = vec![Vec2::new(0.0, 0.0), Vec2::new(Real::NAN, 0.0)];
        assert_eq!(CellGrid::build(&pos, &[true, true], 1.0).unwrap_err(), GridError::NonFinite(1));
    }
}
