//! `vlgloc score`: the likelihood terms at given poses, as CSV (why does this pose score as
//! it does?).

use super::model::ModelArgs;
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use vlgloc::localizer::{self, Query, VisibilityBackend};
use vlgloc::observation::poses_csv::load_poses_csv;
use vlgloc::observation::{Detections, Scan};

#[derive(Args)]
pub struct ScoreArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Detections JSON, as for `localize`.
    #[arg(long)]
    detections: PathBuf,
    /// Laser scan JSON; fills the scan_log_likelihood column.
    #[arg(long)]
    scan: Option<PathBuf>,
    /// CSV with header x,y,theta.
    #[arg(long)]
    poses: PathBuf,
}

pub fn run(args: ScoreArgs) -> Result<()> {
    let detections = Detections::load(&args.detections)?;
    let scan = args.scan.as_deref().map(Scan::load).transpose()?;
    let poses = load_poses_csv(&args.poses)?;
    // The reference implementation by default: this command is the check that scores are right.
    let (map, prepared, visibility) = args.model.prepare(VisibilityBackend::Exact)?;
    let query = Query {
        exclude_labels: args.model.exclude_labels.clone(),
        exclude_mode: args.model.exclude_mode,
        alpha: args.model.alpha,
        lambda: args.model.lambda,
        visibility,
        ..Default::default()
    };
    let rows = localizer::terms_at_poses(
        &map.footprints,
        &prepared,
        &detections,
        scan.as_ref(),
        &poses,
        &query,
    )?;
    let mut out = csv::Writer::from_writer(std::io::stdout().lock());
    let mut header: Vec<String> = [
        "x",
        "y",
        "theta",
        "S",
        "vision_log_likelihood",
        "scan_log_likelihood",
    ]
    .map(String::from)
    .into();
    header.extend((0..prepared.rays.cameras.len()).map(|i| format!("cam{i}")));
    out.write_record(&header)?;
    for r in rows {
        let mut record = vec![
            r.pose.x.to_string(),
            r.pose.y.to_string(),
            r.pose.theta.to_string(),
            r.score.to_string(),
            format!("{:.6}", r.vision_log_likelihood),
            r.scan_log_likelihood
                .map(|v| format!("{v:.6}"))
                .unwrap_or_default(),
        ];
        // camI: that camera's simulated labels, sorted, joined by `|` (the writer quotes a
        // label holding a comma or a quote).
        record.extend(r.simulated.iter().map(|l| l.join("|")));
        out.write_record(&record)?;
    }
    out.flush()?;
    Ok(())
}
