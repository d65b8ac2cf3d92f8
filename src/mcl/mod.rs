//! Global localization over a fixed set of uniform hypotheses: sample them, score them
//! under a likelihood, pick an estimate, and render the likelihood as a heatmap.

pub mod estimate;
pub mod extent_scoring;
pub mod heatmap;
pub mod hypotheses;
pub mod scoring;
