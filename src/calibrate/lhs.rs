//! The first batch: a Latin hypercube over the free parameters' unit box, seeded and
//! deterministic.
//!
//! n points in d dimensions: along each dimension k, the n strata [j/n, (j+1)/n) are
//! visited once each, in a random order pi_k, with a random offset in the stratum:
//! u_ik = (pi_k(i) + v_ik) / n, v_ik uniform in [0, 1). Of [`CANDIDATES`] such designs
//! (ChaCha8 seeded with `seed`) the one with the largest smallest distance between two
//! points is kept (maximin), so the batch also fills the box jointly, not only along
//! each axis.

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Latin hypercubes drawn, of which the maximin one is kept (default 64).
pub const CANDIDATES: usize = 64;

/// Squared Euclidean distance of two points.
pub fn dist2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// The smallest distance between two points of a design (infinite for fewer than 2).
pub fn min_distance(points: &[Vec<f64>]) -> f64 {
    let mut m = f64::INFINITY;
    for i in 0..points.len() {
        for j in 0..i {
            m = m.min(dist2(&points[i], &points[j]));
        }
    }
    m.sqrt()
}

fn one(n: usize, d: usize, rng: &mut ChaCha8Rng) -> Vec<Vec<f64>> {
    let mut pts = vec![vec![0.0; d]; n];
    for k in 0..d {
        let mut perm: Vec<usize> = (0..n).collect();
        perm.shuffle(rng);
        for (i, p) in pts.iter_mut().enumerate() {
            p[k] = (perm[i] as f64 + rng.gen::<f64>()) / n as f64;
        }
    }
    pts
}

/// The maximin Latin hypercube of `n` points in [0, 1)^d for `seed`: the same points for
/// the same (n, d, seed), on any machine.
pub fn latin_hypercube(n: usize, d: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut best = one(n, d, &mut rng);
    let mut best_d = min_distance(&best);
    for _ in 1..CANDIDATES {
        let c = one(n, d, &mut rng);
        let m = min_distance(&c);
        if m > best_d {
            (best, best_d) = (c, m);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each dimension's n strata hold exactly one point; the design is reproducible and
    /// changes with the seed.
    #[test]
    fn one_point_per_stratum_and_deterministic() {
        for (n, d) in [(8, 2), (12, 3), (5, 1)] {
            let p = latin_hypercube(n, d, 7);
            assert_eq!(p.len(), n);
            for k in 0..d {
                let mut strata: Vec<usize> = p.iter().map(|x| (x[k] * n as f64).floor() as usize).collect();
                strata.sort();
                assert_eq!(strata, (0..n).collect::<Vec<_>>(), "n {n} d {d} k {k}");
                assert!(p.iter().all(|x| (0.0..1.0).contains(&x[k])));
            }
            assert_eq!(p, latin_hypercube(n, d, 7));
            assert_ne!(p, latin_hypercube(n, d, 8));
        }
    }

    /// The maximin choice spreads the points: over 20 seeds, the kept design's smallest
    /// distance is never below that of the first candidate drawn, and on average clearly
    /// above a single random hypercube's.
    #[test]
    fn maximin_spreads_the_points() {
        let (mut kept, mut single) = (0.0, 0.0);
        for seed in 0..20 {
            let k = min_distance(&latin_hypercube(8, 2, seed));
            let s = min_distance(&one(8, 2, &mut ChaCha8Rng::seed_from_u64(seed)));
            assert!(k >= s, "seed {seed}: {k} < {s}");
            kept += k;
            single += s;
        }
        assert!(kept > 1.3 * single, "kept {kept}, single {single}");
    }
}
