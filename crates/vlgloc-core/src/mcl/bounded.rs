//! Fused scoring that computes the scan likelihood only where it can change the answer.
//!
//! The fused log-likelihood is F(x) = log p(Z|x) + (1/λ)·log p(Z_s|x). The vision term takes
//! one value per S and increases with S (α > 0); the scan term is bounded above by `hi`, the
//! beam count times the largest log pz of the scan's table
//! ([`PreparedScan::log_likelihood_bounds`]). So every hypothesis with score S has
//! F ≤ U(S) = log σ(α(S − μ_S)) + hi/λ, whatever its scan.
//!
//! [`bounded_fused_scan`] visits the score levels from S_max down and computes the scan term
//! for a whole level at a time; it stops at the first level whose bound U(S) is below the
//! K-th best fused value computed so far. Every hypothesis left out has F < that value, so
//! the K best hypotheses by F — the argmax, the ties at the maximum, and the candidates the
//! modes, the covariance and the refinement start from — are exactly those of computing
//! everything (`--exhaustive`). Left-out hypotheses get −∞.
//!
//! Both functions stop between chunks once their [`Cancel`] is cancelled, like
//! [`crate::mcl::scoring::scan_log_likelihoods_until`]; the caller checks it before using the
//! result.

use crate::geometry::Pose2f;
use crate::likelihood::fusion::fused_log_likelihood;
use crate::likelihood::scan::{PreparedScan, scan_log_likelihood};
use crate::limits::Cancel;
use rayon::prelude::*;
use serde::Serialize;

const PAR_CHUNK: usize = 4096;

/// What the bounded scoring did.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct BoundedStats {
    /// Hypotheses whose scan likelihood was computed for the estimate.
    pub computed: usize,
    /// Score levels visited, from S_max down.
    pub levels: usize,
    /// Hypotheses computed afterwards only for a heatmap (a strided subset).
    pub computed_for_display: usize,
}

/// log p(Z_s|x) for the hypotheses that can be among the `k` best under the fused
/// likelihood, −∞ for the others. `vision[s]` is log σ(α(s − μ_S)), increasing in s.
pub fn bounded_fused_scan(
    scan: &PreparedScan,
    hypotheses: &[Pose2f],
    scores: &[u16],
    vision: &[f64],
    lambda: f64,
    k: usize,
    cancel: &Cancel,
) -> (Vec<f32>, BoundedStats) {
    let n = hypotheses.len();
    let mut out = vec![f32::NEG_INFINITY; n];
    let mut stats = BoundedStats::default();
    if n == 0 {
        return (out, stats);
    }
    let (_, hi) = scan.log_likelihood_bounds();
    // Hypotheses by score level: a counting sort of the indices.
    let levels = vision.len();
    let mut start = vec![0usize; levels + 1];
    for &s in scores {
        start[s as usize + 1] += 1;
    }
    for l in 0..levels {
        start[l + 1] += start[l];
    }
    let mut by_level = vec![0u32; n];
    {
        let mut next = start.clone();
        for (i, &s) in scores.iter().enumerate() {
            by_level[next[s as usize]] = i as u32;
            next[s as usize] += 1;
        }
    }
    // The fused values computed so far; the k-th best is the pruning threshold.
    let mut fused: Vec<f64> = vec![];
    let mut threshold = f64::NEG_INFINITY;
    for level in (0..levels).rev() {
        let members = &by_level[start[level]..start[level + 1]];
        if members.is_empty() {
            continue;
        }
        let bound = fused_log_likelihood(vision[level], hi, lambda);
        if bound < threshold || cancel.is_cancelled() {
            break;
        }
        stats.levels += 1;
        stats.computed += members.len();
        let values: Vec<f32> = members
            .par_chunks(PAR_CHUNK)
            .flat_map_iter(|chunk| {
                let cancelled = cancel.is_cancelled();
                chunk
                    .iter()
                    .map(|&i| {
                        if cancelled {
                            f32::NEG_INFINITY
                        } else {
                            scan_log_likelihood(scan, hypotheses[i as usize])
                        }
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
        for (&i, &v) in members.iter().zip(&values) {
            out[i as usize] = v;
            fused.push(fused_log_likelihood(vision[level], v as f64, lambda));
        }
        if fused.len() >= k && k > 0 {
            let kth = fused.len() - k;
            fused.select_nth_unstable_by(kth, |a, b| a.total_cmp(b));
            threshold = fused[kth];
            // Only the k best matter from here on.
            fused.drain(..kth);
        }
    }
    (out, stats)
}

/// Fill in the scan likelihood of every `stride`-th hypothesis left out, for heatmaps
/// (they cannot change the estimate: each is below the k-th best). Returns how many.
pub fn fill_for_display(
    scan: &PreparedScan,
    hypotheses: &[Pose2f],
    values: &mut [f32],
    stride: usize,
    cancel: &Cancel,
) -> usize {
    let stride = stride.max(1);
    values
        .par_chunks_mut(PAR_CHUNK * stride)
        .enumerate()
        .map(|(c, chunk)| {
            let base = c * PAR_CHUNK * stride;
            let mut filled = 0;
            if cancel.is_cancelled() {
                return 0;
            }
            for off in (0..chunk.len()).step_by(stride) {
                if chunk[off] == f32::NEG_INFINITY {
                    chunk[off] = scan_log_likelihood(scan, hypotheses[base + off]);
                    filled += 1;
                }
            }
            filled
        })
        .sum()
}
