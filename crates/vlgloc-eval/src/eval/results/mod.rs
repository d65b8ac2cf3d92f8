//! The results file `docs/results.md`: what `vlgloc eval-all` and `vlgloc eval-tracking`
//! run, measure and write.
//!
//! - `extents`: the extent likelihood measured on each world and over a sweep of the extent
//!   noise, and its section;
//! - `tracking`: `eval-tracking`, the tracking runs on every dataset and their section.

pub mod extents;
pub mod tracking;

pub use tracking::{TrackingResultsOptions, tracking_results};
