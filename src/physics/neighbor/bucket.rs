//! A uniform grid that grows one point at a time, for searches interleaved with insertions.
//!
//! [`super::CellGrid`] bins a whole set of particles at once (a parallel sort); the
//! drop-and-roll deposition (`protocol::deposition`) instead places one disc, queries its
//! neighbourhood to place the next, and so on, so its grid takes one insertion at a time:
//! each cell is a bucket of indices in insertion order, over a fixed region. The region
//! and the cell side are set when the grid is made; the cell map is the multiplication
//! by 1 / h (not the division of [`super::CellGrid`]: the deposition's results are bit
//! for bit those of this map), clamped with [`super::grid::clamp_cell`], so a point
//! outside the region goes into a border cell and every rectangle query stays exact.

use super::grid::clamp_cell;
use crate::physics::math::{Real, Vec2};
use std::ops::RangeInclusive;

/// Uniform bucket grid of point indices over a fixed region.
#[derive(Clone, Debug)]
pub struct BucketGrid {
    /// Lower-left corner of cell (0, 0) (m).
    origin: Vec2,
    /// Cell side h (m) and its inverse (1/m).
    h: Real,
    inv_h: Real,
    /// Cells along x (columns) and y (rows).
    nx: usize,
    ny: usize,
    /// Cell (col, row) holds the points that map to it, in insertion order; index
    /// row nx + col.
    cells: Vec<Vec<u32>>,
    /// Per column: 1 + the highest non-empty row, 0 when the column is empty.
    col_top: Vec<usize>,
}

impl BucketGrid {
    /// An empty grid over the rectangle [lo, hi] (m) with cells of side at least `h_min`
    /// (m, > 0): h_min doubled until the region holds at most max(4 `n_points`, 65536)
    /// cells (`n_points`: how many points will be inserted, about), so that a wide, sparse
    /// region does not allocate a cell per h_min square.
    pub fn new(lo: Vec2, hi: Vec2, h_min: Real, n_points: usize) -> BucketGrid {
        let cap = (4 * n_points).max(1 << 16) as Real;
        let count = |h: Real| {
            let nx = ((hi.x - lo.x) / h).ceil().max(1.0);
            let ny = ((hi.y - lo.y) / h).ceil().max(1.0);
            (nx, ny)
        };
        let mut h = h_min;
        let (mut nx, mut ny) = count(h);
        while nx * ny > cap && h.is_finite() {
            h *= 2.0;
            (nx, ny) = count(h);
        }
        let (nx, ny) = (nx as usize, ny as usize);
        BucketGrid { origin: lo, h, inv_h: 1.0 / h, nx, ny, cells: vec![Vec::new(); nx * ny], col_top: vec![0; nx] }
    }

    /// Cell side h (m): at least the `h_min` given to [`BucketGrid::new`].
    pub fn cell_side(&self) -> Real {
        self.h
    }

    /// Number of rows (cells along y).
    pub fn rows(&self) -> usize {
        self.ny
    }

    /// Column of x (m): floor((x - x0) / h), clamped to the grid.
    #[inline]
    pub fn col(&self, x: Real) -> usize {
        clamp_cell((x - self.origin.x) * self.inv_h, self.nx)
    }

    /// Row of y (m): floor((y - y0) / h), clamped to the grid.
    #[inline]
    pub fn row(&self, y: Real) -> usize {
        clamp_cell((y - self.origin.y) * self.inv_h, self.ny)
    }

    /// Adds point `id` at `p` (m) to the cell of p.
    pub fn insert(&mut self, id: u32, p: Vec2) {
        let (c, r) = (self.col(p.x), self.row(p.y));
        self.cells[r * self.nx + c].push(id);
        self.col_top[c] = self.col_top[c].max(r + 1);
    }

    /// 1 + the highest non-empty row of the columns `c0..=c1`, 0 when they are all empty.
    pub fn column_top(&self, c0: usize, c1: usize) -> usize {
        self.col_top[c0..=c1].iter().copied().max().unwrap_or(0)
    }

    /// An upper bound of the y (m) of the points in `row`: the top of the row with a
    /// margin of 1e-6 h for the rounding of the cell map; +inf for the top row, which
    /// also holds the points clamped into it.
    pub fn row_y_max(&self, row: usize) -> Real {
        if row + 1 >= self.ny {
            Real::INFINITY
        } else {
            self.origin.y + (row as Real + 1.0 + 1e-6) * self.h
        }
    }

    /// Calls `f(id)` for every point in the cells of columns `cols` and rows `rows`:
    /// row by row (rows ascending), in a row column by column, in a cell in insertion
    /// order.
    #[inline]
    pub fn visit_cells(&self, cols: RangeInclusive<usize>, rows: RangeInclusive<usize>, mut f: impl FnMut(usize)) {
        for r in rows {
            for c in cols.clone() {
                for &id in &self.cells[r * self.nx + c] {
                    f(id as usize);
                }
            }
        }
    }

    /// Calls `f(id)` for every point whose position lies in the rectangle [lo, hi] (m),
    /// and possibly a few more (those of the cells it touches), in the order of
    /// [`BucketGrid::visit_cells`].
    #[inline]
    pub fn visit(&self, lo: Vec2, hi: Vec2, f: impl FnMut(usize)) {
        self.visit_cells(self.col(lo.x)..=self.col(hi.x), self.row(lo.y)..=self.row(hi.y), f);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A rectangle query gives every inserted point inside it (also points outside the
    /// region, clamped to its border cells), each once, in the documented order (row, then
    /// column, then insertion); `column_top` and `row_y_max` bound what is inserted.
    #[test]
    fn rectangle_queries_find_every_point_in_order() {
        for seed in 0..12u64 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let (lo, hi) = (Vec2::new(-1.0, 0.5), Vec2::new(3.0 + seed as Real, 4.0));
            let n = [1, 30, 400][seed as usize % 3];
            let mut g = BucketGrid::new(lo, hi, 0.25 + 0.01 * seed as Real, if seed % 4 == 3 { 0 } else { n });
            let mut pts: Vec<Vec2> = Vec::new();
            for id in 0..n {
                // Some outside the region, some on exact cell corners.
                let p = if id % 9 == 0 {
                    lo + Vec2::new((id % 5) as Real * g.cell_side(), (id % 3) as Real * g.cell_side())
                } else {
                    Vec2::new(rng.gen_range(-2.0..5.0 + seed as Real), rng.gen_range(0.0..5.0))
                };
                g.insert(id as u32, p);
                pts.push(p);
                let (a, b) = (rng.gen_range(-2.5..6.0), rng.gen_range(-0.5..5.5));
                let (qlo, qhi) = (Vec2::new(a, b), Vec2::new(a + rng.gen_range(0.0..2.0), b + rng.gen_range(0.0..2.0)));
                let mut got = Vec::new();
                g.visit(qlo, qhi, |k| got.push(k));
                let inside = |p: &Vec2| p.x >= qlo.x && p.x <= qhi.x && p.y >= qlo.y && p.y <= qhi.y;
                for (k, p) in pts.iter().enumerate().filter(|(_, p)| inside(p)) {
                    assert!(got.contains(&k), "seed {seed}: point {k} at {p:?} missed");
                }
                let key = |k: usize| (g.row(pts[k].y), g.col(pts[k].x), k);
                let mut want = got.clone();
                want.sort_unstable_by_key(|&k| key(k));
                assert_eq!(got, want, "seed {seed}: order");
                want.dedup();
                assert_eq!(got.len(), want.len(), "seed {seed}: duplicates");
            }
            let top = g.column_top(0, g.col(Real::INFINITY));
            for p in &pts {
                assert!(g.row(p.y) < top);
                assert!(p.y <= g.row_y_max(g.row(p.y)));
            }
        }
    }

    /// The cell side is h_min doubled until the region holds at most the cap of cells.
    #[test]
    fn a_wide_region_gets_coarser_cells() {
        let g = BucketGrid::new(Vec2::new(0.0, 0.0), Vec2::new(1000.0, 1000.0), 1.0, 10);
        assert_eq!(g.cell_side(), 4.0);
        let g = BucketGrid::new(Vec2::new(0.0, 0.0), Vec2::new(10.0, 10.0), 1.0, 10);
        assert_eq!((g.cell_side(), g.rows()), (1.0, 10));
    }
}
