//! Writing evaluation results: the paper's table (Markdown and CSV), per-frame CSV, JSON,
//! and plots (error CDFs, grouped bars) as SVG and PNG.

use crate::eval::plot;
use crate::eval::records::{FrameRecord, ResultsRecord, to_csv};
use crate::eval::run::{EvalReport, Method};
use std::fmt::Write as _;
use std::path::Path;
use vlgloc_core::files::write_atomic;
use vlgloc_core::{Error, Result};

/// The paper's table: one row per method, one column per report, cells
/// `e_trans mean±std / e_rot mean±std` (metres / radians).
pub fn paper_table(columns: &[&EvalReport], methods: &[Method]) -> String {
    method_table(columns, methods, |c, m| {
        c.summary(m).map(|x| x.paper_cell())
    })
}

/// Medians and success rates in the same layout: `median e_trans / median e_rot (success %)`.
pub fn median_table(columns: &[&EvalReport], methods: &[Method]) -> String {
    method_table(columns, methods, |c, m| {
        c.summary(m).filter(|x| x.e_trans.n > 0).map(|x| {
            format!(
                "{:.2} / {:.2} ({:.0}%)",
                x.e_trans.median,
                x.e_rot.median,
                100.0 * x.success_rate
            )
        })
    })
}

/// A Markdown table with one row per method and one column per report; `cell` gives the
/// entry, "—" when absent.
fn method_table(
    columns: &[&EvalReport],
    methods: &[Method],
    cell: impl Fn(&EvalReport, Method) -> Option<String>,
) -> String {
    let mut s = String::new();
    let _ = write!(s, "| method |");
    for c in columns {
        let _ = write!(s, " {} |", c.title);
    }
    let _ = write!(s, "\n|---|");
    for _ in columns {
        s.push_str("---|");
    }
    s.push('\n');
    for &m in methods {
        let _ = write!(s, "| {} |", m.title());
        for c in columns {
            let entry = cell(c, m).unwrap_or_else(|| "—".into());
            let _ = write!(s, " {entry} |");
        }
        s.push('\n');
    }
    s
}

/// `results.csv`: one row per dataset and method.
pub fn results_csv(reports: &[&EvalReport]) -> String {
    to_csv(&results_records(reports))
}

/// The rows of `results.csv`.
pub fn results_records(reports: &[&EvalReport]) -> Vec<ResultsRecord> {
    reports
        .iter()
        .flat_map(|r| {
            r.methods.iter().map(|m| ResultsRecord {
                dataset: r.dataset.clone(),
                method: m.method.to_string(),
                frames: m.e_trans.n,
                e_trans_mean: m.e_trans.mean,
                e_trans_std: m.e_trans.std,
                e_trans_median: m.e_trans.median,
                e_rot_mean: m.e_rot.mean,
                e_rot_std: m.e_rot.std,
                e_rot_median: m.e_rot.median,
                success_rate: m.success_rate,
                time_ms_mean: m.time_ms_mean,
                excluded_labels: r.exclude_labels.join("|"),
            })
        })
        .collect()
}

/// `frames.csv`: one row per frame and method.
pub fn frames_csv(r: &EvalReport) -> String {
    to_csv(&frame_records(r))
}

/// The rows of `frames.csv`.
pub fn frame_records(r: &EvalReport) -> Vec<FrameRecord> {
    r.frames
        .iter()
        .map(|f| FrameRecord {
            dataset: r.dataset.clone(),
            frame: f.frame.clone(),
            index: f.index,
            method: f.method.to_string(),
            x: f.estimate.x,
            y: f.estimate.y,
            theta: f.estimate.theta,
            gt_x: f.ground_truth.x,
            gt_y: f.ground_truth.y,
            gt_theta: f.ground_truth.theta,
            e_trans: f.e_trans,
            e_rot: f.e_rot,
            ties: f.ties,
            time_ms: f.time_ms,
            sigma_x: f.covariance.map(|c| c.std_devs()[0]),
            sigma_y: f.covariance.map(|c| c.std_devs()[1]),
            sigma_theta: f.covariance.map(|c| c.std_devs()[2]),
            mahalanobis: f.mahalanobis,
            mode_mahalanobis: f.mode_mahalanobis,
            ambiguous: f.ambiguous,
        })
        .collect()
}

/// The errors of each method of a report, for CDFs.
pub fn error_series(r: &EvalReport, rotation: bool) -> Vec<(String, Vec<f64>)> {
    r.methods
        .iter()
        .map(|m| {
            (
                m.method.title().to_string(),
                r.frames
                    .iter()
                    .filter(|f| f.method == m.method)
                    .map(|f| if rotation { f.e_rot } else { f.e_trans })
                    .collect(),
            )
        })
        .collect()
}

/// A sensible CDF range for translation errors: the 95th percentile, at least 1 m.
pub fn trans_cdf_max(reports: &[&EvalReport]) -> f64 {
    let mut all: Vec<f64> = reports
        .iter()
        .flat_map(|r| r.frames.iter().map(|f| f.e_trans))
        .collect();
    all.sort_by(f64::total_cmp);
    crate::eval::metrics::quantile(&all, 0.95).max(1.0).ceil()
}

/// The error CDFs of one report.
pub fn cdf_figures(r: &EvalReport) -> (plot::Figure, plot::Figure) {
    let t = plot::cdf(
        &format!("{}: translational error", r.title),
        "e_trans [m]",
        &error_series(r, false),
        trans_cdf_max(&[r]),
    );
    let rot = plot::cdf(
        &format!("{}: rotational error", r.title),
        "e_rot [rad]",
        &error_series(r, true),
        std::f64::consts::PI,
    );
    (t, rot)
}

/// Grouped bars over several reports (groups) for `methods` (bars).
pub fn bar_figures(reports: &[&EvalReport], methods: &[Method]) -> (plot::Figure, plot::Figure) {
    let groups: Vec<String> = reports.iter().map(|r| r.title.clone()).collect();
    let names: Vec<String> = methods.iter().map(|m| m.title().to_string()).collect();
    let values = |rot: bool| -> Vec<Vec<(f64, f64)>> {
        methods
            .iter()
            .map(|&m| {
                reports
                    .iter()
                    .map(|r| match r.summary(m) {
                        Some(s) if rot => (s.e_rot.mean, s.e_rot.std),
                        Some(s) => (s.e_trans.mean, s.e_trans.std),
                        None => (f64::NAN, f64::NAN),
                    })
                    .collect()
            })
            .collect()
    };
    (
        plot::grouped_bars(
            "translational error, mean ± std",
            "e_trans [m]",
            &groups,
            &names,
            &values(false),
        ),
        plot::grouped_bars(
            "rotational error, mean ± std",
            "e_rot [rad]",
            &groups,
            &names,
            &values(true),
        ),
    )
}

/// Markdown summary of one report.
pub fn report_markdown(r: &EvalReport) -> String {
    let methods: Vec<Method> = r.methods.iter().map(|m| m.method).collect();
    let mut s = String::new();
    let _ = writeln!(s, "# Evaluation: {}\n", r.title);
    let _ = writeln!(
        s,
        "{} of {} frames, {} hypotheses per frame (seed {} + frame index), free area {:.0} m²{}{}{}.\n",
        r.frames_used,
        r.frames_available,
        r.settings.hypotheses,
        r.settings.seed,
        r.free_area_m2,
        r.table_cell_m
            .map(|c| format!(", visibility table cell {c} m"))
            .unwrap_or_default(),
        if r.exclude_labels.is_empty() {
            String::new()
        } else {
            format!(", excluding {}", r.exclude_labels.join(", "))
        },
        if r.settings.tracking_from_truth
            && methods.iter().any(|m| m.tracking_objective().is_some())
        {
            "; the tracking methods started around the first frame's ground truth (nav2's initial covariance)"
        } else {
            ""
        }
    );
    s.push_str("Translational error [m] / rotational error [rad], mean ± std:\n\n");
    s.push_str(&paper_table(&[r], &methods));
    s.push_str("\nMedian translational / rotational error and the share of frames within 0.5 m and 0.2 rad:\n\n");
    s.push_str(&median_table(&[r], &methods));
    s.push_str("\n| method | mean time per frame [ms] |\n|---|---|\n");
    for m in &r.methods {
        let _ = writeln!(s, "| {} | {:.0} |", m.method.title(), m.time_ms_mean);
    }
    for (m, why) in &r.skipped {
        let _ = writeln!(s, "\n{} skipped: {why}.", m.title());
    }
    s
}

/// Write everything for one report into `dir`: `results.md`, `results.csv`, `frames.csv`,
/// `eval.json`, `cdf_trans.{svg,png}`, `cdf_rot.{svg,png}`, `bars_trans.{svg,png}`,
/// `bars_rot.{svg,png}`.
pub fn write_report(r: &EvalReport, dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    write_atomic(&dir.join("results.md"), report_markdown(r).as_bytes())?;
    write_atomic(&dir.join("results.csv"), results_csv(&[r]).as_bytes())?;
    write_atomic(&dir.join("frames.csv"), frames_csv(r).as_bytes())?;
    let mut json = serde_json::to_string_pretty(r).expect("report serialises");
    json.push('\n');
    write_atomic(&dir.join("eval.json"), json.as_bytes())?;
    if !r.methods.is_empty() {
        let (t, rot) = cdf_figures(r);
        t.write(&dir.join("cdf_trans"))?;
        rot.write(&dir.join("cdf_rot"))?;
        let methods: Vec<Method> = r.methods.iter().map(|m| m.method).collect();
        let (bt, br) = bar_figures(&[r], &methods);
        bt.write(&dir.join("bars_trans"))?;
        br.write(&dir.join("bars_rot"))?;
    }
    Ok(())
}
