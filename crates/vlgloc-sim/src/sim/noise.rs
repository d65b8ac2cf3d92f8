//! Gaussian noise for the simulator (sensors, annotations, odometry).

use rand::{Rng, RngExt};

/// A standard normal sample (Box–Muller), the simulator's one source of Gaussian noise.
pub(crate) fn standard_normal(rng: &mut (impl Rng + ?Sized)) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]: ln never sees 0
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}
