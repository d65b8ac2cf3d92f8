//! The tracking section of `docs/results.md` (`vlgloc eval-tracking`): `track-vo`,
//! `track-vo-ext`, `track-vs`, `track-vs-ext` and `track-mcl` on the six simulated worlds of
//! `eval-all` (the same seeds, so the same worlds and drives) and `track-mcl` on the two
//! CARMEN logs with their odometry fields (their reference poses), several runs per dataset,
//! and a kidnapped-robot row. Each dataset's motion noise is its declared one, else nav2's.
//!
//! Run r of a dataset starts at frame r·⌊N/R⌋ of its drive from the global hypotheses
//! (filter seed = seed + r) and follows `frames` frames. Per method: the share of runs that
//! converge within 10 frames (error ≤ 0.5 m from then on to the end of the run), the median
//! frames to converge, the median error over the converged frames of every run, the median
//! final error. The same runs again from their first frame's ground truth (nav2's initial
//! covariance): how many stay within 0.5 m on every frame, and their errors — the filter
//! following a robot it knows, apart from finding it. The kidnap: run 0 of each dataset,
//! teleported after frame `kidnap_at` to `kidnap_skip` frames further along the drive,
//! odometry reporting no motion across the jump; frames to recover counted from the first
//! frame after the jump.
//!
//! The section lies between `<!-- tracking:begin -->` and `<!-- tracking:end -->`; it replaces
//! the previous one, or goes before `## Discussion`; `eval-all` keeps it ([`keep_section`]).
//! A world beyond the paper's six in `--worlds` (the supermarket) is tracked the same way
//! into a block of its own after its section ([`blocks::SUPERMARKET_TRACKING`]), and
//! leaves the tracking section alone.

use crate::eval::drives::{
    CONVERGED_M, MotionNoiseSource, TrackReport, TrackedFrame, frames_to_converge, kidnapped,
};
use crate::eval::metrics::Stats;
use crate::eval::plot;
use crate::eval::results::blocks::{self, Block};
use crate::eval::run::{EvalSettings, Evaluator, Method};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;
use vlgloc_core::files::write_atomic;
use vlgloc_core::mcl::particle_filter::MotionNoise;
use vlgloc_core::{Error, Result};
use vlgloc_sim::dataset::format::Dataset;
use vlgloc_sim::dataset::from_sim::{SimParams, simulate};
use vlgloc_sim::sim::world::Env;

pub const BEGIN: &str = blocks::TRACKING.begin;
pub const END: &str = blocks::TRACKING.end;
/// A run counts as converged fast when it converges within this many frames.
pub const FAST_FRAMES: usize = 10;

#[derive(Clone, Debug)]
pub struct TrackingResultsOptions {
    /// The results file; figures go to `<stem>/` beside it.
    pub out: PathBuf,
    /// Where the datasets are simulated or imported (reused when present).
    pub work: PathBuf,
    /// Frames simulated per world (as `eval-all`: 200).
    pub sim_frames: usize,
    /// Runs per dataset and frames per run.
    pub runs: usize,
    pub frames: usize,
    /// Particles at a global start (and at most).
    pub particles: usize,
    pub seed: u64,
    pub kidnap_at: usize,
    pub kidnap_skip: usize,
    /// Fused tracking's λ and the estimate's mode-switch ratio (`None`: the defaults).
    pub lambda: Option<f64>,
    pub mode_switch_ratio: Option<f64>,
    /// The motion noise on every dataset (`None`: each dataset's declared noise, else
    /// nav2's defaults).
    pub odometry_noise: Option<MotionNoise>,
    /// Global hypotheses a lost filter scores to draw its injected ones from (`None`: the
    /// default; 0: uniformly, as AMCL).
    pub recovery_proposals: Option<usize>,
    /// Tracking's vision likelihood on every vision method (`None`: each mode's default).
    pub vision_likelihood: Option<vlgloc_core::localizer::VisionLikelihood>,
    /// The camera model's temperature in vision-only tracking (`None`: the default).
    pub detection_temperature: Option<f64>,
    pub carmen_dir: Option<PathBuf>,
    /// Which simulated worlds (default: the paper's six).
    pub worlds: Vec<Env>,
    /// The tracking methods on the simulated worlds (default [`Method::TRACKING`]); the
    /// logs are tracked with track-mcl when it is among them.
    pub methods: Vec<Method>,
    pub command: String,
}

/// Per method on one dataset.
#[derive(Clone, Debug)]
pub struct MethodRuns {
    pub method: Method,
    pub runs: Vec<TrackReport>,
    /// The same runs started around their first frame's ground truth (empty when a frame
    /// lacks one).
    pub from_truth: Vec<TrackReport>,
    pub kidnap: Option<(TrackReport, usize)>,
}

/// Runs within [`CONVERGED_M`] on every frame.
fn held_runs(runs: &[TrackReport]) -> usize {
    runs.iter()
        .filter(|r| r.errors().iter().all(|&e| e <= CONVERGED_M))
        .count()
}

/// Runs that converge within [`FAST_FRAMES`].
fn fast_runs(runs: &[TrackReport]) -> usize {
    runs.iter()
        .filter(|r| r.frames_to_converge.is_some_and(|k| k <= FAST_FRAMES))
        .count()
}

impl MethodRuns {
    fn fast_share(&self) -> f64 {
        fast_runs(&self.runs) as f64 / self.runs.len().max(1) as f64
    }

    fn converge_median(&self) -> Option<f64> {
        let k: Vec<f64> = self
            .runs
            .iter()
            .filter_map(|r| r.frames_to_converge.map(|k| k as f64))
            .collect();
        (!k.is_empty()).then(|| Stats::of(&k).median)
    }

    fn after_median(&self) -> Option<f64> {
        let e: Vec<f64> = self
            .runs
            .iter()
            .flat_map(|r| {
                let errors = r.errors();
                match r.frames_to_converge {
                    Some(k) => errors[k - 1..].to_vec(),
                    None => vec![],
                }
            })
            .collect();
        (!e.is_empty()).then(|| Stats::of(&e).median)
    }

    fn final_median(&self) -> f64 {
        let e: Vec<f64> = self.runs.iter().filter_map(|r| r.final_e_trans).collect();
        Stats::of(&e).median
    }

    /// Frames the session said `converged` while more than [`CONVERGED_M`] off.
    fn converged_wrong(&self) -> usize {
        self.runs
            .iter()
            .flat_map(|r| &r.frames)
            .filter(|f| f.step.converged && f.e_trans.is_some_and(|e| e > CONVERGED_M))
            .count()
    }

    /// Runs that end within [`CONVERGED_M`] and say `converged` at their last frame, of
    /// those that end within it.
    fn converged_at_end(&self) -> (usize, usize) {
        let right: Vec<&TrackedFrame> = self
            .runs
            .iter()
            .filter_map(|r| r.frames.last())
            .filter(|f| f.e_trans.is_some_and(|e| e <= CONVERGED_M))
            .collect();
        (
            right.iter().filter(|f| f.step.converged).count(),
            right.len(),
        )
    }

    fn ms_per_frame(&self) -> f64 {
        let (n, ms) = self
            .runs
            .iter()
            .flat_map(|r| &r.frames)
            .fold((0, 0.0), |(n, ms), f| (n + 1, ms + f.step.time_ms));
        ms / (n as f64).max(1.0)
    }
}

/// One dataset's runs.
pub struct DatasetRuns {
    pub name: String,
    pub title: String,
    pub methods: Vec<MethodRuns>,
    /// The motion model's noise on this dataset and where it came from.
    pub motion_noise: (MotionNoise, MotionNoiseSource),
    /// A recording of a real robot (its own odometry), not a simulated drive.
    pub real: bool,
}

/// Track `methods` on `ds`: `runs` runs of `frames` frames, and one kidnapped run.
pub fn track_dataset(
    ds: &Dataset,
    methods: &[Method],
    o: &TrackingResultsOptions,
    progress: &dyn Fn(&str),
) -> Result<DatasetRuns> {
    let settings = EvalSettings {
        hypotheses: o.particles,
        seed: o.seed,
        tracking_lambda: o.lambda,
        mode_switch_ratio: o.mode_switch_ratio,
        odometry_noise: o.odometry_noise,
        recovery_proposals: o.recovery_proposals,
        vision_likelihood: o.vision_likelihood,
        detection_temperature: o.detection_temperature,
        ..Default::default()
    };
    let mut evaluator = Evaluator::new(ds, settings, methods)?;
    let motion_noise = evaluator.motion_noise();
    let n = ds.frames.len();
    if n < o.frames {
        return Err(Error::invalid(format!(
            "{}: {n} frames, fewer than the {} a run follows",
            ds.dir.display(),
            o.frames
        )));
    }
    let stride = ((n - o.frames) / o.runs.max(1)).max(1);
    let mut out = vec![];
    for &m in methods {
        if let Some(why) = evaluator.unavailable(m) {
            progress(&format!("{}: {m} skipped: {why}", ds.name()));
            continue;
        }
        let runs_of = |evaluator: &mut Evaluator, what: &str| -> Result<Vec<TrackReport>> {
            let mut runs = vec![];
            for r in 0..o.runs {
                let start = (r * stride).min(n - o.frames);
                evaluator.settings.seed = o.seed + r as u64;
                runs.push(evaluator.track(
                    m,
                    &ds.frames[start..start + o.frames],
                    &[],
                    &|_, _| {},
                )?);
                progress(&format!(
                    "{} {m}: run {}/{}{what}",
                    ds.name(),
                    r + 1,
                    o.runs
                ));
            }
            Ok(runs)
        };
        let runs = runs_of(&mut evaluator, "")?;
        // The same runs from the truth: how well the filter follows the robot once it knows
        // where it is, apart from finding it.
        let from_truth = if ds.frames.iter().all(|f| f.ground_truth.is_some()) {
            evaluator.settings.tracking_from_truth = true;
            let runs = runs_of(&mut evaluator, " from the truth");
            evaluator.settings.tracking_from_truth = false;
            runs?
        } else {
            vec![]
        };
        let span = o.kidnap_at + 1 + o.kidnap_skip + o.frames.saturating_sub(o.kidnap_at + 1);
        let kidnap = if span <= n {
            let frames = kidnapped(&ds.frames[..span], o.kidnap_at, o.kidnap_skip)?;
            let jump = frames[o.kidnap_at]
                .ground_truth
                .zip(frames[o.kidnap_at + 1].ground_truth)
                .map_or(f64::NAN, |(a, b)| a.distance_m(&b));
            evaluator.settings.seed = o.seed;
            let report = evaluator.track(m, &frames, &[], &|_, _| {})?;
            progress(&format!("{} {m}: kidnapped run ({jump:.1} m)", ds.name()));
            Some((report, o.kidnap_at))
        } else {
            None
        };
        out.push(MethodRuns {
            method: m,
            runs,
            from_truth,
            kidnap,
        });
    }
    Ok(DatasetRuns {
        name: ds.name().to_string(),
        title: crate::eval::run::dataset_title(ds),
        methods: out,
        motion_noise,
        real: !matches!(
            ds.info.source,
            vlgloc_sim::dataset::format::Source::Sim { .. }
        ),
    })
}

/// The kidnapped run's jump (m) and frames to recover.
fn kidnap_cells(report: &TrackReport, at: usize) -> (f64, Option<usize>, Option<usize>) {
    let f = &report.frames;
    let jump = f[at]
        .ground_truth
        .zip(f[at + 1].ground_truth)
        .map_or(f64::NAN, |(a, b)| a.distance_m(&b));
    let before = frames_to_converge(
        &f[..=at]
            .iter()
            .filter_map(|x| x.e_trans)
            .collect::<Vec<_>>(),
        CONVERGED_M,
    );
    let after: Vec<f64> = f[at + 1..].iter().filter_map(|x| x.e_trans).collect();
    (jump, before, frames_to_converge(&after, CONVERGED_M))
}

/// What the vision methods' likelihood was, for the section's preamble.
fn vision_likelihood_text(
    v: Option<vlgloc_core::localizer::VisionLikelihood>,
    temperature: Option<f64>,
) -> String {
    use vlgloc_core::localizer::VisionLikelihood;
    let defaults = vlgloc_core::localizer::TrackingOptions::default();
    let rays = defaults.detection_rays_per_camera;
    let t = temperature.unwrap_or(defaults.detection_temperature);
    let detection = format!(
        "the `rescore` estimator's camera model ({rays} rays per camera, walls occluding, a label close in view that was not reported counting against the pose; its log L divided by T = {t}, discussion item 19)"
    );
    match v {
        None => format!(
            "track-vo weighs the reported label sets by {detection}, and track-vo-ext so too with the score's extent term (α/D)(E − μ_E) added; track-vs by the paper's σ(α(S − μ_S)) with the same α as above (discussion items 16 and 17; `--vision-likelihood score` weighs track-vo so too)"
        ),
        Some(VisionLikelihood::Score) => "track-vo and track-vs weigh the reported label sets by the paper's σ(α(S − μ_S)) with the same α as above".to_string(),
        Some(VisionLikelihood::Detection) => format!(
            "every vision method weighs the reported label sets by {detection}, the -ext ones with the score's extent term (α/D)(E − μ_E) added"
        ),
    }
}

/// The motion noise of each group of datasets that share one, e.g. "α1–α4 = 0.2, 0.2, 0.2,
/// 0.2 (nav2's defaults; …) on intel, csail".
fn motion_noise_text(datasets: &[DatasetRuns]) -> String {
    let mut groups: Vec<((MotionNoise, MotionNoiseSource), Vec<&str>)> = vec![];
    for d in datasets {
        match groups.iter_mut().find(|(k, _)| *k == d.motion_noise) {
            Some((_, names)) => names.push(&d.title),
            None => groups.push((d.motion_noise, vec![&d.title])),
        }
    }
    groups
        .iter()
        .map(|((n, source), names)| format!("{n}, {source}, on {}", names.join(", ")))
        .collect::<Vec<_>>()
        .join("; ")
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.filter(|v| v.is_finite())
        .map_or("—".into(), |v| format!("{v:.digits$}"))
}

/// The tracking goals checked on the section's runs: converged within [`FAST_FRAMES`]
/// frames in at least 90% of the runs (each cell that misses it with its runs from the
/// truth, which say whether finding or following the robot failed); the median error after
/// convergence at most 0.15 m with the scan and 0.3 m with vision alone on the simulated
/// worlds, and 0.10 m on the real recordings.
fn goals_text(datasets: &[DatasetRuns]) -> String {
    let mut s = String::from("\n### Goals, checked\n\n");
    let cells: Vec<(&DatasetRuns, &MethodRuns)> = datasets
        .iter()
        .flat_map(|d| d.methods.iter().map(move |m| (d, m)))
        .collect();
    let missed: Vec<String> = cells
        .iter()
        .filter(|(_, m)| m.fast_share() < 0.9)
        .map(|(d, m)| {
            format!(
                "{} {} {}/{} (from the truth {}/{})",
                d.title,
                m.method.name(),
                fast_runs(&m.runs),
                m.runs.len(),
                held_runs(&m.from_truth),
                m.from_truth.len()
            )
        })
        .collect();
    let mark = |ok: bool| if ok { "✅ met" } else { "❌ not met" };
    cells_goal_line(
        &mut s,
        &format!("converged within {FAST_FRAMES} frames in at least 90% of the runs"),
        "(dataset, method) cells",
        cells.len(),
        &missed,
        " (discussion item 20)",
    );
    let wrong: Vec<String> = cells
        .iter()
        .filter(|(_, m)| m.converged_wrong() > 0)
        .map(|(d, m)| format!("{} {} {}", d.title, m.method.name(), m.converged_wrong()))
        .collect();
    cells_goal_line(
        &mut s,
        &format!("no frame says `converged` more than {CONVERGED_M} m off"),
        "cells",
        cells.len(),
        &wrong,
        "",
    );
    let worst = |real: bool, scan: bool| -> Option<(f64, String)> {
        cells
            .iter()
            .filter(|(d, m)| {
                d.real == real
                    && (m.method.tracking_objective()
                        != Some(vlgloc_core::likelihood::Objective::Vision))
                        == scan
            })
            .filter_map(|(d, m)| {
                m.after_median()
                    .map(|e| (e, format!("{} {}", d.title, m.method.name())))
            })
            .max_by(|a, b| a.0.total_cmp(&b.0))
    };
    for (what, real, scan, bound) in [
        ("with the scan, simulated worlds", false, true, 0.15),
        ("with vision alone, simulated worlds", false, false, 0.3),
        ("on the real recordings", true, true, 0.10),
    ] {
        if let Some((e, cell)) = worst(real, scan) {
            writeln!(
                s,
                "- {}: median error after convergence ≤ {bound} m {what} — the largest {e:.3} m ({cell})",
                mark(e <= bound)
            )
            .unwrap();
        }
    }
    s
}

/// One goal over the section's cells: met when no cell misses it, else the cells that do.
fn cells_goal_line(
    s: &mut String,
    goal: &str,
    what: &str,
    cells: usize,
    missed: &[String],
    why: &str,
) {
    let mark = if missed.is_empty() {
        "✅ met"
    } else {
        "❌ not met"
    };
    let not = if missed.is_empty() {
        String::new()
    } else {
        format!("; not: {}{why}", missed.join(", "))
    };
    writeln!(
        s,
        "- {mark}: {goal} — {} of {cells} {what}{not}",
        cells - missed.len()
    )
    .unwrap();
}

/// The section's markdown; figures (`track_<name>.svg`) are written to `fig_dir`.
pub fn render(
    o: &TrackingResultsOptions,
    datasets: &[DatasetRuns],
    fig_dir: &std::path::Path,
    elapsed_ms: f64,
) -> Result<String> {
    render_block(o, datasets, fig_dir, elapsed_ms, &blocks::TRACKING)
}

/// [`render`] as `block` (its markers and heading): the tracking section, or a world's
/// beyond the paper.
pub fn render_block(
    o: &TrackingResultsOptions,
    datasets: &[DatasetRuns],
    fig_dir: &std::path::Path,
    elapsed_ms: f64,
    block: &Block,
) -> Result<String> {
    let mut s = String::new();
    preamble(&mut s, o, datasets, elapsed_ms, block);
    runs_table(&mut s, datasets);
    from_truth_table(&mut s, o, datasets);
    kidnap_table(&mut s, o, datasets);
    error_figures(&mut s, datasets, fig_dir)?;
    writeln!(s, "{}\n{}", goals_text(datasets), block.end).unwrap();
    Ok(s)
}

/// The section's heading and its settings: the runs, the filter, the likelihoods.
fn preamble(
    s: &mut String,
    o: &TrackingResultsOptions,
    datasets: &[DatasetRuns],
    elapsed_ms: f64,
    block: &Block,
) {
    writeln!(s, "{}\n{}\n", block.begin, block.heading).unwrap();
    let tracking = vlgloc_core::localizer::TrackingOptions::default();
    writeln!(
        s,
        "Generated by `{}` in {:.1} min; rewritten by that command, kept by `eval-all`. {} runs per dataset of {} consecutive frames each (run r starts at frame r·⌊(N − {})/{}⌋ of the drive, filter seed {} + r), each from {} uniform particles (the global hypotheses); AMCL's motion model ({}), KLD-sampling (ε = 0.05, z = 2.326, bins 0.5 m × 0.5 m × 10°, at least 2,000 particles), α_slow = 0.001, α_fast = 0.1, the injected global hypotheses {}; {}; track-vo-ext and track-vs-ext score the labels' extents in the images too, T = D·S + E + C as VO-ext, from the drives' realistic extents; the scan alone tempered by 1/{}, and fused with the labels as log p_v + (1/λ) log p_s with tracking's λ = {} (not the global step's {}: see the discussion); the estimate is the mean of the particles within 1 m and 1 rad of the mode it tracks, which it keeps unless another outweighs it {}×, and is refined on the scan when there is one. *Converged*: error ≤ {CONVERGED_M} m from that frame to the end of the run.\n",
        o.command,
        elapsed_ms / 6e4,
        o.runs,
        o.frames,
        o.frames,
        o.runs,
        o.seed,
        o.particles,
        motion_noise_text(datasets),
        match o
            .recovery_proposals
            .unwrap_or(tracking.filter.recovery.proposals)
        {
            0 => "drawn uniformly, as AMCL's".to_string(),
            m => format!(
                "drawn by the frame's likelihood from {m} uniform ones (sensor resetting; `--recovery-proposals 0` draws them uniformly, as AMCL)"
            ),
        },
        vision_likelihood_text(o.vision_likelihood, o.detection_temperature),
        tracking.scan_temperature,
        o.lambda.unwrap_or(tracking.lambda),
        vlgloc_core::likelihood::fusion::DEFAULT_LAMBDA,
        o.mode_switch_ratio.unwrap_or(tracking.mode_switch_ratio),
    )
    .unwrap();
}

/// Per dataset and method, the runs from the global hypotheses.
fn runs_table(s: &mut String, datasets: &[DatasetRuns]) {
    writeln!(
        s,
        "| dataset | method | runs converged within {FAST_FRAMES} frames | median frames to converge | median error after convergence [m] | median final error [m] | `converged` at the last frame (runs ending within {CONVERGED_M} m) | frames `converged` more than {CONVERGED_M} m off | ms per frame |\n|---|---|---|---|---|---|---|---|---|"
    )
    .unwrap();
    for d in datasets {
        for m in &d.methods {
            let (said, right) = m.converged_at_end();
            writeln!(
                s,
                "| {} | {} | {:.0}% ({}/{}) | {} | {} | {} | {said}/{right} | {} | {:.0} |",
                d.title,
                m.method.name(),
                100.0 * m.fast_share(),
                fast_runs(&m.runs),
                m.runs.len(),
                opt(m.converge_median(), 0),
                opt(m.after_median(), 3),
                opt(Some(m.final_median()), 3),
                m.converged_wrong(),
                m.ms_per_frame()
            )
            .unwrap();
        }
    }
}

/// The same runs started around their first frame's ground truth.
fn from_truth_table(s: &mut String, o: &TrackingResultsOptions, datasets: &[DatasetRuns]) {
    let [sx, sy, st] = vlgloc_core::localizer::tracker::START_SIGMA;
    writeln!(
        s,
        "\nStarted at the truth: the same runs, each from {} particles around its first frame's ground truth (nav2's initial covariance, σ = {sx} m, {sy} m, {st:.3} rad), not from the global hypotheses; what the filter does once it knows where the robot is:\n",
        o.particles
    )
    .unwrap();
    writeln!(
        s,
        "| dataset | method | runs within {CONVERGED_M} m on every frame | runs converged within {FAST_FRAMES} frames | median error [m] | largest error [m] |\n|---|---|---|---|---|---|"
    )
    .unwrap();
    for d in datasets {
        for m in d.methods.iter().filter(|m| !m.from_truth.is_empty()) {
            let runs = &m.from_truth;
            let errors: Vec<f64> = runs.iter().flat_map(|r| r.errors()).collect();
            writeln!(
                s,
                "| {} | {} | {}/{} | {}/{} | {} | {} |",
                d.title,
                m.method.name(),
                held_runs(runs),
                runs.len(),
                fast_runs(runs),
                runs.len(),
                opt(Some(Stats::of(&errors).median), 3),
                opt(errors.iter().copied().reduce(f64::max), 3),
            )
            .unwrap();
        }
    }
}

/// The kidnapped runs.
fn kidnap_table(s: &mut String, o: &TrackingResultsOptions, datasets: &[DatasetRuns]) {
    writeln!(
        s,
        "\nKidnapped robot (run 0 of each dataset, teleported after frame {} to {} frames further along the drive; its odometry reports no motion across the jump):\n",
        o.kidnap_at + 1,
        o.kidnap_skip
    )
    .unwrap();
    writeln!(
        s,
        "| dataset | method | jump [m] | converged before the kidnap (frames) | frames to recover | global hypotheses injected after it |\n|---|---|---|---|---|---|"
    )
    .unwrap();
    for d in datasets {
        for m in &d.methods {
            if let Some((r, at)) = &m.kidnap {
                let (jump, before, after) = kidnap_cells(r, *at);
                let injected: usize = r.frames[at + 1..].iter().map(|f| f.step.injected).sum();
                writeln!(
                    s,
                    "| {} | {} | {jump:.1} | {} | {} | {injected} |",
                    d.title,
                    m.method.name(),
                    before.map_or("not converged".into(), |k| k.to_string()),
                    after.map_or("not within the run".into(), |k| k.to_string()),
                )
                .unwrap();
            }
        }
    }
}

/// Each dataset's error against the frame index (run 0 of each method), drawn to
/// `fig_dir/track_<name>.svg` and linked.
fn error_figures(
    s: &mut String,
    datasets: &[DatasetRuns],
    fig_dir: &std::path::Path,
) -> Result<()> {
    let fig_rel = fig_dir
        .file_name()
        .map(|f| f.to_string_lossy().to_string())
        .unwrap_or_default();
    writeln!(
        s,
        "\nError against the frame index (run 0 of each method):\n"
    )
    .unwrap();
    let mut links = vec![];
    for d in datasets {
        let series: Vec<(String, Vec<(f64, f64)>)> = d
            .methods
            .iter()
            .filter_map(|m| {
                let r = m.runs.first()?;
                Some((
                    m.method.name().to_string(),
                    r.frames
                        .iter()
                        .filter_map(|f| f.e_trans.map(|e| ((f.index + 1) as f64, e)))
                        .collect(),
                ))
            })
            .collect();
        if series.is_empty() {
            continue;
        }
        let stem = format!("track_{}", d.name);
        plot::lines(
            &format!("{}: tracking error", d.title),
            "frame",
            "e_trans [m] (clipped at 3 m)",
            &series,
            3.0,
        )
        .write_svg(&fig_dir.join(format!("{stem}.svg")))?;
        links.push(format!("[{}]({fig_rel}/{stem}.svg)", d.title));
    }
    writeln!(s, "{}", links.join(" · ")).unwrap();
    Ok(())
}

/// Put `section` (with its markers) into `results`: in place of the previous one, else
/// before `## Discussion`, else at the end.
pub fn insert_section(results: &str, section: &str) -> String {
    blocks::TRACKING.insert(results, section, None)
}

/// `generated` with the tracking section of `previous`, if it had one.
pub fn keep_section(generated: &str, previous: &str) -> String {
    blocks::TRACKING.keep(generated, previous, None)
}

/// Simulate (or reuse) the worlds, import the logs, track, and write the sections into
/// `o.out`: the paper's worlds (and any other but those beyond the paper) with the logs in
/// the tracking section, each world beyond the paper (the supermarket) in its own block
/// after its section. A section none of `o.worlds` belongs to is left as it is.
pub fn tracking_results(o: &TrackingResultsOptions, progress: &dyn Fn(&str)) -> Result<()> {
    let t0 = Instant::now();
    std::fs::create_dir_all(&o.work).map_err(|e| Error::io(&o.work, e))?;
    let fig_dir = o.out.with_extension("");
    std::fs::create_dir_all(&fig_dir).map_err(|e| Error::io(&fig_dir, e))?;
    let (beyond, paper): (Vec<Env>, Vec<Env>) =
        o.worlds.iter().partition(|e| Env::BEYOND_PAPER.contains(e));
    let mut results = std::fs::read_to_string(&o.out).unwrap_or_default();
    if !paper.is_empty() {
        let mut datasets = track_worlds(o, &paper, progress)?;
        datasets.extend(track_logs(o, progress)?);
        let section = render(o, &datasets, &fig_dir, t0.elapsed().as_secs_f64() * 1e3)?;
        results = insert_section(&results, &section);
    }
    for env in beyond {
        let t = Instant::now();
        let datasets = track_worlds(o, &[env], progress)?;
        let (block, after) = beyond_block(env);
        let ms = t.elapsed().as_secs_f64() * 1e3;
        let section = render_block(o, &datasets, &fig_dir, ms, &block)?;
        results = block.insert(&results, &section, Some(&after));
    }
    write_atomic(&o.out, results.as_bytes())
}

/// The tracking block of a world beyond the paper, and the section it follows.
fn beyond_block(env: Env) -> (Block, Block) {
    match env {
        Env::Supermarket => (blocks::SUPERMARKET_TRACKING, blocks::SUPERMARKET),
        _ => (blocks::TRACKING, blocks::TRACKING),
    }
}

/// Each of `worlds` simulated (or its dataset reused) and tracked.
fn track_worlds(
    o: &TrackingResultsOptions,
    worlds: &[Env],
    progress: &dyn Fn(&str),
) -> Result<Vec<DatasetRuns>> {
    let mut datasets = vec![];
    for &env in worlds {
        let dir = o.work.join(env.name());
        if !dir.join(vlgloc_sim::dataset::format::DATASET_FILE).exists() {
            simulate(&SimParams::new(env, o.seed, o.sim_frames), &dir, None)?;
        }
        let ds = Dataset::load(&dir)?;
        datasets.push(track_dataset(&ds, &o.methods, o, progress)?);
    }
    Ok(datasets)
}

/// The CARMEN logs of the data directory imported (or reused) and tracked with MCL.
fn track_logs(o: &TrackingResultsOptions, progress: &dyn Fn(&str)) -> Result<Vec<DatasetRuns>> {
    let mut datasets = vec![];
    if !o.methods.contains(&Method::TrackMcl) {
        return Ok(datasets);
    }
    for log in ["intel", "csail"] {
        let Some(path) = o
            .carmen_dir
            .as_ref()
            .map(|d| d.join(format!("{log}.log.gz")))
            .filter(|p| p.exists())
        else {
            continue;
        };
        let dir = o.work.join(log);
        if !dir.join(vlgloc_sim::dataset::format::DATASET_FILE).exists() {
            vlgloc_sim::dataset::carmen::import(&path, &dir, &Default::default())?;
        }
        let ds = Dataset::load(&dir)?;
        datasets.push(track_dataset(&ds, &[Method::TrackMcl], o, progress)?);
    }
    Ok(datasets)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_section_replaces_its_predecessor_and_leaves_the_rest_alone() {
        let doc = "# R\n\n| a |\n\n## Discussion\n\nnotes\n";
        let one = insert_section(doc, &format!("{BEGIN}\nfirst\n{END}"));
        assert_eq!(
            one,
            format!("# R\n\n| a |\n\n{BEGIN}\nfirst\n{END}\n\n## Discussion\n\nnotes\n")
        );
        let two = insert_section(&one, &format!("{BEGIN}\nsecond\n{END}\n"));
        assert_eq!(two, one.replace("first", "second"));
        // eval-all regenerates the rest and keeps the section.
        assert_eq!(keep_section(doc, &two), two);
        assert_eq!(keep_section(doc, doc), doc);
    }
}
