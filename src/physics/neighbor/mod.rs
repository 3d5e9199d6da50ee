//! Neighbour search (docs/model.md §6), the one place for it: cell grids and a Verlet
//! pair list with a skin (ARCHITECTURE.md, "Neighbour search", lists the callers).
//!
//! * [`grid`]: [`CellGrid`], square cells binning a whole set of particles at once by a
//!   parallel sort of (cell, particle) keys (no serial first fill, no data race), laid at
//!   the particles' bounding box (the engine, cell side h = 2 R_max + d_crit + skin) or on
//!   the lattice through the coordinate origin ([`Anchor`]: the validation network's
//!   springs, `validate::network`); its 3 x 3 stencil ([`CellGrid::for_each_near`]) row
//!   by row or column by column ([`Stencil`]).
//! * [`bucket`]: [`BucketGrid`], a grid over a fixed region that takes one point at a time,
//!   for searches interleaved with insertions (the drop-and-roll deposition,
//!   `protocol::deposition`).
//! * [`verlet`]: the half pair list (i < j) within R_i + R_j + d_crit + skin, rebuilt only
//!   when some particle has moved more than half the skin since the last build; the pair
//!   history (tangential spring xi, bond state, bond id) is carried across every rebuild;
//!   its full lists ([`NeighborList::full_lists`]) are the GPU batch's neighbour slots.

pub mod bucket;
pub mod grid;
pub mod verlet;

pub use bucket::BucketGrid;
pub use grid::{Anchor, CellGrid, Stencil};
pub use verlet::{NeighborList, Pair, PairClass, NO_BOND};
