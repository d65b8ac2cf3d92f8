//! `vlgloc eval-all`: the whole evaluation in one command, written to `docs/results.md`.
//!
//! 1. Simulate the six worlds (`sim`, fixed seeds) and evaluate MCL, CBGL, VO and VS on each
//!    with the paper's estimators, then the localizer's default answers (refined MCL and VS,
//!    VO with the `rescore` estimator) on the same frames and hypotheses.
//! 2. Import the two CARMEN logs when the data directory has them and evaluate MCL and CBGL,
//!    then refined MCL.
//! 3. Ablate every label of the retail store (VO without each label in turn).
//! 4. Sweep the rate at which the recognizer reports `gum` and `chocolate` as `snack`, with
//!    and without `snack`: where removing the over-abstract label starts to help.
//! 5. Measure the extent likelihood: VO-ext and VS-ext on each world, and VO-ext over a
//!    sweep of the extent noise ([`crate::eval::results::extents`]).
//! 6. Write the tables (the paper's rows, then the answers' rows), automatic checks of the
//!    paper's pattern, the answers against their goals and the calibration of their
//!    covariances, timings and figures (of the paper's methods).
//!
//! The section between `<!-- discussion:begin -->` and `<!-- discussion:end -->` of an
//! existing results file is kept, so the written analysis survives a rerun. Figures linked
//! from the results go to the folder beside it (`docs/results/`): bar charts (SVG and PNG),
//! error CDFs (SVG) and maps (PNG); each dataset's full output stays in the work directory.

use crate::eval::results::blocks::keep_all;
use crate::eval::results::document::{keep_discussion, render};
use crate::eval::results::options::{EvalAllOptions, Progress};
use crate::eval::results::outcome::Outcome;
use crate::eval::results::studies::{
    ablate_retail, evaluate_real_logs, evaluate_worlds, measure_extents, output_and_settings,
    sweep_snack,
};
use std::time::Instant;
use vlgloc_core::Result;
use vlgloc_core::files::write_atomic;

/// The whole evaluation (the studies in the order of the module's list), written to
/// `o.out` with its figures beside it.
pub fn eval_all(o: &EvalAllOptions, progress: Progress) -> Result<()> {
    let t_all = Instant::now();
    let (fig_dir, settings) = output_and_settings(o)?;

    // 1. Simulated worlds.
    let worlds = evaluate_worlds(o, &settings, &fig_dir, progress)?;

    // 2. Real scans.
    let (real, real_missing) = evaluate_real_logs(o, &settings, &fig_dir, progress)?;

    // 3. Ablation on the retail store.
    let abl = ablate_retail(o, &settings, progress)?;

    // 4. Snack sweep.
    let (sweep, sweep_ms) = sweep_snack(o, &settings, progress)?;

    // 5. Extents.
    let extents = measure_extents(o, &worlds, &settings, progress)?;

    let total_ms = t_all.elapsed().as_secs_f64() * 1e3;
    let outcome = Outcome {
        worlds: &worlds,
        real: &real,
        real_missing: &real_missing,
        abl: &abl,
        sweep: &sweep,
        sweep_ms,
        extents: &extents,
        total_ms,
    };
    let md = render(o, &outcome, &fig_dir);
    let previous = std::fs::read_to_string(&o.out).unwrap_or_default();
    let md = keep_discussion(&md, &previous);
    // The tracking section and the worlds beyond the paper are other commands' to write.
    let md = keep_all(&md, &previous);
    write_atomic(&o.out, md.as_bytes())
}
