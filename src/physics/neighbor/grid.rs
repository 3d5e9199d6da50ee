//! Uniform cell grid built by a parallel sort.
//!
//! Each active particle gets the key (cell index << 32 | particle index); the keys are
//! sorted in parallel (unique keys, so the order is the same whatever the thread count)
//! and the start of each cell is found by binary search. A particle's partners within
//! the cut-off are then in its own cell and the 8 around it (the 3 x 3 stencil,
//! [`CellGrid::for_each_near`], row by row or column by column: [`Stencil`]), because the
//! cell side is at least the largest cut-off distance.
//!
//! Where cell (0, 0) lies is the grid's [`Anchor`]: at the particles' bounding box (the
//! engine's Verlet list), or on the lattice of multiples of the cell side through the
//! coordinate origin (the validation network, whose pair order follows that lattice).

use crate::physics::math::{Real, Vec2};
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

/// The cell index in `0..n` of a point `t` cell sides from the grid's origin along one
/// axis: floor(t), clamped to [0, n - 1], NaN to 0 (so every point has a cell and the map
/// is monotone, which keeps rectangle queries exact). `n` must be at least 1.
#[inline]
pub fn clamp_cell(t: Real, n: usize) -> usize {
    if t.is_nan() || t <= 0.0 {
        0
    } else if t >= n as Real {
        n - 1
    } else {
        (t as usize).min(n - 1)
    }
}

/// Where the cells of a [`CellGrid`] lie.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Anchor {
    /// Cell (0, 0) starts at the lower-left corner of the active particles' bounding box,
    /// and a point p is in cell floor((p - origin) / h), clamped to the grid. The engine's
    /// grid, and the default.
    #[default]
    BoundingBox,
    /// The cells are the squares [k h, (k + 1) h) x [l h, (l + 1) h) of the lattice
    /// through the coordinate origin: a point p is in lattice cell (k, l) = floor(p / h)
    /// (floating-point division) whatever the other particles are, and grid cell (0, 0)
    /// is lattice cell (min k, min l) over the active particles ([`CellGrid::offset`]).
    /// For callers whose pair order must follow that lattice (the validation network of
    /// `validate::network`).
    Lattice,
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
    /// How the cells are laid (default [`Anchor::BoundingBox`]).
    pub anchor: Anchor,
    /// With [`Anchor::Lattice`], the lattice cell (k, l) of grid cell (0, 0); (0, 0)
    /// with [`Anchor::BoundingBox`].
    pub offset: (i64, i64),
    /// Particle indices sorted by cell, ascending within a cell.
    pub sorted: Vec<u32>,
    /// `sorted[cell_start[c]..cell_start[c + 1]]` are the particles of cell c = cy nx + cx.
    pub cell_start: Vec<u32>,
}

/// The lattice cell floor(v / h) of a coordinate v (m) for cells of side h (m).
#[inline]
fn lattice_cell(v: Real, h: Real) -> i64 {
    (v / h).floor() as i64
}

impl CellGrid {
    /// Bins the active particles into cells of side `cell` (m, finite and > 0, at least
    /// the largest cut-off distance the caller looks for) laid at their bounding box
    /// ([`Anchor::BoundingBox`]).
    pub fn build(pos: &[Vec2], active: &[bool], cell: Real) -> Result<CellGrid, GridError> {
        Self::build_anchored(pos, active, cell, Anchor::BoundingBox)
    }

    /// Bins the active particles (`active[i]` true; `pos` and `active` have one entry per
    /// particle, positions in m) into cells of side `cell` (m, finite and > 0) laid as
    /// `anchor` says.
    ///
    /// # Errors
    /// [`GridError::NonFinite`] for a non-finite position (of any particle, active or
    /// not), [`GridError::TooLarge`] when the active particles span more than
    /// [`MAX_CELLS`] cells.
    pub fn build_anchored(pos: &[Vec2], active: &[bool], cell: Real, anchor: Anchor) -> Result<CellGrid, GridError> {
        debug_assert!(cell > 0.0 && cell.is_finite(), "cell side {cell}");
        if let Some(bad) = pos.par_iter().position_first(|p| !p.is_finite()) {
            return Err(GridError::NonFinite(bad));
        }
        let (lo, hi) = pos.par_iter().zip(active.par_iter()).filter(|(_, &a)| a).map(|(p, _)| (*p, *p)).reduce(
            || (Vec2::new(Real::INFINITY, Real::INFINITY), Vec2::new(-Real::INFINITY, -Real::INFINITY)),
            |a, b| (Vec2::new(a.0.x.min(b.0.x), a.0.y.min(b.0.y)), Vec2::new(a.1.x.max(b.1.x), a.1.y.max(b.1.y))),
        );
        if !lo.x.is_finite() {
            // No active particle.
            return Ok(CellGrid {
                origin: Vec2::ZERO,
                cell,
                nx: 1,
                ny: 1,
                anchor,
                offset: (0, 0),
                sorted: vec![],
                cell_start: vec![0, 0],
            });
        }
        let (origin, offset, nx, ny) = match anchor {
            Anchor::BoundingBox => {
                let nxf = ((hi.x - lo.x) / cell).floor() + 1.0;
                let nyf = ((hi.y - lo.y) / cell).floor() + 1.0;
                if nxf * nyf > MAX_CELLS as Real {
                    return Err(GridError::TooLarge((nxf * nyf) as usize));
                }
                (lo, (0, 0), nxf as usize, nyf as usize)
            }
            Anchor::Lattice => {
                // floor(v / h) is monotone in v, so the particles' lattice cells lie
                // between those of the box corners.
                let (kx, ky) = (lattice_cell(lo.x, cell), lattice_cell(lo.y, cell));
                let nxw = lattice_cell(hi.x, cell) as i128 - kx as i128 + 1;
                let nyw = lattice_cell(hi.y, cell) as i128 - ky as i128 + 1;
                if nxw * nyw > MAX_CELLS as i128 {
                    return Err(GridError::TooLarge((nxw * nyw).min(usize::MAX as i128) as usize));
                }
                (Vec2::new(kx as Real * cell, ky as Real * cell), (kx, ky), nxw as usize, nyw as usize)
            }
        };
        let grid = CellGrid { origin, cell, nx, ny, anchor, offset, sorted: vec![], cell_start: vec![] };
        let mut keys: Vec<u64> = pos
            .par_iter()
            .enumerate()
            .filter(|(i, _)| active[*i])
            .map(|(i, p)| {
                let (cx, cy) = grid.cell_of(*p);
                (((cy * nx + cx) as u64) << 32) | i as u64
            })
            .collect();
        keys.par_sort_unstable();
        let ncell = nx * ny;
        let cell_start: Vec<u32> =
            (0..=ncell).into_par_iter().map(|c| keys.partition_point(|k| (k >> 32) < c as u64) as u32).collect();
        let sorted = keys.par_iter().map(|k| (*k & 0xffff_ffff) as u32).collect();
        Ok(CellGrid { sorted, cell_start, ..grid })
    }

    /// Cell coordinates (cx, cy) of a point (m), clamped to the grid: floor((p - origin)
    /// / h) with [`Anchor::BoundingBox`], floor(p / h) - offset with [`Anchor::Lattice`].
    #[inline]
    pub fn cell_of(&self, p: Vec2) -> (usize, usize) {
        match self.anchor {
            Anchor::BoundingBox => (
                clamp_cell((p.x - self.origin.x) / self.cell, self.nx),
                clamp_cell((p.y - self.origin.y) / self.cell, self.ny),
            ),
            Anchor::Lattice => {
                let axis = |v: Real, k0: i64, n: usize| {
                    lattice_cell(v, self.cell).saturating_sub(k0).clamp(0, n as i64 - 1) as usize
                };
                (axis(p.x, self.offset.0, self.nx), axis(p.y, self.offset.1, self.ny))
            }
        }
    }

    /// The particles of cell (cx, cy), ascending.
    #[inline]
    pub fn members(&self, cx: usize, cy: usize) -> &[u32] {
        let c = cy * self.nx + cx;
        &self.sorted[self.cell_start[c] as usize..self.cell_start[c + 1] as usize]
    }

    /// Calls `f(j)` for every binned particle j of the 3 x 3 cells around the cell of `p`
    /// (m; [`CellGrid::cell_of`], so a point outside the grid uses its border cell),
    /// clipped to the grid, in the order `order` says: a superset of the particles closer
    /// to p than one cell side in both x and y.
    #[inline]
    pub fn for_each_near(&self, p: Vec2, order: Stencil, mut f: impl FnMut(u32)) {
        let (cx, cy) = self.cell_of(p);
        let (gx0, gx1) = (cx.saturating_sub(1), (cx + 1).min(self.nx - 1));
        let (gy0, gy1) = (cy.saturating_sub(1), (cy + 1).min(self.ny - 1));
        match order {
            Stencil::Rows => {
                for gy in gy0..=gy1 {
                    // The cells of a row are consecutive in `sorted`.
                    let (c0, c1) = (gy * self.nx + gx0, gy * self.nx + gx1);
                    for &j in &self.sorted[self.cell_start[c0] as usize..self.cell_start[c1 + 1] as usize] {
                        f(j);
                    }
                }
            }
            Stencil::Columns => {
                for gx in gx0..=gx1 {
                    for gy in gy0..=gy1 {
                        for &j in self.members(gx, gy) {
                            f(j);
                        }
                    }
                }
            }
        }
    }
}

/// The order in which [`CellGrid::for_each_near`] visits the 3 x 3 cells around (cx, cy).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stencil {
    /// The rows cy - 1, cy, cy + 1 in turn, in each the columns cx - 1, cx, cx + 1, in
    /// each cell the particles by ascending index (a row's cells are one slice of
    /// `sorted`: the fastest order, 7 ms against 11 ms for [`Stencil::Columns`] over
    /// 250 000 particles on one thread). For
    /// callers that sort what they find (the Verlet list).
    Rows,
    /// The columns cx - 1, cx, cx + 1 in turn, in each the rows cy - 1, cy, cy + 1, in
    /// each cell the particles by ascending index: the order of the validation network's
    /// springs (`validate::network`).
    Columns,
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Every active particle is in exactly one cell, the one holding its centre.
    #[test]
    fn every_active_particle_is_binned_once() {
        let pos: Vec<Vec2> =
            (0..500).map(|k| Vec2::new((k * 37 % 101) as Real * 0.1, (k * 53 % 97) as Real * 0.1)).collect();
        let mut active = vec![true; pos.len()];
        active[3] = false;
        for anchor in [Anchor::BoundingBox, Anchor::Lattice] {
            let g = CellGrid::build_anchored(&pos, &active, 0.7, anchor).unwrap();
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
    }

    /// A NaN position is reported, not binned.
    #[test]
    fn nan_position_is_an_error() {
        let pos = vec![Vec2::new(0.0, 0.0), Vec2::new(Real::NAN, 0.0)];
        assert_eq!(CellGrid::build(&pos, &[true, true], 1.0).unwrap_err(), GridError::NonFinite(1));
        let err = CellGrid::build_anchored(&pos, &[true, true], 1.0, Anchor::Lattice).unwrap_err();
        assert_eq!(err, GridError::NonFinite(1));
    }

    /// Particles spread over more than [`MAX_CELLS`] cells are an error for both anchors.
    #[test]
    fn too_many_cells_is_an_error() {
        let pos = vec![Vec2::new(-1e6, 0.0), Vec2::new(1e6, 1e6)];
        for anchor in [Anchor::BoundingBox, Anchor::Lattice] {
            let err = CellGrid::build_anchored(&pos, &[true, true], 1.0, anchor).unwrap_err();
            assert!(matches!(err, GridError::TooLarge(_)), "{err:?}");
        }
    }

    /// Random points with the awkward cases: negative coordinates, centres on exact
    /// multiples of the cell side, duplicates and inactive particles.
    fn cloud(seed: u64, n: usize, h: Real) -> (Vec<Vec2>, Vec<bool>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let side = h * (1.0 + (n as Real).sqrt() * rng.gen_range(0.3..1.5));
        let x0 = rng.gen_range(-3.0..3.0) * side;
        let mut pos: Vec<Vec2> = Vec::with_capacity(n);
        for k in 0..n {
            let p = match k % 7 {
                0 => Vec2::new((rng.gen_range(-4..6) as Real) * h, (rng.gen_range(-4..6) as Real) * h),
                1 if k > 0 => pos[rng.gen_range(0..k)],
                _ => Vec2::new(x0 + rng.gen_range(0.0..side), rng.gen_range(-side..side)),
            };
            pos.push(p);
        }
        let active = (0..n).map(|_| rng.gen_range(0..10) != 0).collect();
        (pos, active)
    }

    /// [`CellGrid::for_each_near`] gives, for every particle, the active particles of the
    /// 3 x 3 cells around its own in the documented order ([`Stencil::Rows`]: row, column,
    /// index; [`Stencil::Columns`]: column, row, index), and they hold every active
    /// partner closer than the cell side: filtered by distance they are exactly the
    /// brute-force pairs.
    #[test]
    fn near_cells_hold_exactly_the_brute_force_pairs_in_order() {
        for seed in 0..24u64 {
            let n = [1, 2, 17, 200, 900][seed as usize % 5];
            let h = [0.7, 1.0, 0.1 + seed as Real * 0.01][seed as usize % 3];
            let (pos, active) = cloud(seed, n, h);
            for anchor in [Anchor::BoundingBox, Anchor::Lattice] {
                let g = CellGrid::build_anchored(&pos, &active, h, anchor).unwrap();
                for i in (0..n).filter(|&i| active[i]) {
                    let (cx, cy) = g.cell_of(pos[i]);
                    let stencil: Vec<((usize, usize), usize)> = (0..n)
                        .filter(|&j| active[j])
                        .map(|j| (g.cell_of(pos[j]), j))
                        .filter(|((x, y), _)| x.abs_diff(cx) <= 1 && y.abs_diff(cy) <= 1)
                        .collect();
                    for order in [Stencil::Rows, Stencil::Columns] {
                        let mut got = Vec::new();
                        g.for_each_near(pos[i], order, |j| got.push(j as usize));
                        let mut want = stencil.clone();
                        match order {
                            Stencil::Rows => want.sort_unstable_by_key(|&((x, y), j)| (y, x, j)),
                            Stencil::Columns => want.sort_unstable_by_key(|&((x, y), j)| (x, y, j)),
                        }
                        let want: Vec<usize> = want.iter().map(|w| w.1).collect();
                        assert_eq!(got, want, "seed {seed} {anchor:?} {order:?} i {i}");
                    }
                    let mut got = Vec::new();
                    g.for_each_near(pos[i], Stencil::Rows, |j| got.push(j as usize));
                    let cut = 0.999 * h;
                    let mut near: Vec<usize> = got.into_iter().filter(|&j| (pos[j] - pos[i]).norm() < cut).collect();
                    let brute: Vec<usize> = (0..n).filter(|&j| active[j] && (pos[j] - pos[i]).norm() < cut).collect();
                    near.sort_unstable();
                    assert_eq!(near, brute, "seed {seed} {anchor:?} i {i}");
                }
            }
        }
    }

    /// With [`Anchor::Lattice`] a point's cell is floor(p / h) less the offset, whatever
    /// the other particles are.
    #[test]
    fn lattice_cells_do_not_depend_on_the_other_particles() {
        for seed in 0..8u64 {
            let h = 0.3;
            let (pos, active) = cloud(100 + seed, 300, h);
            let g = CellGrid::build_anchored(&pos, &active, h, Anchor::Lattice).unwrap();
            let few: Vec<bool> = (0..pos.len()).map(|i| active[i] && i % 5 == 0).collect();
            let g_few = CellGrid::build_anchored(&pos, &few, h, Anchor::Lattice).unwrap();
            for (i, p) in pos.iter().enumerate().filter(|(i, _)| active[*i]) {
                let k = ((p.x / h).floor() as i64, (p.y / h).floor() as i64);
                let (cx, cy) = g.cell_of(*p);
                assert_eq!((cx as i64 + g.offset.0, cy as i64 + g.offset.1), k, "particle {i}");
                if few[i] {
                    let (cx, cy) = g_few.cell_of(*p);
                    assert_eq!((cx as i64 + g_few.offset.0, cy as i64 + g_few.offset.1), k, "particle {i}");
                }
            }
        }
    }

    /// [`clamp_cell`] is floor(t) clamped to [0, n - 1], NaN to 0: the same as the
    /// saturating cast (t.max(0) as usize).min(n - 1).
    #[test]
    fn clamp_cell_is_the_saturating_floor() {
        let ts = [Real::NAN, Real::NEG_INFINITY, -1.5, -0.0, 0.0, 0.3, 1.0, 2.999_999_999, 3.0, 7.5, Real::INFINITY];
        for n in [1usize, 3, 4, 10] {
            for t in ts {
                assert_eq!(clamp_cell(t, n), (t.max(0.0) as usize).min(n - 1), "t {t} n {n}");
            }
        }
    }
}
