//! Where in the image, measured, for `eval-all`: VO-ext and VS-ext on each
//! world's own dataset (its extents at the simulator's realistic noise,
//! [`ExtentNoise::REALISTIC`]), and VO-ext over a sweep of the extent noise on copies of
//! each world resimulated with another extent noise. The extent noise has its own random
//! stream, so every copy reports the same labels as the world's dataset (checked here,
//! frame by frame): the sweep compares extents alone, on the same frames and hypotheses as
//! the paper's VO.

use crate::eval::run::{EvalReport, EvalSettings, Evaluator, Method, MethodSummary};
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;
use vlgloc_core::{Error, Result};
use vlgloc_sim::dataset::format::Dataset;
use vlgloc_sim::dataset::from_sim::{SimParams, simulate};
use vlgloc_sim::sim::sensors::recognizer::{ExtentNoise, PerceptionModel};
use vlgloc_sim::sim::world::Env;

/// The sweep's extent noise levels, by name (the realistic one is the world's dataset).
pub const LEVELS: [(&str, ExtentNoise); 5] = [
    ("perfect", ExtentNoise::PERFECT),
    (
        "σ 0.02",
        ExtentNoise {
            sigma: 0.02,
            p_missing: 0.1,
        },
    ),
    ("realistic", ExtentNoise::REALISTIC),
    (
        "σ 0.10",
        ExtentNoise {
            sigma: 0.10,
            p_missing: 0.1,
        },
    ),
    (
        "σ 0.20",
        ExtentNoise {
            sigma: 0.20,
            p_missing: 0.1,
        },
    ),
];

/// The goals: VO-ext with perfect extents at most half of VO's median e_trans, and below
/// VO's at the realistic noise, on every world.
pub const GOAL_PERFECT_RATIO: f64 = 0.5;

/// One world's extent results.
pub struct WorldExtents {
    pub env: Env,
    /// The paper's VO and VS on the world's dataset (from the main evaluation).
    pub vo: MethodSummary,
    pub vs: MethodSummary,
    /// VO-ext and VS-ext on the world's dataset (realistic extents).
    pub realistic: EvalReport,
    /// VO-ext at each of [`LEVELS`].
    pub sweep: Vec<MethodSummary>,
    pub ms: f64,
}

/// Measure the extents on `env`, whose dataset is `work/<env>` and whose paper's run is
/// `paper`; the resimulated copies go to `work/<env>-extent-<level>`.
pub fn measure_world(
    env: Env,
    paper: &EvalReport,
    work: &Path,
    seed: u64,
    sim_frames: usize,
    settings: &EvalSettings,
    progress: &dyn Fn(usize, usize),
) -> Result<WorldExtents> {
    let t0 = Instant::now();
    let summary = |r: &EvalReport, m: Method| {
        r.summary(m)
            .cloned()
            .ok_or_else(|| Error::invalid(format!("extents on {}: {m} did not run", env.name())))
    };
    let ds = Dataset::load(&work.join(env.name()))?;
    let steps = LEVELS.len();
    let ev = Evaluator::new(&ds, settings.clone(), &[Method::VoExt, Method::VsExt])?;
    let realistic = ev.run(&[Method::VoExt, Method::VsExt], &[], &|d, n| {
        progress(d, n * steps)
    })?;
    let mut sweep = vec![];
    for (k, (name, noise)) in LEVELS.iter().enumerate() {
        if *noise == ExtentNoise::REALISTIC {
            sweep.push(summary(&realistic, Method::VoExt)?);
            continue;
        }
        let dir = work.join(format!(
            "{}-extent-{}",
            env.name(),
            name.replace(['σ', ' ', '.'], "")
        ));
        let mut params = SimParams::new(env, seed, sim_frames);
        params.perception = Some(PerceptionModel {
            extents: Some(*noise),
            ..PerceptionModel::for_env(env)
        });
        simulate(&params, &dir, None)?;
        let copy = Dataset::load(&dir)?;
        same_labels(&ds, &copy)?;
        let ev = Evaluator::new(&copy, settings.clone(), &[Method::VoExt])?;
        let r = ev.run(&[Method::VoExt], &[], &|d, n| {
            progress(k * n + d, n * steps)
        })?;
        sweep.push(summary(&r, Method::VoExt)?);
    }
    Ok(WorldExtents {
        env,
        vo: summary(paper, Method::Vo)?,
        vs: summary(paper, Method::Vs)?,
        realistic,
        sweep,
        ms: t0.elapsed().as_secs_f64() * 1e3,
    })
}

/// The copy reports the same labels as the dataset in every frame (only extents differ).
fn same_labels(ds: &Dataset, copy: &Dataset) -> Result<()> {
    let labels = |d: &Dataset| -> Vec<Option<Vec<Vec<String>>>> {
        d.frames
            .iter()
            .map(|f| f.detections.as_ref().map(|d| d.cameras.clone()))
            .collect()
    };
    if labels(ds) != labels(copy) {
        return Err(Error::invalid(format!(
            "{}: resimulated with another extent noise, the labels changed; the extent sweep would not compare like with like",
            copy.dir.display()
        )));
    }
    Ok(())
}

fn mark(ok: bool) -> &'static str {
    if ok { "✅" } else { "❌" }
}

/// The results section.
pub fn extents_section(worlds: &[WorldExtents]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "\n## Beyond the paper: where in the image (extents)\n");
    let _ = writeln!(
        s,
        "VO-ext and VS-ext score each label's horizontal extent in the image as well as its presence (`likelihood::extent`: T = D·S + E + C with D = {} rays per label, τ = {}°, the rig's rays; `vlgloc eval --methods vo-ext,vs-ext`), with the paper's estimators (tie average, argmax; no refinement), on the same frames and hypotheses as the paper's VO and VS. Extents come from the simulator's recognizer: each end off by N(0, σ²) of the image width, and a share of the reports without extent. *Realistic* is our assumption for a VLM asked for extents, σ = {} (about {:.1}° of the 87° cameras) with {:.0}% of the extents missing; it is not a measurement. The other levels resimulate each world with only the extent noise changed; the labels are checked to be the same in every frame.\n",
        vlgloc_core::likelihood::extent::DEFAULT_RAYS_PER_LABEL,
        vlgloc_core::likelihood::extent::DEFAULT_TOLERANCE_DEG,
        ExtentNoise::REALISTIC.sigma,
        ExtentNoise::REALISTIC.sigma * 87.0,
        100.0 * ExtentNoise::REALISTIC.p_missing
    );
    realistic_table(&mut s, worlds);
    noise_sweep_table(&mut s, worlds);
    goals(&mut s, worlds);
    timings_table(&mut s, worlds);
    s
}

/// Median e_trans of VO and VS beside VO-ext and VS-ext at the realistic extent noise.
fn realistic_table(s: &mut String, worlds: &[WorldExtents]) {
    s.push_str("Median e_trans [m] (share of frames within 0.5 m and 0.2 rad):\n\n");
    s.push_str(
        "| world | VO | VO-ext, realistic | VS | VS-ext, realistic |\n|---|---|---|---|---|\n",
    );
    let cell =
        |m: &MethodSummary| format!("{:.2} ({:.0}%)", m.e_trans.median, 100.0 * m.success_rate);
    for w in worlds {
        let (Some(vo_ext), Some(vs_ext)) = (
            w.realistic.summary(Method::VoExt),
            w.realistic.summary(Method::VsExt),
        ) else {
            continue;
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} |",
            w.env.title(),
            cell(&w.vo),
            cell(vo_ext),
            cell(&w.vs),
            cell(vs_ext)
        );
    }
}

/// VO-ext's median e_trans at each of [`LEVELS`].
fn noise_sweep_table(s: &mut String, worlds: &[WorldExtents]) {
    let _ = writeln!(
        s,
        "\n### The extent noise swept (VO-ext, median e_trans [m])\n"
    );
    let _ = write!(s, "| world | VO |");
    for (name, noise) in LEVELS {
        let _ = write!(
            s,
            " {name} (σ {}, {:.0}% missing) |",
            noise.sigma,
            100.0 * noise.p_missing
        );
    }
    let _ = writeln!(s, "\n|---|---|{}", "---|".repeat(LEVELS.len()));
    for w in worlds {
        let _ = write!(s, "| {} | {:.2} |", w.env.title(), w.vo.e_trans.median);
        for m in &w.sweep {
            let _ = write!(s, " {:.2} |", m.e_trans.median);
        }
        s.push('\n');
    }
}

/// The goals ([`GOAL_PERFECT_RATIO`] with perfect extents, below VO at the realistic
/// noise) checked on every world.
fn goals(s: &mut String, worlds: &[WorldExtents]) {
    let _ = writeln!(s, "\n### Goals, checked\n");
    let perfect = LEVELS.iter().position(|(n, _)| *n == "perfect");
    let realistic = LEVELS.iter().position(|(n, _)| *n == "realistic");
    let ratio_rows: Vec<(String, f64, f64)> = worlds
        .iter()
        .filter_map(|w| {
            let p = w.sweep.get(perfect?)?.e_trans.median;
            let r = w.sweep.get(realistic?)?.e_trans.median;
            Some((
                w.env.title().to_string(),
                p / w.vo.e_trans.median,
                r - w.vo.e_trans.median,
            ))
        })
        .collect();
    let perfect_ok = ratio_rows.iter().all(|(_, q, _)| *q <= GOAL_PERFECT_RATIO);
    let realistic_ok = ratio_rows.iter().all(|(_, _, d)| *d < 0.0);
    let list = |f: &dyn Fn(&(String, f64, f64)) -> String| {
        ratio_rows.iter().map(f).collect::<Vec<_>>().join(", ")
    };
    let _ = writeln!(
        s,
        "- {} VO-ext with perfect extents at most {GOAL_PERFECT_RATIO}× VO's median on every world — ratios {}",
        mark(perfect_ok),
        list(&|(n, q, _)| format!("{n} {q:.2}"))
    );
    let _ = writeln!(
        s,
        "- {} VO-ext below VO's median at the realistic noise on every world — VO-ext − VO {}",
        mark(realistic_ok),
        list(&|(n, _, d)| format!("{n} {d:+.2} m"))
    );
}

/// The per-frame times of VO, VO-ext, VS and VS-ext, and each world's extent runs.
fn timings_table(s: &mut String, worlds: &[WorldExtents]) {
    let _ = writeln!(s, "\nPer-frame time (means):\n");
    s.push_str("| world | VO [ms] | VO-ext [ms] | VS [ms] | VS-ext [ms] | all extent runs [s] |\n|---|---|---|---|---|---|\n");
    for w in worlds {
        let t = |m: Method| {
            w.realistic
                .summary(m)
                .map_or("—".to_string(), |x| format!("{:.0}", x.time_ms_mean))
        };
        let _ = writeln!(
            s,
            "| {} | {:.0} | {} | {:.0} | {} | {:.0} |",
            w.env.title(),
            w.vo.time_ms_mean,
            t(Method::VoExt),
            w.vs.time_ms_mean,
            t(Method::VsExt),
            w.ms / 1e3
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::metrics::Stats;

    fn summary(m: Method, median: f64) -> MethodSummary {
        let mut s = MethodSummary::of(m, &[]);
        s.e_trans = Stats::of(&[median]);
        s
    }

    #[test]
    fn the_section_checks_both_goals_on_every_world() {
        let report = |vo: f64, vs: f64| EvalReport {
            dataset: "w".into(),
            title: "W".into(),
            settings: EvalSettings::default(),
            exclude_labels: vec![],
            exclude_mode: Default::default(),
            frames_available: 1,
            frames_used: 1,
            free_area_m2: 1.0,
            table_cell_m: None,
            prepare_ms: 0.0,
            methods: vec![summary(Method::VoExt, vo), summary(Method::VsExt, vs)],
            skipped: vec![],
            frames: vec![],
            elapsed_ms: 0.0,
        };
        let world = |env, vo: f64, sweep: [f64; 5]| WorldExtents {
            env,
            vo: summary(Method::Vo, vo),
            vs: summary(Method::Vs, 0.3),
            realistic: report(sweep[2], 0.2),
            sweep: sweep.iter().map(|&m| summary(Method::VoExt, m)).collect(),
            ms: 1000.0,
        };
        let good = [
            world(Env::Retail, 1.0, [0.4, 0.5, 0.6, 0.8, 1.1]),
            world(Env::UgDa, 0.8, [0.3, 0.4, 0.5, 0.6, 0.9]),
        ];
        let s = extents_section(&good);
        assert!(s.contains("✅ VO-ext with perfect extents"), "{s}");
        assert!(s.contains("✅ VO-ext below VO's median"), "{s}");
        assert!(
            s.contains("| Retail | 1.00 | 0.40 | 0.50 | 0.60 | 0.80 | 1.10 |"),
            "{s}"
        );
        // One world where perfect extents only reach 0.6× and realistic ones do worse.
        let bad = [
            world(Env::Retail, 1.0, [0.4, 0.5, 0.6, 0.8, 1.1]),
            world(Env::UgUa, 1.0, [0.6, 0.9, 1.2, 1.3, 1.4]),
        ];
        let s = extents_section(&bad);
        assert!(s.contains("❌ VO-ext with perfect extents"), "{s}");
        assert!(s.contains("❌ VO-ext below VO's median"), "{s}");
    }
}
