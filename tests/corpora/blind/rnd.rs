//! Deterministic random draws: everything comes from one ChaCha8 stream per purpose, seeded from the set's seed.

use super::dmath as dm;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub struct Rnd(ChaCha8Rng, Option<f64>);

/// SplitMix64 finaliser: decorrelates derived seeds.
pub fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Rnd {
    /// Stream `stream` of the set with seed `seed`.
    pub fn new(seed: u64, stream: u64) -> Rnd {
        Rnd(ChaCha8Rng::seed_from_u64(mix(seed ^ mix(stream))), None)
    }
    /// uniform in [0, 1)
    pub fn unit(&mut self) -> f64 {
        self.0.random::<f64>()
    }
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    pub fn log_uniform(&mut self, lo: f64, hi: f64) -> f64 {
        dm::exp(dm::ln(lo) + (dm::ln(hi) - dm::ln(lo)) * self.unit())
    }
    /// uniform integer in 0..n
    pub fn index(&mut self, n: usize) -> usize {
        self.0.random_range(0..n as u64) as usize
    }
    pub fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }
    /// standard normal (Box–Muller; the pair's second value is kept for the next call)
    pub fn normal(&mut self) -> f64 {
        if let Some(v) = self.1.take() {
            return v;
        }
        let u1 = 1.0 - self.unit();
        let u2 = self.unit();
        let r = (-2.0 * dm::ln(u1)).sqrt();
        let (s, c) = dm::sin_cos(2.0 * std::f64::consts::PI * u2);
        self.1 = Some(r * s);
        r * c
    }
}
