//! The snack sweep's section: VO with and without `snack` at each confusion rate, and the
//! map advisor on each variant, predicted and replayed.

use crate::eval::results::outcome::SweepPoint;
use std::fmt::Write as _;

/// The snack sweep: VO with and without `snack` (both exclude modes) at each confusion rate,
/// then the advisor's top suggestion on each variant, predicted and replayed.
pub(super) fn sensitivity_section(sweep: &[SweepPoint]) -> String {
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
