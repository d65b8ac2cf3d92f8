//! Evaluation of the paper's experiments on the datasets of [`vlgloc_sim::dataset`]. What
//! each file holds, lowest first:
//!
//! - `metrics`: the paper's error metrics and their statistics; `table_cell`: the visibility
//!   table's cell size for a free area (shared by `run` and `drives`);
//! - `drives`: tracking over a dataset's drive (errors, convergence, the kidnapped robot);
//! - `run`: `vlgloc eval`, every method on the selected frames with the same hypotheses;
//! - `report`, `records`, `plot`: the tables, CSV files and figures of a run;
//! - `ablate`: the label ablation; `advisor_check`: the map advisor's predictions replayed;
//! - `results`: `docs/results.md`, written by `vlgloc eval-all` ([`eval_all`]: its driver,
//!   the studies, one file per section, the checks, the extents) and `vlgloc eval-tracking`
//!   ([`tracking_results`]).
//!
//! The command-line drivers are in the binary (`src/cli/`).

pub mod ablate;
pub mod advisor_check;
pub mod drives;
pub mod metrics;
pub mod plot;
pub mod records;
pub mod report;
pub mod results;
pub mod run;
pub mod table_cell;

pub use results::{
    EvalAllOptions, TrackingResultsOptions, beyond_paper, eval_all, tracking_results,
};
