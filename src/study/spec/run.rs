//! One run of a study's expansion ([`RunSpec`]) and the shard a run belongs to
//! ([`Shard`], `--shard I/N`).

use super::error::StudyError;
use crate::deck::Deck;
use serde::{Deserialize, Serialize};

/// A run of the study: its place in the expansion and its resolved deck.
#[derive(Clone, Debug)]
pub struct RunSpec {
    /// Position in the expansion (0-based).
    pub index: usize,
    /// Deterministic id, also the run's folder name.
    pub id: String,
    /// Realization, 1-based.
    pub realization: u32,
    /// sample.seed of the run.
    pub seed: u64,
    /// (axis name, value) in axis order.
    pub values: Vec<(String, f64)>,
    /// The resolved deck.
    pub deck: Deck,
}

/// `--shard i/n`: the runs whose index k has k mod n = i - 1 (i in 1 ..= n).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// 1-based shard number.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl Shard {
    /// Parses `i/n` with 1 <= i <= n.
    pub fn parse(s: &str) -> Result<Shard, StudyError> {
        let bad = |why: &str| StudyError::value("--shard", s, format!("I/N with integers 1 <= I <= N ({why})"));
        let (i, n) = s.split_once('/').ok_or_else(|| bad("no `/`"))?;
        let i: usize = i.trim().parse().map_err(|_| bad("I is not an integer"))?;
        let n: usize = n.trim().parse().map_err(|_| bad("N is not an integer"))?;
        if n == 0 {
            return Err(bad("N must be at least 1"));
        }
        if i == 0 || i > n {
            return Err(StudyError::value("--shard", s, format!("I in 1..={n} for N = {n}")));
        }
        Ok(Shard { index: i, count: n })
    }

    /// Whether the run with this index belongs to the shard.
    pub fn contains(&self, index: usize) -> bool {
        index % self.count == self.index - 1
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}
