//! `vlgloc ablate`: the paper's "without snack" experiment made systematic. Each map label
//! in turn is removed from the detections (`--exclude-label`), VLG-Loc VO is rerun on the same
//! frames and hypotheses, and labels are ranked by how much their removal changes the mean
//! translational error (most helpful removal first).

use crate::eval::records::{AblationRecord, to_csv};
use crate::eval::run::{EvalReport, EvalSettings, Evaluator, Method, MethodSummary, select_frames};
use serde::Serialize;
use std::fmt::Write as _;
use vlgloc_core::{Error, Result};
use vlgloc_sim::dataset::format::Dataset;

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AblationRow {
    pub label: String,
    /// Footprints carrying the label in the map.
    pub footprints: usize,
    /// Share of (frame, camera) detections that report the label, over the evaluated frames.
    pub reported_share: f64,
    /// Of those reports, the share where the camera truly saw something of that label
    /// (simulated datasets only).
    pub precision: Option<f64>,
    pub summary: MethodSummary,
    /// Change of the mean errors against the baseline (negative: removal helps).
    pub delta_trans_m: f64,
    pub delta_rot_rad: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AblationReport {
    pub dataset: String,
    pub title: String,
    pub method: Method,
    pub baseline: MethodSummary,
    /// Sorted by `delta_trans_m`, ascending.
    pub rows: Vec<AblationRow>,
    pub frames_used: usize,
    pub settings: EvalSettings,
    pub elapsed_ms: f64,
}

/// Run the ablation with `method` (VO in the paper's experiment).
pub fn ablate(
    dataset: &Dataset,
    settings: &EvalSettings,
    method: Method,
    progress: &dyn Fn(usize, usize),
) -> Result<AblationReport> {
    let t0 = std::time::Instant::now();
    if !method.needs_detections() {
        return Err(Error::invalid(format!(
            "ablate: {} does not use labels; use vo or vs",
            method.title()
        )));
    }
    let ev = Evaluator::new(dataset, settings.clone(), &[method])?;
    if let Some(why) = ev.unavailable(method) {
        return Err(Error::invalid(format!(
            "ablate: cannot run {} on {}: {why}",
            method.title(),
            dataset.dir.display()
        )));
    }
    let labels = ev.map.footprints.labels();
    let counts = ev.map.footprints.label_counts();
    let total = labels.len() + 1;
    let run = |exclude: &[String], k: usize| -> Result<EvalReport> {
        ev.run(&[method], exclude, &|done, n| {
            progress(k * n + done, total * n)
        })
    };
    let base = run(&[], 0)?;
    let baseline = base.summary(method).expect("ran").clone();
    let frames = select_frames(dataset.frames.len(), settings.frames);
    let mut rows = vec![];
    for (k, label) in labels.iter().enumerate() {
        let r = run(std::slice::from_ref(label), k + 1)?;
        let s = r.summary(method).expect("ran").clone();
        let (mut reports, mut cams, mut true_reports) = (0usize, 0usize, 0usize);
        let mut has_truth = false;
        for &i in &frames {
            let f = &dataset.frames[i];
            if let Some(d) = &f.detections {
                for (c, cam) in d.cameras.iter().enumerate() {
                    cams += 1;
                    if cam.iter().any(|l| l.trim() == label) {
                        reports += 1;
                        if let Some(v) = &f.visible {
                            has_truth = true;
                            if v.get(c).is_some_and(|vc| vc.contains(label)) {
                                true_reports += 1;
                            }
                        }
                    }
                }
            }
        }
        rows.push(AblationRow {
            label: label.clone(),
            footprints: counts.get(label).copied().unwrap_or(0),
            reported_share: reports as f64 / cams.max(1) as f64,
            precision: (has_truth && reports > 0).then(|| true_reports as f64 / reports as f64),
            delta_trans_m: s.e_trans.mean - baseline.e_trans.mean,
            delta_rot_rad: s.e_rot.mean - baseline.e_rot.mean,
            summary: s,
        });
    }
    rows.sort_by(|a, b| {
        a.delta_trans_m
            .total_cmp(&b.delta_trans_m)
            .then(a.label.cmp(&b.label))
    });
    Ok(AblationReport {
        dataset: dataset.name().to_string(),
        title: base.title.clone(),
        method,
        baseline,
        rows,
        frames_used: base.frames_used,
        settings: settings.clone(),
        elapsed_ms: t0.elapsed().as_secs_f64() * 1e3,
    })
}

/// The ranking as a Markdown table.
pub fn ablation_markdown(r: &AblationReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| removed label | footprints | reported in | reports correct | {} e_trans / e_rot | Δ e_trans [m] | Δ e_rot [rad] |",
        r.method.title()
    );
    s.push_str("|---|---|---|---|---|---|---|\n");
    let _ = writeln!(s, "| (none) | | | | {} | | |", r.baseline.paper_cell());
    for row in &r.rows {
        let _ = writeln!(
            s,
            "| {} | {} | {:.0}% | {} | {} | {:+.2} | {:+.2} |",
            row.label,
            row.footprints,
            100.0 * row.reported_share,
            row.precision
                .map(|p| format!("{:.0}%", 100.0 * p))
                .unwrap_or_else(|| "—".into()),
            row.summary.paper_cell(),
            row.delta_trans_m,
            row.delta_rot_rad
        );
    }
    s
}

/// `ablation.csv`.
pub fn ablation_csv(r: &AblationReport) -> String {
    to_csv(&ablation_records(r))
}

/// The rows of `ablation.csv`.
pub fn ablation_records(r: &AblationReport) -> Vec<AblationRecord> {
    r.rows
        .iter()
        .map(|row| AblationRecord {
            label: row.label.clone(),
            footprints: row.footprints,
            reported_share: row.reported_share,
            precision: row.precision,
            e_trans_mean: row.summary.e_trans.mean,
            e_trans_std: row.summary.e_trans.std,
            e_rot_mean: row.summary.e_rot.mean,
            e_rot_std: row.summary.e_rot.std,
            delta_trans_m: row.delta_trans_m,
            delta_rot_rad: row.delta_rot_rad,
        })
        .collect()
}
