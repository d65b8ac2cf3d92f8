//! Global localization over a fixed set of uniform hypotheses: sample them, score them
//! under a likelihood (the fused one bounded by the scan term's range, [`bounded`]), find
//! the modes among the best, pick an estimate with its covariance, refine it on the
//! continuous pose, and render the likelihood as a heatmap; and track a moving robot with a
//! particle filter over the same likelihoods ([`particle_filter`]). The tables' "MCL"
//! baseline is this engine on the scan objective, not a module of its own.
//!
//! Naming rule of the scorers ([`scoring`], [`extent_scoring`]): a function scoring many
//! hypotheses at once is named for what it returns, in the plural — `consistency_scores`
//! (S), `scan_log_likelihoods` (log p(Z_s|x)), `vision_and_extent_scores` (S and T),
//! `fused_vision_scores` (T = D·S + E + C) — and its `_until` twin takes a `Cancel` and
//! stops early when it fires. [`bounded`] computes the scan term only where the fused
//! objective's bound still needs it; [`basins`] and [`branch_bound`] find the competing
//! basins over the whole map, from the samples and from the pose lattice.

pub mod basins;
pub mod bounded;
pub mod branch_bound;
pub mod covariance;
pub mod estimate;
pub mod extent_scoring;
pub mod heatmap;
pub mod hypotheses;
pub mod modes;
pub mod particle_filter;
pub mod refine;
pub mod rescore;
pub mod scoring;
