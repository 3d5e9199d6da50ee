//! Radii of the sample (docs/model.md §2): R_i uniform in [R_min, R_max].
//!
//! The random stream is ChaCha8 seeded with the deck's seed (rand_chacha's stream is
//! fixed across platforms and versions of the crate), so a seed names one sample.

use crate::physics::math::Real;
use rand::Rng;
use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The random generator of a sample.
pub fn sample_rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// N radii uniform in [r_min, r_max] (m).
pub fn draw_radii(rng: &mut ChaCha8Rng, n: usize, r_min: Real, r_max: Real) -> Vec<Real> {
    (0..n).map(|_| r_min + (r_max - r_min) * rng.gen::<Real>()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Radii stay in range and their mean is (R_min + R_max)/2 within 3 standard errors.
    #[test]
    fn radii_are_uniform_in_range() {
        let mut rng = sample_rng(7);
        let r = draw_radii(&mut rng, 20000, 10e-6, 15e-6);
        assert!(r.iter().all(|&x| (10e-6..=15e-6).contains(&x)));
        let mean = r.iter().sum::<Real>() / r.len() as Real;
        let se = 5e-6 / (12.0f64).sqrt() / (r.len() as Real).sqrt();
        assert!((mean - 12.5e-6).abs() < 3.0 * se);
    }
}
