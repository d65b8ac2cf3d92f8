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

use crate::eval::ablate::{AblationReport, ablate, ablation_markdown};
use crate::eval::advisor_check::{AdvisorCheck, check_top_suggestion};
use crate::eval::plot::dataset_overview;
use crate::eval::report::{bar_figures, cdf_figures, median_table, paper_table, write_report};
use crate::eval::run::{EvalReport, EvalSettings, Evaluator, Method, RunOptions};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;
use vlgloc_core::files::write_atomic;
use vlgloc_core::localizer::ExcludeMode;
use vlgloc_core::{Error, Result};
use vlgloc_sim::dataset::format::Dataset;
use vlgloc_sim::dataset::from_sim::{SimParams, simulate};
use vlgloc_sim::sim::sensors::recognizer::PerceptionModel;
use vlgloc_sim::sim::world::Env;

/// The scan methods run on the real logs, and the answer beside them.
const REAL_METHODS: [Method; 2] = [Method::Mcl, Method::Cbgl];
const REAL_ANSWERS: [Method; 1] = [Method::MclRefined];

/// The goals of the answers (issue 13): VO rescore at most half the paper's VO median
/// error on every world, refined MCL's median on the real logs at most 5 cm, and at least
/// 80% of the frames inside the answer's 3-σ ellipsoid.
const GOAL_VO_RATIO: f64 = 0.5;
const GOAL_REAL_MEDIAN_M: f64 = 0.05;
const GOAL_CALIBRATION: f64 = 0.8;

/// Below the simulated worlds' tables: what their last rows are.
const ANSWERS_NOTE: &str = "The rows after the paper's four are beyond the paper: the localizer's default answers on the same frames and hypotheses. *MCL refined* and *VLG-Loc (VS) refined* refine the argmax on the continuous pose (Levenberg–Marquardt on the scan's likelihood field, the vision term held at its value); *VLG-Loc (VO) rescore* rescores the near-ties with more rays, walls occluding and a detection model that counts what was not reported (`--estimator rescore`, the vision default). The paper's rows keep its estimators (`--estimator ties`, argmax, `--no-refine`). Goals and the covariances' calibration: [Beyond the paper](#beyond-the-paper-the-answers-a-robot-acts-on).";

const BEGIN: &str = "<!-- discussion:begin -->";
const END: &str = "<!-- discussion:end -->";

/// The paper's Table (translational / rotational error, mean ± std), for comparison.
pub const PAPER_TABLE: &str = "| method | UG/UA | UG/DA | DG/UA | DG/DA | Retail | Retail (subst.) |
|---|---|---|---|---|---|---|
| MCL | 6.94±3.71 / 1.82±1.05 | 3.39±4.01 / 1.29±1.48 | 2.15±3.49 / 0.62±1.04 | 2.26±3.89 / 0.61±1.05 | 1.97±2.05 / 1.01±1.11 | 0.69±1.11 / 0.42±0.94 |
| CBGL | 6.90±3.99 / 1.69±1.10 | 3.62±4.10 / 1.17±1.25 | 1.68±2.91 / 0.70±1.01 | 2.11±3.43 / 0.64±0.89 | 2.31±1.98 / 1.26±1.14 | 1.97±1.81 / 1.02±1.06 |
| VLG-Loc (VO) | 11.62±3.89 / 1.78±0.76 | 1.08±0.62 / 0.24±0.14 | 2.36±2.22 / 0.63±0.76 | 1.65±1.96 / 0.33±0.51 | 1.08±0.78 / 0.46±0.49 | 0.43±0.23 / 0.17±0.16 |
| VLG-Loc (VS) | 9.39±3.53 / 1.82±1.05 | 0.21±0.28 / 0.03±0.03 | 0.67±1.69 / 0.21±0.72 | 0.62±1.43 / 0.12±0.44 | 0.52±0.92 / 0.19±0.52 | 0.18±0.41 / 0.09±0.42 |
";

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

struct Timed<T> {
    value: T,
    ms: f64,
}

fn timed<T>(f: impl FnOnce() -> Result<T>) -> Result<Timed<T>> {
    let t = Instant::now();
    let value = f()?;
    Ok(Timed {
        value,
        ms: t.elapsed().as_secs_f64() * 1e3,
    })
}

/// One dataset's evaluation: the paper's methods, and the localizer's answers on the same
/// frames and hypotheses.
struct Evaluated {
    /// A simulated world, or `None` for a real log.
    env: Option<Env>,
    /// The world's name or the log's.
    name: String,
    /// Simulating the world, ms.
    sim_ms: Option<f64>,
    paper: Timed<EvalReport>,
    answers: Timed<EvalReport>,
}

impl Evaluated {
    /// The column heading: the paper's name of a world, a log's name.
    fn title(&self) -> &str {
        self.env.map_or(self.name.as_str(), |e| e.title())
    }

    /// The paper's methods and the answers in one report (for the tables).
    fn both(&self) -> EvalReport {
        let mut r = self.paper.value.clone();
        r.methods.extend(self.answers.value.methods.iter().cloned());
        r.frames.extend(self.answers.value.frames.iter().cloned());
        r
    }
}

/// Evaluate `paper` then `answers` on `ds` with one prepared map.
fn evaluate_both(
    ds: &Dataset,
    settings: &EvalSettings,
    paper: &[Method],
    answers: &[Method],
    name: &str,
    progress: Progress,
) -> Result<(Timed<EvalReport>, Timed<EvalReport>)> {
    let all: Vec<Method> = paper.iter().chain(answers).copied().collect();
    let t = Instant::now();
    let ev = Evaluator::new(ds, settings.clone(), &all)?;
    let prepare_ms = t.elapsed().as_secs_f64() * 1e3;
    let n = all.len();
    let p = timed(|| ev.run(paper, &[], &|d, f| progress(name, d * paper.len(), f * n)))?;
    let a = timed(|| {
        ev.run(answers, &[], &|d, f| {
            progress(name, f * paper.len() + d * answers.len(), f * n)
        })
    })?;
    // Preparing the map counts towards the paper's run, as when it ran alone.
    let p = Timed {
        ms: p.ms + prepare_ms,
        value: p.value,
    };
    Ok((p, a))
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

pub fn eval_all(o: &EvalAllOptions, progress: Progress) -> Result<()> {
    let t_all = Instant::now();
    std::fs::create_dir_all(&o.work).map_err(|e| Error::io(&o.work, e))?;
    let fig_dir = o.out.with_extension("");
    std::fs::create_dir_all(&fig_dir).map_err(|e| Error::io(&fig_dir, e))?;
    let settings = EvalSettings {
        hypotheses: o.hypotheses,
        seed: o.seed,
        frames: Some(o.frames),
        ..Default::default()
    };

    // 1. Simulated worlds.
    let mut worlds: Vec<Evaluated> = vec![];
    for env in Env::PAPER {
        let dir = o.work.join(env.name());
        let sim = timed(|| simulate(&SimParams::new(env, o.seed, o.sim_frames), &dir, None))?;
        let ds = Dataset::load(&dir)?;
        dataset_overview(&ds)?.write(&dir.join("overview"))?;
        let name = format!("eval {}", env.name());
        let (report, answers) = evaluate_both(
            &ds,
            &settings,
            &Method::ALL,
            &Method::ANSWERS,
            &name,
            progress,
        )?;
        write_report(&report.value, &dir.join("eval"))?;
        write_report(&answers.value, &dir.join("eval-answers"))?;
        let (t, r) = cdf_figures(&report.value);
        t.write_svg(&fig_dir.join(format!("cdf_trans_{}.svg", env.name())))?;
        r.write_svg(&fig_dir.join(format!("cdf_rot_{}.svg", env.name())))?;
        std::fs::copy(
            dir.join("overview.png"),
            fig_dir.join(format!("map_{}.png", env.name())),
        )
        .map_err(|e| Error::io(dir.join("overview.png"), e))?;
        worlds.push(Evaluated {
            env: Some(env),
            name: env.name().to_string(),
            sim_ms: Some(sim.ms),
            paper: report,
            answers,
        });
    }
    let sim_reports: Vec<&EvalReport> = worlds.iter().map(|w| &w.paper.value).collect();
    let (bt, br) = bar_figures(&sim_reports, &Method::ALL);
    bt.write(&fig_dir.join("bars_trans"))?;
    br.write(&fig_dir.join("bars_rot"))?;

    // 2. Real scans.
    let mut real: Vec<Evaluated> = vec![];
    let mut real_missing = vec![];
    for log in ["intel", "csail"] {
        let path = o
            .carmen_dir
            .as_ref()
            .map(|d| d.join(format!("{log}.log.gz")));
        match path.filter(|p| p.exists()) {
            Some(path) => {
                let dir = o.work.join(log);
                vlgloc_sim::dataset::carmen::import(&path, &dir, &Default::default())?;
                let ds = Dataset::load(&dir)?;
                dataset_overview(&ds)?.write(&dir.join("overview"))?;
                let name = format!("eval {log}");
                let (report, answers) = evaluate_both(
                    &ds,
                    &settings,
                    &REAL_METHODS,
                    &REAL_ANSWERS,
                    &name,
                    progress,
                )?;
                write_report(&report.value, &dir.join("eval"))?;
                write_report(&answers.value, &dir.join("eval-answers"))?;
                let (t, _) = cdf_figures(&report.value);
                t.write_svg(&fig_dir.join(format!("cdf_trans_{log}.svg")))?;
                std::fs::copy(
                    dir.join("overview.png"),
                    fig_dir.join(format!("map_{log}.png")),
                )
                .map_err(|e| Error::io(dir.join("overview.png"), e))?;
                real.push(Evaluated {
                    env: None,
                    name: log.to_string(),
                    sim_ms: None,
                    paper: report,
                    answers,
                });
            }
            None => real_missing.push(log),
        }
    }

    // 3. Ablation on the retail store.
    let retail = Dataset::load(&o.work.join(Env::Retail.name()))?;
    let abl = timed(|| {
        ablate(&retail, &settings, Method::Vo, &|d, n| {
            progress("ablate retail", d, n)
        })
    })?;

    // 4. Snack sweep.
    let mut sweep = vec![];
    let t_sweep = Instant::now();
    for (k, &p) in o.sweep.iter().enumerate() {
        let dir = o
            .work
            .join(format!("retail-snack-{:02}", (p * 100.0).round() as u32));
        let mut params = SimParams::new(Env::Retail, o.seed, o.sim_frames);
        params.perception = Some(
            PerceptionModel::for_env(Env::Retail)
                .with_confusion("gum", "snack", p)
                .with_confusion("chocolate", "snack", p),
        );
        simulate(&params, &dir, None)?;
        let ds = Dataset::load(&dir)?;
        let ev = Evaluator::new(&ds, settings.clone(), &[Method::Vo])?;
        // Four VO runs per rate: as is, without `snack` (unlabel, remove), the advisor's edit.
        let runs = 4 * o.sweep.len();
        let step = |j: usize| {
            move |d: usize, n: usize| progress("snack sweep", (4 * k + j) * n + d, runs * n)
        };
        let with = ev.run(&[Method::Vo], &[], &step(0))?;
        let snack = vec!["snack".to_string()];
        let without = ev.run(&[Method::Vo], &snack, &step(1))?;
        let removed = ev.run_with(
            &[Method::Vo],
            &RunOptions {
                exclude_labels: snack,
                exclude_mode: ExcludeMode::Remove,
                log: None,
            },
            &step(2),
        )?;
        let advisor = check_top_suggestion(&ev, &settings, &step(3))?;
        let vo = |r: &EvalReport| r.summary(Method::Vo).expect("ran").clone();
        sweep.push(SweepPoint {
            p,
            with_snack: vo(&with),
            without_snack: vo(&without),
            without_snack_removed: vo(&removed),
            snack_precision: snack_precision(&ds, &settings),
            advisor,
        });
    }
    let sweep_ms = t_sweep.elapsed().as_secs_f64() * 1e3;

    // 5. Extents.
    let mut extents = vec![];
    for w in &worlds {
        let Some(env) = w.env else { continue };
        let name = format!("extents {}", env.name());
        extents.push(crate::eval::results::extents::measure_world(
            env,
            &w.paper.value,
            &o.work,
            o.seed,
            o.sim_frames,
            &settings,
            &|d, n| progress(&name, d, n),
        )?);
    }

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
    let md = crate::eval::results::tracking::keep_section(&md, &previous);
    write_atomic(&o.out, md.as_bytes())
}

/// Share of `snack` reports that are true, over the evaluated frames.
fn snack_precision(ds: &Dataset, settings: &EvalSettings) -> f64 {
    let (mut n, mut ok) = (0usize, 0usize);
    for i in crate::eval::run::select_frames(ds.frames.len(), settings.frames) {
        let f = &ds.frames[i];
        if let (Some(d), Some(v)) = (&f.detections, &f.visible) {
            for (c, cam) in d.cameras.iter().enumerate() {
                if cam.iter().any(|l| l == "snack") {
                    n += 1;
                    if v[c].iter().any(|l| l == "snack") {
                        ok += 1;
                    }
                }
            }
        }
    }
    ok as f64 / n.max(1) as f64
}

/// Replace the discussion block of `generated` by the one in `previous`, if it has one.
pub fn keep_discussion(generated: &str, previous: &str) -> String {
    let block = |s: &str| -> Option<(usize, usize)> {
        let a = s.find(BEGIN)?;
        let b = s[a..].find(END)? + a + END.len();
        Some((a, b))
    };
    match (block(generated), block(previous)) {
        (Some((a, b)), Some((pa, pb))) => {
            format!(
                "{}{}{}",
                &generated[..a],
                &previous[pa..pb],
                &generated[b..]
            )
        }
        _ => generated.to_string(),
    }
}

/// Links from the results file to its figures.
struct Links<'a> {
    fig_dir: &'a Path,
    out: &'a Path,
}

impl Links<'_> {
    /// `name` in the figure folder, relative to the results file's folder.
    fn to(&self, name: &str) -> String {
        let dir = self
            .fig_dir
            .strip_prefix(self.out.parent().unwrap_or(Path::new("")))
            .unwrap_or(self.fig_dir);
        format!("{}/{name}", dir.display())
    }
}

/// Everything the evaluation measured, for the results file.
struct Outcome<'a> {
    worlds: &'a [Evaluated],
    real: &'a [Evaluated],
    real_missing: &'a [&'a str],
    abl: &'a Timed<AblationReport>,
    sweep: &'a [SweepPoint],
    sweep_ms: f64,
    extents: &'a [crate::eval::results::extents::WorldExtents],
    total_ms: f64,
}

impl Outcome<'_> {
    /// Mean translational error of `m` in `env` (NaN when it did not run).
    fn e_trans(&self, env: Env, m: Method) -> f64 {
        self.worlds
            .iter()
            .find(|w| w.env == Some(env))
            .and_then(|w| w.paper.value.summary(m))
            .map_or(f64::NAN, |x| x.e_trans.mean)
    }
}

fn check(s: &mut String, ok: bool, what: &str, evidence: String) {
    let _ = writeln!(
        s,
        "- {} {what} — {evidence}",
        if ok { "✅ agrees:" } else { "❌ differs:" }
    );
}

/// The results file: each section in turn.
fn render(o: &EvalAllOptions, r: &Outcome, fig_dir: &Path) -> String {
    let links = Links {
        fig_dir,
        out: &o.out,
    };
    [
        header_section(o, r.total_ms),
        settings_section(o),
        simulated_worlds_section(o, r.worlds, &links),
        real_scans_section(r.real, r.real_missing, &links),
        ablation_section(&r.abl.value),
        sensitivity_section(r.sweep),
        pattern_section(r),
        answers_section(r),
        crate::eval::results::extents::extents_section(r.extents),
        timings_section(r),
        discussion_section(),
    ]
    .concat()
}

fn header_section(o: &EvalAllOptions, total_ms: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Results\n");
    let _ = writeln!(
        s,
        "Generated by `{}` in {:.1} min on this project's 2-core machine. Everything below except the discussion is rewritten by that command; the discussion (between the `discussion` markers) is kept.\n",
        o.command,
        total_ms / 60e3
    );
    s
}

fn settings_section(o: &EvalAllOptions) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Settings: {} frames simulated per world (one every 1–2 s along a drive through the free space), {} of them evaluated (evenly spaced), {} hypotheses per frame shared by MCL, VO and VS (frame i uses seed {} + i), CBGL with dl = 15 positions/m², da = 32 orientations, k = 10 refined. Errors: e_trans = Euclidean distance [m], e_rot = |wrap(θ̂ − θ)| [rad]; mean ± population std over the frames.\n",
        o.sim_frames, o.frames, o.hypotheses, o.seed
    );
    s
}

/// The tables of the simulated worlds beside the paper's, the bar charts and one row per
/// world with its size and figures.
fn simulated_worlds_section(o: &EvalAllOptions, worlds: &[Evaluated], links: &Links) -> String {
    let mut s = String::new();
    let both: Vec<EvalReport> = worlds.iter().map(Evaluated::both).collect();
    let reports: Vec<&EvalReport> = both.iter().collect();
    let rows: Vec<Method> = Method::ALL
        .iter()
        .chain(&Method::ANSWERS)
        .copied()
        .collect();
    let _ = writeln!(s, "## Simulated worlds\n");
    let _ = writeln!(
        s,
        "Translational error [m] / rotational error [rad], mean ± std (this reproduction):\n"
    );
    s.push_str(&paper_table(&reports, &rows));
    let _ = writeln!(s, "\nThe paper's table, for comparison:\n");
    s.push_str(PAPER_TABLE);
    let _ = writeln!(
        s,
        "\nMedian e_trans / median e_rot (share of frames within {} m and {} rad):\n",
        crate::eval::metrics::SUCCESS_TRANS_M,
        crate::eval::metrics::SUCCESS_ROT_RAD
    );
    s.push_str(&median_table(&reports, &rows));
    let _ = writeln!(s, "\n{ANSWERS_NOTE}");
    let _ = writeln!(
        s,
        "\n![translational error]({}) ![rotational error]({})\n",
        links.to("bars_trans.svg"),
        links.to("bars_rot.svg")
    );
    let _ = writeln!(
        s,
        "| world | size | free area | labels (footprints) | map | error CDFs |\n|---|---|---|---|---|---|"
    );
    for w in worlds {
        let Some(env) = &w.env else { continue };
        let r = &w.paper;
        let ds_dir = o.work.join(env.name());
        let (labels, fps) = vlgloc_core::map::MapDir::load(&ds_dir.join("map"))
            .map(|m| (m.footprints.labels().len(), m.footprints.footprints.len()))
            .unwrap_or((0, 0));
        let w = vlgloc_sim::sim::world::generate(*env);
        let _ = writeln!(
            s,
            "| {} (`{}`) | {:.0} m × {:.0} m | {:.0} m² | {labels} ({fps}) | [map]({}) | [trans]({}) [rot]({}) |",
            env.title(),
            env.name(),
            w.floor.width(),
            w.floor.height(),
            r.value.free_area_m2,
            links.to(&format!("map_{}.png", env.name())),
            links.to(&format!("cdf_trans_{}.svg", env.name())),
            links.to(&format!("cdf_rot_{}.svg", env.name())),
        );
    }
    s
}

/// The scan-only methods on the CARMEN logs, or why they were skipped.
fn real_scans_section(real: &[Evaluated], real_missing: &[&str], links: &Links) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "\n## Real scans (Radish CARMEN logs)\n");
    if real.is_empty() {
        let _ = writeln!(s, "Skipped: the logs were not found (`--carmen-dir`).\n");
        return s;
    }
    let _ = writeln!(
        s,
        "Scan-only methods on real sensor noise: the map is built from the corrected poses (mapping with known poses), which are also the ground truth; 180° field of view.\n"
    );
    let both: Vec<EvalReport> = real.iter().map(Evaluated::both).collect();
    let rs: Vec<&EvalReport> = both.iter().collect();
    let rows: Vec<Method> = REAL_METHODS.iter().chain(&REAL_ANSWERS).copied().collect();
    s.push_str(&paper_table(&rs, &rows));
    s.push('\n');
    s.push_str(&median_table(&rs, &rows));
    let _ = writeln!(s);
    for e in real {
        let (log, r) = (&e.name, &e.paper);
        let _ = writeln!(
            s,
            "- `{log}`: {} scans, {:.0} m² free; [map]({}), [CDF]({})",
            r.value.frames_available,
            r.value.free_area_m2,
            links.to(&format!("map_{log}.png")),
            links.to(&format!("cdf_trans_{log}.svg"))
        );
    }
    for m in real_missing {
        let _ = writeln!(s, "- `{m}`: not found, skipped");
    }
    s
}

fn ablation_section(a: &AblationReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\n## Ablation: {} without each label ({})\n",
        a.method.title(),
        a.title
    );
    let _ = writeln!(
        s,
        "Each label of the map removed from the detections in turn (`vlgloc ablate`), most helpful removal first. \"reported in\": share of (frame, camera) detections naming the label; \"reports correct\": share of those where the camera truly saw it.\n"
    );
    s.push_str(&ablation_markdown(a));
    s
}

/// The snack sweep: VO with and without `snack` (both exclude modes) at each confusion rate,
/// then the advisor's top suggestion on each variant, predicted and replayed.
fn sensitivity_section(sweep: &[SweepPoint]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\n### Sensitivity: how often `gum` and `chocolate` are reported as `snack`\n"
    );
    let _ = writeln!(
        s,
        "The retail world resimulated with each confusion rate (everything else equal); VO with and without `snack`. *unlabel* (`--exclude-mode unlabel`, the default): `snack` leaves the detections and the prompt, its footprints stay as unlabeled solids that still block the cameras. *remove* (`--exclude-mode remove`): its footprints leave the map too, and rays pass to what lies behind.\n"
    );
    s.push_str("| P(gum→snack) = P(chocolate→snack) | `snack` reports correct | VO | VO without `snack` (unlabel) | Δ e_trans [m] | VO without `snack` (remove) | Δ e_trans [m] |\n|---|---|---|---|---|---|---|\n");
    for p in sweep {
        let base = p.with_snack.e_trans.mean;
        let _ = writeln!(
            s,
            "| {:.1} | {:.0}% | {} | {} | {:+.2} | {} | {:+.2} |",
            p.p,
            100.0 * p.snack_precision,
            p.with_snack.paper_cell(),
            p.without_snack.paper_cell(),
            p.without_snack.e_trans.mean - base,
            p.without_snack_removed.paper_cell(),
            p.without_snack_removed.e_trans.mean - base
        );
    }
    s.push_str(&advisor_section(sweep));
    s
}

/// The advisor on each sweep variant: its top suggestions, and the covered one's predicted
/// change of VO's error beside the change measured by replaying it.
fn advisor_section(sweep: &[SweepPoint]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "\n### The map advisor, checked\n");
    let _ = writeln!(
        s,
        "On each variant, `vlgloc advise --dataset <variant> --frames F` (F: the frames evaluated) (its perception settings as the confusion model, 0.25 m × 16 headings, 32 draws per pose) predicts VO's mean e_trans at the evaluated frames' true poses before and after each candidate edit. The top suggestion the evidence covers (a `merge` or a `drop`) is then replayed: a drop as the exclusion (unlabel), a merge as the relabel on the map with the same renaming of the recorded reports; VO runs again on the same frames and hypotheses. A `split` or `label_face` is not replayed: it needs the recognizer's reports of a label it was never asked for.\n"
    );
    s.push_str("| P | suggestions (rank order) | replayed | predicted e_trans [m] | measured e_trans [m] | predicted Δ | measured Δ |\n|---|---|---|---|---|---|---|\n");
    let edit = |kind: &str, labels: &[String]| format!("{kind} {}", labels.join(" / "));
    for p in sweep {
        let a = &p.advisor;
        let ranked: Vec<String> = a.ranked.iter().map(|(k, l)| edit(k, l)).collect();
        let measured_before = p.with_snack.e_trans.mean;
        match &a.top {
            Some(t) => {
                let measured_after = t.measured_after.as_ref().map(|m| m.e_trans.mean);
                let _ = writeln!(
                    s,
                    "| {:.1} | {} | {} | {:.2} → {:.2} | {:.2} → {} | {:+.2} | {} |",
                    p.p,
                    ranked.join("; "),
                    edit(t.kind, &t.labels),
                    a.predicted_before_m,
                    t.predicted_after_m,
                    measured_before,
                    measured_after.map_or("—".into(), |m| format!("{m:.2}")),
                    t.predicted_after_m - a.predicted_before_m,
                    measured_after.map_or("—".into(), |m| format!("{:+.2}", m - measured_before)),
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "| {:.1} | {} | none | {:.2} | {:.2} | — | — |",
                    p.p,
                    if ranked.is_empty() {
                        "none".to_string()
                    } else {
                        ranked.join("; ")
                    },
                    a.predicted_before_m,
                    measured_before
                );
            }
        }
    }
    if let Some(t) = sweep.last().and_then(|p| p.advisor.top.as_ref()) {
        let _ = writeln!(
            s,
            "\nAt P = {:.1} the advisor says: {}",
            sweep.last().map_or(0.0, |p| p.p),
            t.sentence
        );
    }
    s
}

/// Automatic checks of the paper's pattern.
fn pattern_section(r: &Outcome) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "\n## The paper's pattern, checked\n");
    check_scan_methods_fail(&mut s, r);
    check_vo_prefers_distinct_appearance(&mut s, r);
    check_vs_is_best(&mut s, r);
    check_all_poor_in_ug_ua(&mut s, r);
    check_snack(&mut s, &r.abl.value, r.sweep);
    s
}

fn check_scan_methods_fail(s: &mut String, r: &Outcome) {
    for env in [Env::UgUa, Env::UgDa] {
        let (a, b) = (r.e_trans(env, Method::Mcl), r.e_trans(env, Method::Cbgl));
        check(
            s,
            a > 1.0 && b > 1.0,
            &format!("scan methods fail by metres in {}", env.title()),
            format!("MCL {a:.2} m, CBGL {b:.2} m"),
        );
    }
}

fn check_vo_prefers_distinct_appearance(s: &mut String, r: &Outcome) {
    let pairs = [
        (Env::UgDa, Env::UgUa),
        (Env::DgDa, Env::DgUa),
        (Env::RetailSubst, Env::Retail),
    ];
    for (da, ua) in pairs {
        let (x, y) = (r.e_trans(da, Method::Vo), r.e_trans(ua, Method::Vo));
        check(
            s,
            x < y,
            &format!(
                "VO is better with distinct appearance ({} vs {})",
                da.title(),
                ua.title()
            ),
            format!("{x:.2} m vs {y:.2} m"),
        );
    }
}

fn check_vs_is_best(s: &mut String, r: &Outcome) {
    for env in [Env::UgDa, Env::DgUa, Env::DgDa, Env::Retail] {
        let vs = r.e_trans(env, Method::Vs);
        let best = Method::ALL
            .iter()
            .map(|&m| (m, r.e_trans(env, m)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .expect("methods");
        check(
            s,
            best.0 == Method::Vs,
            &format!("VS is best in {}", env.title()),
            format!("VS {vs:.2} m; best {} {:.2} m", best.0.title(), best.1),
        );
    }
}

fn check_all_poor_in_ug_ua(s: &mut String, r: &Outcome) {
    let worst_ok = Method::ALL.iter().all(|&m| r.e_trans(Env::UgUa, m) > 2.0);
    check(
        s,
        worst_ok,
        "everything is poor in UG/UA",
        Method::ALL
            .iter()
            .map(|&m| format!("{} {:.2} m", m.title(), r.e_trans(Env::UgUa, m)))
            .collect::<Vec<_>>()
            .join(", "),
    );
}

/// Removing the over-abstract `snack`: at the default rates (ablation) and in the sweep.
fn check_snack(s: &mut String, a: &AblationReport, sweep: &[SweepPoint]) {
    if let Some(r) = a.rows.iter().find(|r| r.label == "snack") {
        check(
            s,
            r.delta_trans_m < 0.0,
            "removing the over-abstract `snack` helps VO (default confusion rates)",
            format!(
                "Δ e_trans {:+.2} m; `snack` reports {:.0}% correct",
                r.delta_trans_m,
                100.0 * r.precision.unwrap_or(f64::NAN)
            ),
        );
    }
    check_exclusion_helps(s, sweep, "unlabel", |p| &p.without_snack);
    check_exclusion_helps(s, sweep, "remove: its footprints gone too", |p| {
        &p.without_snack_removed
    });
    if let Some(p) = sweep.last() {
        let top = p.advisor.ranked.first();
        check(
            s,
            top.is_some_and(|(_, l)| l.iter().any(|l| l == "snack")),
            &format!(
                "the advisor finds the `snack` problem by itself (P = {:.1})",
                p.p
            ),
            match top {
                Some((k, l)) => format!("its top suggestion: {k} {}", l.join(" / ")),
                None => "no suggestion".into(),
            },
        );
    }
}

/// Whether excluding `snack` (in one exclude mode, `without`) helps at some rate of the sweep.
fn check_exclusion_helps(
    s: &mut String,
    sweep: &[SweepPoint],
    mode: &str,
    without: fn(&SweepPoint) -> &crate::eval::run::MethodSummary,
) {
    let delta = |p: &SweepPoint| without(p).e_trans.mean - p.with_snack.e_trans.mean;
    let first = sweep.iter().find(|p| delta(p) < 0.0);
    check(
        s,
        first.is_some(),
        &format!("removing `snack` ({mode}) helps once it is confused often enough"),
        match first {
            Some(p) => format!(
                "first at P = {:.1} in the sweep (Δ e_trans {:+.2} m, `snack` reports {:.0}% correct)",
                p.p,
                delta(p),
                100.0 * p.snack_precision
            ),
            None => "not at any rate of the sweep".into(),
        },
    );
}

fn timings_section(r: &Outcome) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "\n## Timings\n");
    let _ = writeln!(
        s,
        "Wall-clock on the 2-core machine (shared with other work, so indicative). \"prepare\": map loading, visibility table, likelihood field and CBGL's distance field and lines. Per-frame times are means. CBGL's rule of thumb (Filotheou et al.): about 10 µs × free area [m²] × rays per query.\n"
    );
    s.push_str("| dataset | sim [s] | prepare [s] | table cell [m] | MCL [ms] | CBGL [ms] | CBGL rule of thumb [ms] | VO [ms] | VS [ms] | total [s] |\n|---|---|---|---|---|---|---|---|---|---|\n");
    for w in r.worlds {
        s.push_str(&timing_row(w.title(), w.sim_ms, &w.paper, 360));
    }
    for e in r.real {
        let rays = if e.name == "csail" { 361 } else { 180 };
        s.push_str(&timing_row(&e.name, None, &e.paper, rays));
    }
    let _ = writeln!(
        s,
        "\nThe answers on the same frames and hypotheses (per-frame means; \"total\" is their run, after the paper's methods):\n"
    );
    s.push_str("| dataset | MCL refined [ms] | VO rescore [ms] | VS refined [ms] | total [s] |\n|---|---|---|---|---|\n");
    for e in r.worlds.iter().chain(r.real) {
        s.push_str(&answers_timing_row(e.title(), &e.answers));
    }
    let _ = writeln!(
        s,
        "\nAblation: {:.0} s ({} labels + baseline); sensitivity sweep: {:.0} s; everything: {:.1} min.\n",
        r.abl.ms / 1e3,
        r.abl.value.rows.len(),
        r.sweep_ms / 1e3,
        r.total_ms / 60e3
    );
    s
}

/// One dataset's row of the timings table; `rays` per scan for CBGL's rule of thumb.
fn timing_row(name: &str, sim_ms: Option<f64>, r: &Timed<EvalReport>, rays: usize) -> String {
    let t = |m: Method| {
        r.value
            .summary(m)
            .map_or("—".to_string(), |x| format!("{:.0}", x.time_ms_mean))
    };
    format!(
        "| {name} | {} | {:.1} | {} | {} | {} | {:.0} | {} | {} | {:.0} |\n",
        sim_ms.map_or("—".into(), |v| format!("{:.1}", v / 1e3)),
        r.value.prepare_ms / 1e3,
        r.value.table_cell_m.map_or("—".into(), |c| format!("{c}")),
        t(Method::Mcl),
        t(Method::Cbgl),
        10e-3 * r.value.free_area_m2 * rays as f64,
        t(Method::Vo),
        t(Method::Vs),
        r.ms / 1e3
    )
}

/// The answers against their goals: VO rescore against the paper's VO, what refinement
/// does to MCL and VS, and how often the truth lies inside the answer's 3-σ ellipsoid.
fn answers_section(r: &Outcome) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "\n## Beyond the paper: the answers a robot acts on\n");
    let _ = writeln!(
        s,
        "The localizer's default answers (the last rows of the tables above) on the same frames and hypotheses as the paper's methods. Goals: VO with the new estimator at most {GOAL_VO_RATIO}× the paper's VO median e_trans on every world; refined MCL on the real logs with a median e_trans ≤ {GOAL_REAL_MEDIAN_M} m, and the frames within {} m staying within; at least {:.0}% of the frames inside the answer's 3-σ ellipsoid.\n",
        crate::eval::metrics::SUCCESS_TRANS_M,
        100.0 * GOAL_CALIBRATION
    );
    let median = |e: &Evaluated, m: Method| {
        e.paper
            .value
            .summary(m)
            .or_else(|| e.answers.value.summary(m))
            .filter(|x| x.e_trans.n > 0)
            .map(|x| x.e_trans.median)
    };

    let _ = writeln!(
        s,
        "### VO: the rescore estimator against the paper's average of the ties\n"
    );
    s.push_str("| world | VO median e_trans [m] | VO rescore median e_trans [m] | ratio | goal |\n|---|---|---|---|---|\n");
    let mut vo_ok = true;
    let mut vo_worlds = 0;
    for w in r.worlds {
        let (Some(a), Some(b)) = (median(w, Method::Vo), median(w, Method::VoRescore)) else {
            continue;
        };
        let ratio = b / a;
        let ok = ratio <= GOAL_VO_RATIO;
        vo_ok &= ok;
        vo_worlds += 1;
        let _ = writeln!(
            s,
            "| {} | {a:.2} | {b:.2} | {ratio:.2} | {} |",
            w.title(),
            if ok { "✅" } else { "❌" }
        );
    }

    let _ = writeln!(s, "\n### Refinement\n");
    let _ = writeln!(
        s,
        "Median e_trans of the sampled argmax and of its refinement; frames within {} m before → after, and how many of those that were within left it.\n",
        crate::eval::metrics::SUCCESS_TRANS_M
    );
    s.push_str(
        "| dataset | method | median e_trans [m] | within 0.5 m | left |\n|---|---|---|---|---|\n",
    );
    let mut real_ok = !r.real.is_empty();
    for e in r.worlds.iter().chain(r.real) {
        for (before, after) in [
            (Method::Mcl, Method::MclRefined),
            (Method::Vs, Method::VsRefined),
        ] {
            let Some(p) = refinement_pair(e, before, after) else {
                continue;
            };
            if e.env.is_none() && after == Method::MclRefined {
                real_ok &= p.median_after <= GOAL_REAL_MEDIAN_M && p.left == 0;
            }
            let _ = writeln!(
                s,
                "| {} | {} → {} | {:.3} → {:.3} | {}/{n} → {}/{n} | {} |",
                e.title(),
                before.title(),
                after.title(),
                p.median_before,
                p.median_after,
                p.within_before,
                p.within_after,
                p.left,
                n = p.frames
            );
        }
    }

    let _ = writeln!(s, "\n### Calibration of the covariance\n");
    let _ = writeln!(
        s,
        "Share of frames whose truth lies inside the answer's 3-σ ellipsoid over (x, y, θ), i.e. at Mahalanobis distance ≤ 3 under the answer's `covariance` (θ on the circle: the nearest turn of the heading error); a Gaussian would put 97% inside. Goal ≥ {:.0}%. The covariance is the answer's mode's unless the answer is flagged `ambiguous`; then (argmax and refined answers; rescore's covariance spans its candidates already) the other modes among the best 2,000 hypotheses add their second moment about the answer, weighted by their shares, so an answer in the wrong one of the modes can still be honest about its error. A refined answer's modes are weighed by the optima their refinements reached (Laplace's approximation, the scan counted over 30 independent beams), not by the samples that fell in them. The second figure is the share under the mode's covariance alone (the covariance before ambiguous answers spanned their modes), the third the share among the answers not flagged ambiguous.\n",
        100.0 * GOAL_CALIBRATION
    );
    let columns: Vec<&Evaluated> = r.worlds.iter().chain(r.real).collect();
    let _ = write!(s, "| method |");
    for c in &columns {
        let _ = write!(s, " {} |", c.title());
    }
    let _ = write!(s, "\n|---|");
    for _ in &columns {
        s.push_str("---|");
    }
    s.push('\n');
    let mut calibrated = vec![];
    for m in Method::ANSWERS {
        let _ = write!(s, "| {} |", m.title());
        for c in &columns {
            match c.answers.value.summary(m) {
                Some(x) if x.with_covariance > 0 => {
                    let share = x.calibration().expect("frames with a covariance");
                    calibrated.push((m, c.title().to_string(), share));
                    let _ = write!(
                        s,
                        " {:.0}% ({}/{}); {:.0}%; {} |",
                        100.0 * share,
                        x.inside_3_sigma,
                        x.with_covariance,
                        100.0 * x.inside_3_sigma_of_mode as f64 / x.with_covariance as f64,
                        if x.unambiguous > 0 {
                            format!(
                                "{:.0}% ({}/{})",
                                100.0 * x.unambiguous_inside_3_sigma as f64 / x.unambiguous as f64,
                                x.unambiguous_inside_3_sigma,
                                x.unambiguous
                            )
                        } else {
                            "— (0)".to_string()
                        }
                    );
                }
                _ => s.push_str(" — |"),
            }
        }
        s.push('\n');
    }

    let _ = writeln!(s, "\n### Goals, checked\n");
    check_goal(
        &mut s,
        vo_ok && vo_worlds > 0,
        &format!("VO rescore within {GOAL_VO_RATIO}× the paper's VO median on every world"),
        format!("{vo_worlds} worlds; see the first table"),
    );
    check_goal(
        &mut s,
        real_ok,
        &format!(
            "refined MCL on the real logs: median ≤ {GOAL_REAL_MEDIAN_M} m and no frame leaves {} m",
            crate::eval::metrics::SUCCESS_TRANS_M
        ),
        r.real
            .iter()
            .filter_map(|e| {
                refinement_pair(e, Method::Mcl, Method::MclRefined)
                    .map(|p| format!("{} {:.3} m ({} left)", e.title(), p.median_after, p.left))
            })
            .collect::<Vec<_>>()
            .join(", "),
    );
    let short: Vec<String> = calibrated
        .iter()
        .filter(|c| c.2 < GOAL_CALIBRATION)
        .map(|(m, d, share)| format!("{} in {d} {:.0}%", m.title(), 100.0 * share))
        .collect();
    check_goal(
        &mut s,
        !calibrated.is_empty() && short.is_empty(),
        &format!(
            "at least {:.0}% inside the 3-σ ellipsoid for every answer and dataset",
            100.0 * GOAL_CALIBRATION
        ),
        if short.is_empty() {
            format!("{} (answer, dataset) pairs", calibrated.len())
        } else {
            format!("short: {}", short.join(", "))
        },
    );
    s
}

fn check_goal(s: &mut String, ok: bool, what: &str, evidence: String) {
    let _ = writeln!(
        s,
        "- {} {what} — {evidence}",
        if ok { "✅ met:" } else { "❌ not met:" }
    );
}

/// A paper method's frames against its refinement's, frame by frame.
struct RefinementPair {
    frames: usize,
    median_before: f64,
    median_after: f64,
    within_before: usize,
    within_after: usize,
    /// Frames within the success distance before refinement and not after.
    left: usize,
}

fn refinement_pair(e: &Evaluated, before: Method, after: Method) -> Option<RefinementPair> {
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

/// One dataset's row of the answers' timings.
fn answers_timing_row(name: &str, r: &Timed<EvalReport>) -> String {
    let t = |m: Method| {
        r.value
            .summary(m)
            .map_or("—".to_string(), |x| format!("{:.0}", x.time_ms_mean))
    };
    format!(
        "| {name} | {} | {} | {} | {:.0} |\n",
        t(Method::MclRefined),
        t(Method::VoRescore),
        t(Method::VsRefined),
        r.ms / 1e3
    )
}

fn discussion_section() -> String {
    format!(
        "## Discussion\n\n{BEGIN}\n(Write the analysis here; it is kept when the file is regenerated.)\n{END}\n"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::eval::ablate::AblationRow;
    use crate::eval::run::{FrameResult, MethodSummary};
    use vlgloc_core::geometry::Pose2;

    /// A report whose methods err by `e` times 1, 2, 3, 4 metres.
    fn report(dataset: &str, methods: &[Method], e: f64) -> EvalReport {
        let frames: Vec<FrameResult> = methods
            .iter()
            .enumerate()
            .flat_map(|(k, &m)| {
                (0..2).map(move |i| FrameResult {
                    frame: format!("f{i}"),
                    index: i,
                    method: m,
                    estimate: Pose2::new(0.0, 0.0, 0.0),
                    ground_truth: Pose2::new(0.0, 0.0, 0.0),
                    e_trans: e * (k + 1) as f64 * (1.0 + i as f64 * 0.5),
                    e_rot: 0.1 * (k + i) as f64,
                    ties: 1,
                    time_ms: 10.0 * (k + 1) as f64,
                    covariance: Some(vlgloc_core::mcl::covariance::Covariance::diagonal(
                        1.0, 1.0, 1.0,
                    )),
                    // Inside the 3-σ ellipsoid on the first frame only, which is the
                    // unambiguous one.
                    mahalanobis: Some(1.0 + 3.0 * i as f64),
                    // Under the mode's covariance alone, outside on both.
                    mode_mahalanobis: Some(4.0 + i as f64),
                    ambiguous: Some(i > 0),
                })
            })
            .collect();
        EvalReport {
            dataset: dataset.into(),
            title: dataset.to_uppercase(),
            settings: EvalSettings::default(),
            exclude_labels: vec![],
            exclude_mode: Default::default(),
            frames_available: 20,
            frames_used: 2,
            free_area_m2: 42.0,
            table_cell_m: Some(0.1),
            prepare_ms: 1234.0,
            methods: methods
                .iter()
                .map(|&m| MethodSummary::of(m, &frames))
                .collect(),
            skipped: vec![],
            frames,
            elapsed_ms: 5000.0,
        }
    }

    fn timed<T>(value: T, ms: f64) -> Timed<T> {
        Timed { value, ms }
    }

    fn options() -> EvalAllOptions {
        EvalAllOptions {
            out: PathBuf::from("docs/results.md"),
            work: PathBuf::from("/nonexistent/work"),
            sim_frames: 30,
            frames: 2,
            hypotheses: 1000,
            seed: 7,
            carmen_dir: None,
            sweep: vec![0.0, 0.5],
            command: "vlgloc eval-all".into(),
        }
    }

    struct Data {
        worlds: Vec<Evaluated>,
        real: Vec<Evaluated>,
        abl: Timed<AblationReport>,
        sweep: Vec<SweepPoint>,
    }

    fn data() -> Data {
        // The answers err by 0.3 of the paper's methods' scale (VO rescore: 0.2× VO).
        let worlds = Env::PAPER
            .iter()
            .enumerate()
            .map(|(k, &env)| {
                let e = 0.5 + k as f64;
                Evaluated {
                    env: Some(env),
                    name: env.name().into(),
                    sim_ms: Some(300.0),
                    paper: timed(report(env.name(), &Method::ALL, e), 9000.0),
                    answers: timed(report(env.name(), &Method::ANSWERS, 0.3 * e), 4000.0),
                }
            })
            .collect();
        let real = vec![Evaluated {
            env: None,
            name: "intel".into(),
            sim_ms: None,
            paper: timed(report("intel", &REAL_METHODS, 0.2), 7000.0),
            // 0.04 and 0.06 m: median 0.05 m, both within 0.5 m as before.
            answers: timed(report("intel", &REAL_ANSWERS, 0.04), 2000.0),
        }];
        let base = report("retail", &[Method::Vo], 1.0);
        let vo = |e: f64| report("retail", &[Method::Vo], e).methods[0].clone();
        let row = |label: &str, e: f64, precision: Option<f64>| AblationRow {
            label: label.into(),
            footprints: 2,
            reported_share: 0.25,
            precision,
            summary: vo(e),
            delta_trans_m: vo(e).e_trans.mean - base.methods[0].e_trans.mean,
            delta_rot_rad: 0.0,
        };
        let abl = AblationReport {
            dataset: "retail".into(),
            title: "Retail".into(),
            method: Method::Vo,
            baseline: base.methods[0].clone(),
            rows: vec![row("snack", 0.8, Some(0.4)), row("gum", 1.3, None)],
            frames_used: 2,
            settings: EvalSettings::default(),
            elapsed_ms: 1.0,
        };
        let sweep = vec![
            SweepPoint {
                p: 0.0,
                with_snack: vo(1.0),
                without_snack: vo(1.2),
                without_snack_removed: vo(1.3),
                snack_precision: 0.9,
                advisor: AdvisorCheck {
                    predicted_before_m: 0.9,
                    ranked: vec![],
                    top: None,
                    advise_ms: 1.0,
                },
            },
            SweepPoint {
                p: 0.5,
                with_snack: vo(1.5),
                without_snack: vo(1.1),
                without_snack_removed: vo(1.0),
                snack_precision: 0.4,
                advisor: AdvisorCheck {
                    predicted_before_m: 1.4,
                    ranked: vec![("drop", vec!["snack".into()])],
                    top: Some(crate::eval::advisor_check::CheckedSuggestion {
                        kind: "drop",
                        labels: vec!["snack".into()],
                        sentence: "Drop `snack`.".into(),
                        predicted_after_m: 1.2,
                        measured_after: Some(vo(1.1)),
                    }),
                    advise_ms: 1.0,
                },
            },
        ];
        Data {
            worlds,
            real,
            abl: timed(abl, 30_000.0),
            sweep,
        }
    }

    fn outcome<'a>(d: &'a Data, missing: &'a [&'a str]) -> Outcome<'a> {
        Outcome {
            worlds: &d.worlds,
            real: &d.real,
            real_missing: missing,
            abl: &d.abl,
            sweep: &d.sweep,
            sweep_ms: 60_000.0,
            extents: &[],
            total_ms: 600_000.0,
        }
    }

    #[test]
    fn sections_come_in_order() {
        let (o, d) = (options(), data());
        let md = render(&o, &outcome(&d, &["csail"]), Path::new("docs/results"));
        let at = |h: &str| md.find(h).unwrap_or_else(|| panic!("{h} missing"));
        let order = [
            "# Results\n",
            "Settings: 30 frames",
            "## Simulated worlds",
            "## Real scans",
            "## Ablation: VLG-Loc (VO) without each label (Retail)",
            "### Sensitivity",
            "## The paper's pattern, checked",
            "## Beyond the paper: the answers a robot acts on",
            "## Beyond the paper: where in the image (extents)",
            "## Timings",
            "## Discussion",
        ];
        assert!(order.windows(2).all(|w| at(w[0]) < at(w[1])));
        assert!(md.contains("](results/map_ug-ua.png)"));
        assert!(md.contains("- `csail`: not found, skipped\n"));
        assert!(md.ends_with(&format!("{END}\n")));
    }

    #[test]
    fn real_scans_say_when_skipped() {
        let links = Links {
            fig_dir: Path::new("docs/results"),
            out: Path::new("docs/results.md"),
        };
        assert_eq!(
            real_scans_section(&[], &["intel", "csail"], &links),
            "\n## Real scans (Radish CARMEN logs)\n\nSkipped: the logs were not found (`--carmen-dir`).\n\n"
        );
        let d = data();
        let s = real_scans_section(&d.real, &[], &links);
        assert!(s.contains("- `intel`: 20 scans, 42 m² free; [map](results/map_intel.png), [CDF](results/cdf_trans_intel.svg)\n"), "{s}");
    }

    #[test]
    fn the_sweep_table_and_its_check() {
        let d = data();
        let s = sensitivity_section(&d.sweep);
        assert!(
            s.contains("| 0.5 | 40% | 1.88±0.38 / 0.05±0.05 | 1.38±0.28 / 0.05±0.05 | -0.50 | 1.25±0.25 / 0.05±0.05 | -0.62 |\n"),
            "{s}"
        );
        // The advisor's table: nothing to replay at P = 0; at P = 0.5 its drop, predicted
        // 1.40 → 1.20 m, measured as VO without snack (1.88 → 1.38 m).
        assert!(
            s.contains("| 0.0 | none | none | 0.90 | 1.25 | — | — |\n"),
            "{s}"
        );
        assert!(
            s.contains(
                "| 0.5 | drop snack | drop snack | 1.40 → 1.20 | 1.88 → 1.38 | -0.20 | -0.50 |\n"
            ),
            "{s}"
        );
        assert!(
            s.ends_with("At P = 0.5 the advisor says: Drop `snack`.\n"),
            "{s}"
        );
        let mut c = String::new();
        check_snack(&mut c, &d.abl.value, &d.sweep);
        assert_eq!(
            c,
            "- ✅ agrees: removing the over-abstract `snack` helps VO (default confusion rates) — Δ e_trans -0.25 m; `snack` reports 40% correct\n\
             - ✅ agrees: removing `snack` (unlabel) helps once it is confused often enough — first at P = 0.5 in the sweep (Δ e_trans -0.50 m, `snack` reports 40% correct)\n\
             - ✅ agrees: removing `snack` (remove: its footprints gone too) helps once it is confused often enough — first at P = 0.5 in the sweep (Δ e_trans -0.62 m, `snack` reports 40% correct)\n\
             - ✅ agrees: the advisor finds the `snack` problem by itself (P = 0.5) — its top suggestion: drop snack\n"
        );
    }

    #[test]
    fn timing_rows() {
        let d = data();
        assert_eq!(
            timing_row("UG/UA", Some(300.0), &d.worlds[0].paper, 360),
            "| UG/UA | 0.3 | 1.2 | 0.1 | 10 | 20 | 151 | 30 | 40 | 9 |\n"
        );
        assert_eq!(
            timing_row("intel", None, &d.real[0].paper, 180),
            "| intel | — | 1.2 | 0.1 | 10 | 20 | 76 | — | — | 7 |\n"
        );
    }

    #[test]
    fn answers_rows_follow_the_papers_rows() {
        let links = Links {
            fig_dir: Path::new("docs/results"),
            out: Path::new("docs/results.md"),
        };
        let (o, d) = (options(), data());
        let s = simulated_worlds_section(&o, &d.worlds, &links);
        let rows: Vec<&str> = s
            .lines()
            .filter(|l| l.starts_with("| ") && !l.starts_with("| method"))
            .map(|l| l.split(" | ").next().unwrap())
            .take(7)
            .collect();
        assert_eq!(
            rows,
            [
                "| MCL",
                "| CBGL",
                "| VLG-Loc (VO)",
                "| VLG-Loc (VS)",
                "| MCL refined",
                "| VLG-Loc (VO) rescore",
                "| VLG-Loc (VS) refined"
            ]
        );
        // The paper's rows are those of the paper's report alone.
        let paper: Vec<&EvalReport> = d.worlds.iter().map(|w| &w.paper.value).collect();
        assert!(s.contains(&paper_table(&paper, &Method::ALL)[..]));
        let real = real_scans_section(&d.real, &[], &links);
        assert!(
            real.contains("| MCL refined | 0.05±0.01 / 0.05±0.05 |\n"),
            "{real}"
        );
    }

    #[test]
    fn the_answers_section_checks_the_goals() {
        let d = data();
        let s = answers_section(&outcome(&d, &[]));
        // VO: k = 2 of the paper's methods, median 0.5 · 3 · 1.25; rescore k = 1 at 0.3×.
        assert!(s.contains("| UG/UA | 1.88 | 0.38 | 0.20 | ✅ |\n"), "{s}");
        assert!(
            s.contains("| intel | MCL → MCL refined | 0.250 → 0.050 | 2/2 → 2/2 | 0 |\n"),
            "{s}"
        );
        assert!(
            s.contains("| MCL refined | 50% (1/2); 0%; 100% (1/1) |"),
            "{s}"
        );
        assert!(s.contains(
            "- ✅ met: VO rescore within 0.5× the paper's VO median on every world — 6 worlds"
        ));
        assert!(s.contains("- ✅ met: refined MCL on the real logs: median ≤ 0.05 m and no frame leaves 0.5 m — intel 0.050 m (0 left)\n"), "{s}");
        assert!(s.contains("- ❌ not met: at least 80% inside the 3-σ ellipsoid for every answer and dataset — short: MCL refined in UG/UA 50%"), "{s}");
        // The calibration table has a column per world and log.
        assert!(
            s.contains(
                "| method | UG/UA | UG/DA | DG/UA | DG/DA | Retail | Retail (subst.) | intel |\n"
            ),
            "{s}"
        );
    }

    #[test]
    fn discussion_survives_regeneration() {
        let old = format!("a\n{BEGIN}\nmy notes\n{END}\nz");
        let new = format!("b\n{BEGIN}\nplaceholder\n{END}\ny");
        assert_eq!(
            keep_discussion(&new, &old),
            format!("b\n{BEGIN}\nmy notes\n{END}\ny")
        );
        assert_eq!(keep_discussion(&new, ""), new);
    }
}
