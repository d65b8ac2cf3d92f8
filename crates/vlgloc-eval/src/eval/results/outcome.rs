//! What `vlgloc eval-all` measured, for the results file: each dataset's evaluation
//! ([`Evaluated`], its runs [`Timed`]), the snack sweep's points ([`SweepPoint`]),
//! everything together ([`Outcome`]), and a paper method's frames against its refinement's
//! ([`refinement_pair`]).

use crate::eval::ablate::AblationReport;
use crate::eval::advisor_check::AdvisorCheck;
use crate::eval::results::extents::WorldExtents;
use crate::eval::run::{EvalReport, Method};
use std::time::Instant;
use vlgloc_core::Result;
use vlgloc_sim::sim::world::Env;

/// The scan methods run on the real logs, and the answer beside them.
pub(super) const REAL_METHODS: [Method; 2] = [Method::Mcl, Method::Cbgl];
pub(super) const REAL_ANSWERS: [Method; 1] = [Method::MclRefined];

/// A result and the wall-clock time it took (ms).
pub(super) struct Timed<T> {
    pub(super) value: T,
    pub(super) ms: f64,
}

pub(super) fn timed<T>(f: impl FnOnce() -> Result<T>) -> Result<Timed<T>> {
    let t = Instant::now();
    let value = f()?;
    Ok(Timed {
        value,
        ms: t.elapsed().as_secs_f64() * 1e3,
    })
}

/// One dataset's evaluation: the paper's methods, and the localizer's answers on the same
/// frames and hypotheses.
pub(super) struct Evaluated {
    /// A simulated world, or `None` for a real log.
    pub(super) env: Option<Env>,
    /// The world's name or the log's.
    pub(super) name: String,
    /// Simulating the world, ms.
    pub(super) sim_ms: Option<f64>,
    pub(super) paper: Timed<EvalReport>,
    pub(super) answers: Timed<EvalReport>,
}

impl Evaluated {
    /// The column heading: the paper's name of a world, a log's name.
    pub(super) fn title(&self) -> &str {
        self.env.map_or(self.name.as_str(), |e| e.title())
    }

    /// The paper's methods and the answers in one report (for the tables).
    pub(super) fn both(&self) -> EvalReport {
        let mut r = self.paper.value.clone();
        r.methods.extend(self.answers.value.methods.iter().cloned());
        r.frames.extend(self.answers.value.frames.iter().cloned());
        r
    }
}

/// The snack sweep's result at one confusion rate.
pub struct SweepPoint {
    pub p: f64,
    pub with_snack: crate::eval::run::MethodSummary,
    /// `snack` excluded, its footprints kept as unlabeled solids (`--exclude-mode unlabel`).
    pub without_snack: crate::eval::run::MethodSummary,
    /// `snack` excluded with its footprints removed: rays pass to what lies behind
    /// (`--exclude-mode remove`).
    pub without_snack_removed: crate::eval::run::MethodSummary,
    pub snack_precision: f64,
    /// The map advisor on this variant, predicted and replayed.
    pub advisor: AdvisorCheck,
}

/// Everything the evaluation measured, for the results file.
pub(super) struct Outcome<'a> {
    pub(super) worlds: &'a [Evaluated],
    pub(super) real: &'a [Evaluated],
    pub(super) real_missing: &'a [&'a str],
    pub(super) abl: &'a Timed<AblationReport>,
    pub(super) sweep: &'a [SweepPoint],
    pub(super) sweep_ms: f64,
    pub(super) extents: &'a [WorldExtents],
    pub(super) total_ms: f64,
}

impl Outcome<'_> {
    /// Mean translational error of `m` in `env` (NaN when it did not run).
    pub(super) fn e_trans(&self, env: Env, m: Method) -> f64 {
        self.worlds
            .iter()
            .find(|w| w.env == Some(env))
            .and_then(|w| w.paper.value.summary(m))
            .map_or(f64::NAN, |x| x.e_trans.mean)
    }
}

/// A paper method's frames against its refinement's, frame by frame.
pub(super) struct RefinementPair {
    pub(super) frames: usize,
    pub(super) median_before: f64,
    pub(super) median_after: f64,
    pub(super) within_before: usize,
    pub(super) within_after: usize,
    /// Frames within the success distance before refinement and not after.
    pub(super) left: usize,
}

pub(super) fn refinement_pair(
    e: &Evaluated,
    before: Method,
    after: Method,
) -> Option<RefinementPair> {
    let b = e.paper.value.summary(before)?;
    let a = e.answers.value.summary(after)?;
    if b.e_trans.n == 0 || a.e_trans.n == 0 {
        return None;
    }
    let within =
        |f: &crate::eval::run::FrameResult| f.e_trans <= crate::eval::metrics::SUCCESS_TRANS_M;
    let of = |r: &EvalReport, m: Method| -> Vec<crate::eval::run::FrameResult> {
        r.frames.iter().filter(|f| f.method == m).cloned().collect()
    };
    let (fb, fa) = (of(&e.paper.value, before), of(&e.answers.value, after));
    let left = fb
        .iter()
        .filter(|f| within(f))
        .filter(|f| {
            fa.iter()
                .find(|g| g.index == f.index)
                .is_some_and(|g| !within(g))
        })
        .count();
    Some(RefinementPair {
        frames: fb.len(),
        median_before: b.e_trans.median,
        median_after: a.e_trans.median,
        within_before: fb.iter().filter(|f| within(f)).count(),
        within_after: fa.iter().filter(|f| within(f)).count(),
        left,
    })
}
