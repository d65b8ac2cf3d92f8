//! The results file `docs/results.md`: what `vlgloc eval-all` and `vlgloc eval-tracking`
//! run, measure and write. `eval-all`, file by file:
//!
//! - `driver`: [`eval_all`], the studies in turn, then the file written (its discussion and
//!   tracking section kept); `options`: what it is asked ([`EvalAllOptions`], [`Progress`]);
//! - `studies`: the generators, one per study: the simulated worlds, the real logs, the
//!   ablation, the snack sweep (the map advisor replayed on each variant), the extents;
//! - `outcome`: what they measured (each dataset's evaluation, the sweep's points, a paper
//!   method against its refinement), the input of every section;
//! - `document`: the file's sections in order, its header, settings and discussion
//!   ([`keep_discussion`]); `links`: its links to the figures;
//! - the sections: `worlds` (with the paper's table, [`PAPER_TABLE`]), `real`, `ablation`,
//!   `sweep` (the snack sweep and the advisor), `answers` (beyond the paper), `timings`;
//! - `checks`: the paper's pattern checked (a section) and the answers' goals checked;
//! - `extents`: the extent likelihood measured on each world and over a sweep of the extent
//!   noise, its section and its goals.
//!
//! `tracking`: `eval-tracking` ([`tracking_results`]), the tracking runs on every dataset
//! and their section, which `eval-all` keeps.
//!
//! `beyond`: `eval-all --env` ([`beyond_paper`]), a world beyond the paper's six (the
//! supermarket) in a section of its own, the paper's methods and the answers on it; its
//! tracking is `eval-tracking --worlds supermarket`'s; `unsure` judges its answers on it
//! and on a held-out layout as right, or honestly unsure, against issue 34's goals. `blocks`: the marked blocks of the
//! file that these commands rewrite and every other run keeps.

mod ablation;
mod answers;
mod beyond;
pub mod blocks;
mod checks;
mod document;
mod driver;
pub mod extents;
mod links;
mod options;
mod outcome;
mod real;
mod studies;
mod sweep;
mod timings;
pub mod tracking;
mod unsure;
mod worlds;

#[cfg(test)]
mod tests;

pub use beyond::beyond_paper;
pub use document::keep_discussion;
pub use driver::eval_all;
pub use options::{EvalAllOptions, Progress};
pub use outcome::SweepPoint;
pub use tracking::{TrackingResultsOptions, tracking_results};
pub use worlds::PAPER_TABLE;
