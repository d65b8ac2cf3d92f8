//! The studies of `vlgloc eval-all`, each run and measured: the simulated worlds and the
//! real logs (the paper's methods, then the answers, on the same frames and hypotheses),
//! the label ablation, the snack sweep (with the map advisor replayed) and the extents.
//! Each dataset's full output stays in the work directory; figures go to the figure folder.

use crate::eval::ablate::{AblationReport, ablate};
use crate::eval::advisor_check::check_top_suggestion;
use crate::eval::plot::dataset_overview;
use crate::eval::report::{bar_figures, cdf_figures, write_report};
use crate::eval::results::extents::{WorldExtents, measure_world};
use crate::eval::results::options::{EvalAllOptions, Progress};
use crate::eval::results::outcome::{
    Evaluated, REAL_ANSWERS, REAL_METHODS, SweepPoint, Timed, timed,
};
use crate::eval::run::{EvalReport, EvalSettings, Evaluator, Method, RunOptions};
use std::path::Path;
use std::time::Instant;
use vlgloc_core::localizer::ExcludeMode;
use vlgloc_core::{Error, Result};
use vlgloc_sim::dataset::format::Dataset;
use vlgloc_sim::dataset::from_sim::{SimParams, simulate};
use vlgloc_sim::sim::sensors::recognizer::PerceptionModel;
use vlgloc_sim::sim::world::Env;

/// Evaluate `paper` then `answers` on `ds` with one prepared map.
pub(super) fn evaluate_both(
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

/// The work and figure directories created (figures beside `o.out`, in a folder of its
/// name), and the evaluation settings every study shares.
pub(super) fn output_and_settings(
    o: &EvalAllOptions,
) -> Result<(std::path::PathBuf, EvalSettings)> {
    std::fs::create_dir_all(&o.work).map_err(|e| Error::io(&o.work, e))?;
    let fig_dir = o.out.with_extension("");
    std::fs::create_dir_all(&fig_dir).map_err(|e| Error::io(&fig_dir, e))?;
    let settings = EvalSettings {
        hypotheses: o.hypotheses,
        seed: o.seed,
        frames: Some(o.frames),
        ..Default::default()
    };
    Ok((fig_dir, settings))
}

/// The six worlds simulated (fixed seeds) and evaluated, with their maps, error CDFs and
/// the bar charts of the paper's methods.
pub(super) fn evaluate_worlds(
    o: &EvalAllOptions,
    settings: &EvalSettings,
    fig_dir: &Path,
    progress: Progress,
) -> Result<Vec<Evaluated>> {
    let mut worlds: Vec<Evaluated> = vec![];
    for env in Env::PAPER {
        worlds.push(evaluate_world(o, env, settings, fig_dir, progress)?);
    }
    let sim_reports: Vec<&EvalReport> = worlds.iter().map(|w| &w.paper.value).collect();
    let (bt, br) = bar_figures(&sim_reports, &Method::ALL);
    bt.write(&fig_dir.join("bars_trans"))?;
    br.write(&fig_dir.join("bars_rot"))?;
    Ok(worlds)
}

/// `env` simulated into the work directory and evaluated, its figures written.
pub(super) fn evaluate_world(
    o: &EvalAllOptions,
    env: Env,
    settings: &EvalSettings,
    fig_dir: &Path,
    progress: Progress,
) -> Result<Evaluated> {
    let dir = o.work.join(env.name());
    let sim = timed(|| simulate(&SimParams::new(env, o.seed, o.sim_frames), &dir, None))?;
    let ds = Dataset::load(&dir)?;
    dataset_overview(&ds)?.write(&dir.join("overview"))?;
    let name = format!("eval {}", env.name());
    let (paper, answers) = evaluate_both(
        &ds,
        settings,
        &Method::ALL,
        &Method::ANSWERS,
        &name,
        progress,
    )?;
    write_report(&paper.value, &dir.join("eval"))?;
    write_report(&answers.value, &dir.join("eval-answers"))?;
    let (t, r) = cdf_figures(&paper.value);
    t.write_svg(&fig_dir.join(format!("cdf_trans_{}.svg", env.name())))?;
    r.write_svg(&fig_dir.join(format!("cdf_rot_{}.svg", env.name())))?;
    let png = dir.join("overview.png");
    std::fs::copy(&png, fig_dir.join(format!("map_{}.png", env.name())))
        .map_err(|e| Error::io(&png, e))?;
    Ok(Evaluated {
        env: Some(env),
        name: env.name().to_string(),
        sim_ms: Some(sim.ms),
        paper,
        answers,
    })
}

/// The CARMEN logs of the data directory imported and evaluated (the scan methods, then
/// refined MCL), with the names of the logs not found.
pub(super) fn evaluate_real_logs(
    o: &EvalAllOptions,
    settings: &EvalSettings,
    fig_dir: &Path,
    progress: Progress,
) -> Result<(Vec<Evaluated>, Vec<&'static str>)> {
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
                let (report, answers) =
                    evaluate_both(&ds, settings, &REAL_METHODS, &REAL_ANSWERS, &name, progress)?;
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
    Ok((real, real_missing))
}

/// Every label of the retail store ablated (VO without each label in turn).
pub(super) fn ablate_retail(
    o: &EvalAllOptions,
    settings: &EvalSettings,
    progress: Progress,
) -> Result<Timed<AblationReport>> {
    let retail = Dataset::load(&o.work.join(Env::Retail.name()))?;
    timed(|| {
        ablate(&retail, settings, Method::Vo, &|d, n| {
            progress("ablate retail", d, n)
        })
    })
}

/// The snack sweep at each confusion rate of `o.sweep`, and how long it took (ms).
pub(super) fn sweep_snack(
    o: &EvalAllOptions,
    settings: &EvalSettings,
    progress: Progress,
) -> Result<(Vec<SweepPoint>, f64)> {
    let mut sweep = vec![];
    let t_sweep = Instant::now();
    for (k, &p) in o.sweep.iter().enumerate() {
        sweep.push(sweep_point(o, settings, k, p, progress)?);
    }
    let sweep_ms = t_sweep.elapsed().as_secs_f64() * 1e3;
    Ok((sweep, sweep_ms))
}

/// The retail world resimulated with `gum` and `chocolate` reported as `snack` at rate `p`
/// (the `k`-th of the sweep), VO with and without `snack` and the advisor's top suggestion
/// replayed.
fn sweep_point(
    o: &EvalAllOptions,
    settings: &EvalSettings,
    k: usize,
    p: f64,
    progress: Progress,
) -> Result<SweepPoint> {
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
    let step =
        |j: usize| move |d: usize, n: usize| progress("snack sweep", (4 * k + j) * n + d, runs * n);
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
    let advisor = check_top_suggestion(&ev, settings, &step(3))?;
    let vo = |r: &EvalReport| r.summary(Method::Vo).expect("ran").clone();
    Ok(SweepPoint {
        p,
        with_snack: vo(&with),
        without_snack: vo(&without),
        without_snack_removed: vo(&removed),
        snack_precision: snack_precision(&ds, settings),
        advisor,
    })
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

/// The extent likelihood measured on each simulated world.
pub(super) fn measure_extents(
    o: &EvalAllOptions,
    worlds: &[Evaluated],
    settings: &EvalSettings,
    progress: Progress,
) -> Result<Vec<WorldExtents>> {
    let mut extents = vec![];
    for w in worlds {
        let Some(env) = w.env else { continue };
        let name = format!("extents {}", env.name());
        extents.push(measure_world(
            env,
            &w.paper.value,
            &o.work,
            o.seed,
            o.sim_frames,
            settings,
            &|d, n| progress(&name, d, n),
        )?);
    }
    Ok(extents)
}
