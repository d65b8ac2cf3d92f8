//! What `vlgloc eval-all` is asked to do ([`EvalAllOptions`]) and how it reports its
//! progress ([`Progress`]).

use std::path::PathBuf;

#[derive(Clone, Debug)]
pub struct EvalAllOptions {
    /// The results file (`docs/results.md`); figures go to `<stem>/` beside it.
    pub out: PathBuf,
    /// Where datasets and per-world outputs are written.
    pub work: PathBuf,
    /// Frames simulated per world (a frame every 1–2 s).
    pub sim_frames: usize,
    /// Frames evaluated per dataset, evenly spaced.
    pub frames: usize,
    pub hypotheses: usize,
    pub seed: u64,
    /// Directory holding `intel.log.gz` and `csail.log.gz` (skipped when absent).
    pub carmen_dir: Option<PathBuf>,
    /// Confusion rates of the snack sweep.
    pub sweep: Vec<f64>,
    /// The command line to print in the results (how to regenerate them).
    pub command: String,
}

/// What to report per step, for a progress bar: (step name, done, total).
pub type Progress<'a> = &'a dyn Fn(&str, usize, usize);
