//! Seeded Gaussian sensor noise. With scale 0 no random number is drawn at all.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub(crate) struct Noise {
    rng: ChaCha8Rng,
    scale: f64,
}

impl Noise {
    pub(crate) fn new(seed: u64, scale: f64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(1);
        Noise { rng, scale }
    }

    /// A sample of N(0, (scale·sigma)²) by the Box–Muller transform.
    pub(crate) fn gauss(&mut self, sigma: f64) -> f64 {
        if self.scale == 0.0 {
            return 0.0;
        }
        // 1 - u keeps the logarithm's argument in (0, 1].
        let u1: f64 = 1.0 - self.rng.random::<f64>();
        let u2: f64 = self.rng.random::<f64>();
        let standard = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
        standard * sigma * self.scale
    }

    pub(crate) fn perturb(&mut self, v: [f64; 3], sigma: f64) -> [f64; 3] {
        [v[0] + self.gauss(sigma), v[1] + self.gauss(sigma), v[2] + self.gauss(sigma)]
    }
}
