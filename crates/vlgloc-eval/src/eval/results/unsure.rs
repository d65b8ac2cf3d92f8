//! The supermarket's answers judged as a robot needs them (issue 34's goals): right, or
//! honestly unsure. The answers (`Method::ANSWERS`: scan, vision and fused) run on the
//! world's default layout and on a layout the project was not tuned on
//! ([`HELD_OUT_LAYOUT`]), with each search ([`Search`]); the paper's store is run in the
//! same process for the time ratio. An answer is *sure but wrong* when it lies more than
//! [`SUCCESS_TRANS_M`] from the truth and says `ambiguous: false`.

use crate::eval::metrics::{SUCCESS_ROT_RAD, SUCCESS_TRANS_M, quantile, success};
use crate::eval::results::options::{EvalAllOptions, Progress};
use crate::eval::run::{EvalReport, EvalSettings, Evaluator, FrameResult, Method};
use std::fmt::Write as _;
use vlgloc_core::Result;
use vlgloc_core::localizer::Search;
use vlgloc_sim::dataset::format::Dataset;
use vlgloc_sim::dataset::from_sim::{SimParams, simulate};
use vlgloc_sim::sim::world::Env;

/// The layout (and simulation seed) of the held-out supermarket: not the one the
/// evaluation's defaults were chosen on.
pub(super) const HELD_OUT_LAYOUT: u64 = 11;
/// Issue 34's goals: fused right on at least 29 of 30 held-out frames, at a median time
/// per frame at most 1.5× the paper's store's.
const GOAL_FUSED_SHARE: f64 = 29.0 / 30.0;
const GOAL_TIME_RATIO: f64 = 1.5;
const SEARCHES: [Search; 3] = [Search::Sampled, Search::Basins, Search::BranchAndBound];

/// The answers of one layout under one search.
pub(super) struct AnswerRun {
    pub(super) layout: String,
    pub(super) search: Search,
    pub(super) report: EvalReport,
}

/// How one method's answers came out.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Verdicts {
    frames: usize,
    right: usize,
    sure_but_wrong: usize,
    right_but_ambiguous: usize,
    p50_ms: f64,
}

fn verdicts(frames: &[&FrameResult]) -> Verdicts {
    let off = |f: &FrameResult| f.e_trans > SUCCESS_TRANS_M;
    let mut times: Vec<f64> = frames.iter().map(|f| f.time_ms).collect();
    times.sort_by(f64::total_cmp);
    Verdicts {
        frames: frames.len(),
        right: frames
            .iter()
            .filter(|f| success(f.e_trans, f.e_rot))
            .count(),
        sure_but_wrong: frames
            .iter()
            .filter(|f| off(f) && f.ambiguous == Some(false))
            .count(),
        right_but_ambiguous: frames
            .iter()
            .filter(|f| success(f.e_trans, f.e_rot) && f.ambiguous == Some(true))
            .count(),
        p50_ms: if times.is_empty() {
            0.0
        } else {
            quantile(&times, 0.5)
        },
    }
}

fn of_method(r: &EvalReport, m: Method) -> Verdicts {
    verdicts(
        &r.frames
            .iter()
            .filter(|f| f.method == m)
            .collect::<Vec<_>>(),
    )
}

/// The answers of `ds` under every search (`sampled` given, already run).
fn runs_of(
    ds: &Dataset,
    settings: &EvalSettings,
    layout: &str,
    sampled: Option<&EvalReport>,
    progress: Progress,
) -> Result<Vec<AnswerRun>> {
    let mut out = vec![];
    for search in SEARCHES {
        let report = match (search, sampled) {
            (Search::Sampled, Some(r)) => r.clone(),
            _ => {
                let s = EvalSettings {
                    search,
                    ..settings.clone()
                };
                let ev = Evaluator::new(ds, s, &Method::ANSWERS)?;
                let name = format!("answers {layout}, {search}");
                ev.run(&Method::ANSWERS, &[], &|d, n| progress(&name, d, n))?
            }
        };
        out.push(AnswerRun {
            layout: layout.to_string(),
            search,
            report,
        });
    }
    Ok(out)
}

/// The default layout's answers (`sampled`: what `eval-all` ran) under both searches, the
/// held-out layout's, and the paper's store's fused answers for the time ratio.
pub(super) fn answer_runs(
    o: &EvalAllOptions,
    env: Env,
    settings: &EvalSettings,
    default_ds: &Dataset,
    sampled: &EvalReport,
    progress: Progress,
) -> Result<(Vec<AnswerRun>, EvalReport)> {
    let mut runs = runs_of(
        default_ds,
        settings,
        "default layout",
        Some(sampled),
        progress,
    )?;
    let held_dir = o
        .work
        .join(format!("{}-layout-{HELD_OUT_LAYOUT}", env.name()));
    let mut params = SimParams::new(env, HELD_OUT_LAYOUT, o.sim_frames);
    params.layout_seed = Some(HELD_OUT_LAYOUT);
    simulate(&params, &held_dir, None)?;
    let held = Dataset::load(&held_dir)?;
    let layout = format!("layout {HELD_OUT_LAYOUT} (held out)");
    runs.extend(runs_of(&held, settings, &layout, None, progress)?);
    let store_dir = o.work.join(Env::Retail.name());
    simulate(
        &SimParams::new(Env::Retail, o.seed, o.sim_frames),
        &store_dir,
        None,
    )?;
    let store = Dataset::load(&store_dir)?;
    let ev = Evaluator::new(&store, settings.clone(), &[Method::VsRefined])?;
    let store_report = ev.run(&[Method::VsRefined], &[], &|d, n| {
        progress("answers, the paper's store", d, n)
    })?;
    Ok((runs, store_report))
}

/// The table of every run and method, and the goals checked.
pub(super) fn render(runs: &[AnswerRun], store: &EvalReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "### Right or unsure\n\nThe answers (`vlgloc localize`'s: scan, vision, fused) on the default layout and on layout {HELD_OUT_LAYOUT}, which no setting was chosen on (`vlgloc sim --env supermarket --layout-seed {HELD_OUT_LAYOUT} --seed {HELD_OUT_LAYOUT}`), with each `--search`. *Sure but wrong*: more than {SUCCESS_TRANS_M} m off and `ambiguous: false` — what a robot handing the answer to nav2 would drive on. Times are the median per frame in this run.\n"
    );
    s.push_str("| layout | search | answer | within 0.5 m, 0.2 rad | sure but wrong | right but ambiguous | median time per frame |\n|---|---|---|---|---|---|---|\n");
    for r in runs {
        for m in Method::ANSWERS {
            let v = of_method(&r.report, m);
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} / {} | {} | {} | {:.0} ms |",
                r.layout,
                r.search,
                m.title(),
                v.right,
                v.frames,
                v.sure_but_wrong,
                v.right_but_ambiguous,
                v.p50_ms
            );
        }
    }
    let store_fused = of_method(store, Method::VsRefined);
    let _ = writeln!(
        s,
        "\nThe paper's store (`retail`, the demo store's layout) in the same run: fused {} / {} within {SUCCESS_TRANS_M} m and {SUCCESS_ROT_RAD} rad, median {:.0} ms per frame.\n",
        store_fused.right, store_fused.frames, store_fused.p50_ms
    );
    goals(&mut s, runs, &store_fused);
    s
}

fn goal_line(s: &mut String, ok: bool, goal: &str, evidence: &str) {
    let mark = if ok { "✅ met" } else { "❌ not met" };
    let _ = writeln!(s, "- {mark}: {goal} — {evidence}");
}

fn goals(s: &mut String, runs: &[AnswerRun], store: &Verdicts) {
    let held: Vec<&AnswerRun> = runs.iter().filter(|r| r.layout.contains("held")).collect();
    for r in &held {
        let v = of_method(&r.report, Method::VsRefined);
        let ratio = v.p50_ms / store.p50_ms.max(1e-9);
        let share = v.right as f64 / v.frames.max(1) as f64;
        goal_line(
            s,
            share >= GOAL_FUSED_SHARE - 1e-12,
            &format!(
                "fused ≥ 29 of 30 held-out frames right, `--search {}`",
                r.search
            ),
            &format!("{} / {}", v.right, v.frames),
        );
        goal_line(
            s,
            ratio <= GOAL_TIME_RATIO,
            &format!(
                "its median time ≤ {GOAL_TIME_RATIO}× the paper's store's, `--search {}`",
                r.search
            ),
            &format!(
                "{:.0} ms against {:.0} ms, {ratio:.2}×",
                v.p50_ms, store.p50_ms
            ),
        );
    }
    for search in SEARCHES {
        let mut count = 0;
        let mut parts = vec![];
        for r in runs.iter().filter(|r| r.search == search) {
            for m in Method::ANSWERS {
                let n = of_method(&r.report, m).sure_but_wrong;
                count += n;
                if n > 0 {
                    parts.push(format!("{} on the {} {n}", m.title(), r.layout));
                }
            }
        }
        let evidence = if parts.is_empty() {
            "none on either layout".to_string()
        } else {
            parts.join(", ")
        };
        goal_line(
            s,
            count == 0,
            &format!("no answer sure but wrong (scan, vision, fused), `--search {search}`"),
            &evidence,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vlgloc_core::geometry::Pose2;

    fn frame(e_trans: f64, ambiguous: bool, time_ms: f64) -> FrameResult {
        FrameResult {
            frame: "f".into(),
            index: 0,
            method: Method::VsRefined,
            estimate: Pose2::new(0.0, 0.0, 0.0),
            ground_truth: Pose2::new(0.0, 0.0, 0.0),
            e_trans,
            e_rot: 0.0,
            ties: 1,
            time_ms,
            covariance: None,
            mahalanobis: None,
            mode_mahalanobis: None,
            ambiguous: Some(ambiguous),
        }
    }

    #[test]
    fn an_answer_far_off_that_says_it_is_sure_is_counted_as_sure_but_wrong() {
        let frames = [
            frame(0.1, false, 10.0),
            frame(0.2, true, 30.0),
            frame(5.0, true, 20.0),
            frame(0.6, false, 40.0),
        ];
        let v = verdicts(&frames.iter().collect::<Vec<_>>());
        assert_eq!(
            v,
            Verdicts {
                frames: 4,
                right: 2,
                sure_but_wrong: 1,
                right_but_ambiguous: 1,
                p50_ms: 25.0,
            }
        );
    }
}
