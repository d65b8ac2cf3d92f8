//! Evaluation of the paper's experiments on the datasets of [`vlgloc_sim::dataset`]: the methods
//! run with the paper's error metrics (`run`, `metrics`), the tables, CSV files and plots
//! (`report`, `records`, `plot`), the label ablation (`ablate`), the map advisor's
//! predictions replayed (`advisor_check`), the extent likelihood measured
//! (`results::extents`), tracking over a drive (`drives`, its results
//! section `results::tracking`) and the whole evaluation (`all`). The command-line drivers
//! are in the binary (`src/cli/`).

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

pub use results::{EvalAllOptions, TrackingResultsOptions, eval_all, tracking_results};
