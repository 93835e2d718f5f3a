//! Seeded randomness for training, augmentation and the synthetic sources.
//!
//! `rand`'s traits and `rand_distr`'s distributions over ChaCha8 seeded from a `u64`: ChaCha8's
//! stream is fixed by its specification, so a seed repeats a training run on every machine and
//! every version of `rand` (`StdRng` promises neither).

use rand::{Rng as _, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// A seeded generator: ChaCha8 plus the three draws the project uses. It implements
/// [`RngCore`], so every `rand` API (`random_range`, `SliceRandom::shuffle`, distributions)
/// takes it too.
#[derive(Debug, Clone)]
pub struct Rng(ChaCha8Rng);

impl Rng {
    /// A generator from a seed; the same seed gives the same stream everywhere.
    pub fn new(seed: u64) -> Rng {
        Rng(ChaCha8Rng::seed_from_u64(seed))
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0.random()
    }

    /// Uniform integer in [lo, hi); `lo` when the range is empty.
    pub fn range(&mut self, lo: usize, hi: usize) -> usize {
        if hi > lo {
            self.0.random_range(lo..hi)
        } else {
            lo
        }
    }

    /// Standard normal (mean 0, standard deviation 1).
    pub fn normal(&mut self) -> f64 {
        StandardNormal.sample(&mut self.0)
    }
}

impl RngCore for Rng {
    fn next_u32(&mut self) -> u32 {
        self.0.next_u32()
    }

    fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }

    fn fill_bytes(&mut self, dst: &mut [u8]) {
        self.0.fill_bytes(dst)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_seed_repeats_its_stream_and_the_draws_stay_in_range() {
        let (mut a, mut b) = (Rng::new(7), Rng::new(7));
        let xs: Vec<u64> = (0..8).map(|_| a.next_u64()).collect();
        assert_eq!(xs, (0..8).map(|_| b.next_u64()).collect::<Vec<_>>());
        assert_ne!(xs[0], Rng::new(8).next_u64());
        assert_eq!(a.range(5, 5), 5);
        let n = 20_000;
        let (mut sum, mut sq) = (0.0, 0.0);
        for _ in 0..n {
            let u = a.uniform();
            assert!((0.0..1.0).contains(&u));
            let r = a.range(3, 9);
            assert!((3..9).contains(&r));
            let z = a.normal();
            sum += z;
            sq += z * z;
        }
        let mean = sum / n as f64;
        assert!(mean.abs() < 0.05, "{mean}");
        assert!((sq / n as f64 - mean * mean - 1.0).abs() < 0.05);
    }
}
