//! Fusion of vision and scan: log p(x) = log p(Z|x) + (1/λ)·log p(Z_s|x).
//!
//! λ balances two likelihoods of very different scale (a sum over 60 beams against a
//! logistic of a small integer). The paper uses λ = 1500; it depends on the scan model, so it
//! is a parameter.

/// λ of the paper.
pub const DEFAULT_LAMBDA: f64 = 1500.0;

#[inline]
pub fn fused_log_likelihood(
    vision_log_likelihood: f64,
    scan_log_likelihood: f64,
    lambda: f64,
) -> f64 {
    vision_log_likelihood + scan_log_likelihood / lambda
}
