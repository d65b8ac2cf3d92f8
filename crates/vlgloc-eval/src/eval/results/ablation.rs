//! The ablation's section: VO without each label of the retail store in turn.

use crate::eval::ablate::{AblationReport, ablation_markdown};
use std::fmt::Write as _;

/// The ablation's table, most helpful removal first.
pub(super) fn ablation_section(a: &AblationReport) -> String {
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
