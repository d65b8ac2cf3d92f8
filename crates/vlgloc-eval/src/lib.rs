//! # vlgloc-eval — the paper's evaluation, its baselines and the map advisor
//!
//! - [`baselines`]: CBGL (CAER ranking of panoramic virtual scans) and ICP.
//! - [`advisor`]: where on a map the robot will be lost, and which label edits fix it.
//! - [`eval`]: every method on the same seeded hypotheses, metrics, tables, plots, the
//!   ablation, tracking over drives, `eval-all` → `docs/results.md`. It uses [`advisor`]
//!   (its log records, its check), never the reverse.
//!
//! Built on `vlgloc-core` and `vlgloc-sim`.

pub mod advisor;
pub mod baselines;
pub mod eval;
