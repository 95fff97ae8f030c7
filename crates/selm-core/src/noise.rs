//! Counter-based random streams. Every draw is a pure function of (seed, purpose, step,
//! item): a 64-bit key is hashed from these and seeds a short SplitMix64 sequence feeding the
//! ziggurat normal sampler of `rand_distr`. Results are therefore independent of the thread
//! count and of the order in which modes or particles are visited, and any step can be
//! regenerated on its own (what checkpoints need).

use rand_distr::{Distribution, StandardNormal, StandardUniform};
use rand_xoshiro::rand_core::SeedableRng;
use rand_xoshiro::SplitMix64;

/// What a stream is used for; separates the streams of one seed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum Purpose {
    /// Thermal noise of the fluid modes.
    FluidNoise = 1,
    /// Initial structures (random dimers and the like).
    Builder = 2,
    /// Test and validation sampling.
    Validation = 3,
}

/// The 64-bit finaliser of MurmurHash3 / SplitMix64: a bijection with full avalanche.
#[inline]
fn fmix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A keyed family of random streams.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Streams {
    seed: u64,
}

impl Streams {
    pub fn new(seed: u64) -> Self {
        Streams { seed }
    }
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The seed of replica `k` of a run with this seed: replica 0 keeps the seed, the others
    /// get hashed seeds, so replicas are independent and each is reproducible on its own.
    pub fn replica_seed(&self, k: u64) -> u64 {
        if k == 0 {
            self.seed
        } else {
            fmix(fmix(self.seed ^ 0x7265_706c_6963_6100) ^ k.wrapping_mul(0x9e37_79b9_7f4a_7c15))
        }
    }

    /// The generator for one (purpose, step, item) triple.
    #[inline]
    pub fn rng(&self, purpose: Purpose, step: u64, item: u64) -> Draws {
        let mut h = fmix(self.seed ^ 0x5e1a_0000_0000_0000);
        h = fmix(h ^ (purpose as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15));
        h = fmix(h ^ step.wrapping_mul(0xd1b5_4a32_d192_ed03));
        h = fmix(h ^ item.wrapping_mul(0x8cb9_2ba7_2f3d_8dd7));
        Draws(SplitMix64::seed_from_u64(h))
    }
}

/// A short sequence of draws from one key.
pub struct Draws(SplitMix64);

impl Draws {
    /// A standard normal variate.
    #[inline]
    pub fn normal(&mut self) -> f64 {
        StandardNormal.sample(&mut self.0)
    }
    /// A uniform variate in [0, 1).
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        StandardUniform.sample(&mut self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Mean and variance of 2e5 normals within 5 standard errors
    /// (se(mean) = 1/sqrt(n), se(var) = sqrt(2/n)); neighbouring keys uncorrelated.
    #[test]
    fn normals_have_unit_variance_and_keys_are_independent() {
        let s = Streams::new(42);
        let n = 200_000;
        let (mut m, mut v, mut c) = (0.0, 0.0, 0.0);
        for i in 0..n {
            let a = s.rng(Purpose::FluidNoise, 7, i).normal();
            let b = s.rng(Purpose::FluidNoise, 7, i + 1).normal();
            m += a;
            v += a * a;
            c += a * b;
        }
        let nf = n as f64;
        assert!((m / nf).abs() < 5.0 / nf.sqrt());
        assert!((v / nf - 1.0).abs() < 5.0 * (2.0 / nf).sqrt());
        assert!((c / nf).abs() < 5.0 / nf.sqrt());
        // same key, same numbers
        assert_eq!(
            s.rng(Purpose::Builder, 1, 2).normal(),
            s.rng(Purpose::Builder, 1, 2).normal()
        );
    }
}
