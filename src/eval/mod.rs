//! Evaluation of the paper's experiments: the datasets (`dataset`), the methods run on them
//! with the paper's error metrics (`run`, `metrics`), the tables and plots (`report`,
//! `plot`), the label ablation (`ablate`), the whole evaluation (`all`) and the command-line
//! drivers (`cli`).

pub mod ablate;
pub mod all;
pub mod metrics;
pub mod plot;
pub mod report;
pub mod run;
