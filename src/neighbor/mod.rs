//! Neighbour search (docs/model.md §6): a cell grid and a Verlet pair list with a skin.
//!
//! * [`grid`]: square cells of side h = 2 R_max + d_crit + skin, filled by a parallel sort
//!   of (cell, particle) keys: no serial first fill, no data race.
//! * [`verlet`]: the half pair list (i < j) within R_i + R_j + d_crit + skin, rebuilt only
//!   when some particle has moved more than half the skin since the last build; the pair
//!   history (tangential spring xi, bond state, bond id) is carried across every rebuild.

pub mod grid;
pub mod verlet;

pub use grid::CellGrid;
pub use verlet::{NeighborList, Pair, PairClass, NO_BOND};
