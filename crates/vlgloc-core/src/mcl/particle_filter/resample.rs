//! Low-variance (systematic) resampling (*Probabilistic Robotics*, Table 4.4): one random
//! offset r ∈ (0, 1/n], then the particles whose cumulative weight first reaches
//! r + k/n for k = 0 … n − 1. Each particle is copied ⌊n·w⌋ or ⌈n·w⌉ times, so no
//! hypothesis is lost or multiplied by chance alone, and the pass is linear.

/// The indices of `n` particles drawn from `weights` (summing to 1) with offset
/// `(1 − offset01) · (1/n)`, `offset01 ∈ [0, 1)`. In ascending order.
pub fn low_variance(weights: &[f64], n: usize, offset01: f64) -> Vec<usize> {
    let mut out = Vec::with_capacity(n);
    if weights.is_empty() || n == 0 {
        return out;
    }
    let step = 1.0 / n as f64;
    // Targets (1 − offset01 + k)/n in (0, 1]: particle i takes those in (c_{i−1}, c_i], so a
    // weight that is a multiple of 1/n gets exactly n·w copies.
    let mut target = (1.0 - offset01.clamp(0.0, 1.0)).max(f64::MIN_POSITIVE) * step;
    let mut i = 0;
    let mut cumulative = weights[0];
    let last = weights.len() - 1;
    for _ in 0..n {
        while target > cumulative && i < last {
            i += 1;
            cumulative += weights[i];
        }
        out.push(i);
        target += step;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn copies_follow_the_weights_within_one() {
        let w = [0.5, 0.25, 0.125, 0.125, 0.0];
        for offset in [0.0, 0.3, 0.999] {
            let idx = low_variance(&w, 16, offset);
            assert_eq!(idx.len(), 16);
            let count = |k| idx.iter().filter(|&&i| i == k).count();
            assert_eq!((count(0), count(1), count(2), count(3)), (8, 4, 2, 2));
            assert_eq!(count(4), 0, "a zero weight is never drawn");
            assert!(idx.windows(2).all(|p| p[0] <= p[1]));
        }
        let idx = low_variance(&[0.3, 0.7], 3, 0.5);
        let c0 = idx.iter().filter(|&&i| i == 0).count();
        assert!(c0 == 0 || c0 == 1, "{idx:?}");
    }

    #[test]
    fn rounding_of_the_cumulative_sum_never_runs_past_the_end() {
        let w = vec![0.1; 10]; // sums to 0.9999999999999999
        let idx = low_variance(&w, 1000, 0.999_999);
        assert_eq!(idx.len(), 1000);
        assert_eq!(*idx.last().unwrap(), 9);
    }
}
