//! Scoring every hypothesis under the vision, scan or fused likelihood, in parallel.

use crate::geometry::Pose2f;
use crate::likelihood::fusion::fused_log_likelihood;
use crate::likelihood::scan::{PreparedScan, scan_log_likelihood};
use crate::likelihood::vision::{ObservationMasks, consistency_counter, vision_log_likelihood};
use crate::visibility::{RigRays, Visibility};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Which likelihood a localization maximises.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// p(Z|x) alone (the paper's VLG-Loc VO).
    Vision,
    /// p(Z_s|x) alone (scan-based global localization, the MCL baseline).
    Scan,
    /// log p(Z|x) + (1/λ)·log p(Z_s|x) (the paper's VLG-Loc VS).
    Fused,
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Mode::Vision => "vision",
            Mode::Scan => "scan",
            Mode::Fused => "fused",
        })
    }
}

const PAR_CHUNK: usize = 4096;

/// S(x) for every hypothesis.
pub fn consistency_scores<V: Visibility + ?Sized>(
    vis: &V,
    rays: &RigRays,
    masks: &ObservationMasks,
    hypotheses: &[Pose2f],
) -> Vec<u16> {
    let counter = consistency_counter(vis, rays, masks);
    let mut out = vec![0u16; hypotheses.len()];
    out.par_chunks_mut(PAR_CHUNK)
        .zip(hypotheses.par_chunks(PAR_CHUNK))
        .for_each(|(out, hyps)| counter.count_many(hyps, out));
    out
}

/// μ_S, the mean score over the hypotheses of this query.
pub fn mean_score(scores: &[u16]) -> f64 {
    if scores.is_empty() {
        return 0.0;
    }
    scores.par_iter().map(|&s| s as u64).sum::<u64>() as f64 / scores.len() as f64
}

/// log p(Z_s|x) for every hypothesis.
pub fn scan_log_likelihoods(scan: &PreparedScan, hypotheses: &[Pose2f]) -> Vec<f32> {
    let mut out = vec![0f32; hypotheses.len()];
    out.par_chunks_mut(PAR_CHUNK)
        .zip(hypotheses.par_chunks(PAR_CHUNK))
        .for_each(|(out, hyps)| {
            for (o, h) in out.iter_mut().zip(hyps) {
                *o = scan_log_likelihood(scan, *h);
            }
        });
    out
}

/// Per-hypothesis terms of one query, from which every mode's log-likelihood follows.
pub struct HypothesisScores<'a> {
    pub scores: Option<&'a [u16]>,
    pub mean_score: f64,
    pub alpha: f64,
    pub scan: Option<&'a [f32]>,
    pub lambda: f64,
}

impl HypothesisScores<'_> {
    /// log-likelihood of hypothesis `i` under `mode` (its inputs must be present).
    #[inline]
    pub fn log_likelihood(&self, mode: Mode, i: usize) -> f64 {
        let vision = || {
            vision_log_likelihood(
                self.scores.expect("vision scores")[i] as f64,
                self.mean_score,
                self.alpha,
            )
        };
        let scan = || self.scan.expect("scan likelihoods")[i] as f64;
        match mode {
            Mode::Vision => vision(),
            Mode::Scan => scan(),
            Mode::Fused => fused_log_likelihood(vision(), scan(), self.lambda),
        }
    }

    pub fn all(&self, mode: Mode, n: usize) -> Vec<f64> {
        (0..n)
            .into_par_iter()
            .map(|i| self.log_likelihood(mode, i))
            .collect()
    }
}
