//! The map advisor's prediction checked against the localizer (what `eval-all` reports):
//! on a simulated dataset, advise with the dataset's own perception settings as
//! the confusion model, predicting VO's error at the evaluated frames' true poses; take the
//! top suggestion the evidence covers (`merge` or `drop`: a `split` or `label_face` would need
//! the recognizer's reports of a label it was never asked for, which a recorded dataset does
//! not hold); perform it — a drop as an exclusion (unlabel, as the advisor assumes), a merge
//! as the relabel on the map and the same renaming of the recorded reports — and run VO again
//! on the same frames and hypotheses.

use crate::advisor::{self, AdviseOptions, ConfusionModel, Edit, FootprintSignatures};
use crate::eval::run::{EvalSettings, Evaluator, Method, MethodSummary, select_frames};
use vlgloc_core::geometry::Pose2f;
use vlgloc_core::limits::Cancel;
use vlgloc_core::localizer::VisibilityBackend;
use vlgloc_core::{Error, Result};
use vlgloc_sim::dataset::format::FrameRecord;

/// The top suggestion, predicted and measured.
pub struct CheckedSuggestion {
    pub kind: &'static str,
    pub labels: Vec<String>,
    pub sentence: String,
    /// VO's mean translational error at the evaluated frames after the edit, metres.
    pub predicted_after_m: f64,
    /// `None` when the edit cannot be replayed on recorded reports (see the module doc).
    pub measured_after: Option<MethodSummary>,
}

/// One dataset's check.
pub struct AdvisorCheck {
    /// VO's mean translational error at the evaluated frames as the map is, predicted.
    pub predicted_before_m: f64,
    /// The suggestions' kinds and labels in rank order (the first few).
    pub ranked: Vec<(&'static str, Vec<String>)>,
    pub top: Option<CheckedSuggestion>,
    pub advise_ms: f64,
}

/// Suggestions listed per dataset.
const RANKED: usize = 3;

/// Advise on `ev`'s map with the dataset's perception model and replay the top covered
/// suggestion with VO. `progress(done, total)` follows the VO run.
pub fn check_top_suggestion(
    ev: &Evaluator,
    settings: &EvalSettings,
    progress: &dyn Fn(usize, usize),
) -> Result<AdvisorCheck> {
    let t = std::time::Instant::now();
    let ds = ev.dataset;
    let labels = ev.map.footprints.labels();
    let model = ConfusionModel::from_dataset(&ds.info, &labels)?;
    let probes: Vec<Pose2f> = select_frames(ds.frames.len(), settings.frames)
        .into_iter()
        .filter_map(|i| ds.frames[i].ground_truth.map(Pose2f::from))
        .collect();
    let options = AdviseOptions::default();
    let prepared = ev.prepared();
    let sigs = FootprintSignatures::build(
        prepared,
        prepared.visibility(VisibilityBackend::Fast),
        &options.grid,
        &probes,
    )?;
    let advice = advisor::advise(
        &ev.map.footprints,
        &sigs,
        Some(&model),
        &options,
        &Cancel::never(),
    )?;
    let advise_ms = t.elapsed().as_secs_f64() * 1e3;
    let predicted_before_m = advice
        .probes
        .as_ref()
        .map_or(f64::NAN, |p| p.mean_expected_error_m);
    let ranked = advice
        .suggestions
        .iter()
        .take(RANKED)
        .map(|s| (s.kind, s.labels.clone()))
        .collect();
    let top = match advice.suggestions.iter().find(|s| !s.speculative) {
        None => None,
        Some(s) => {
            let measured_after = match &s.edit {
                Edit::Drop { .. } => Some(summary(ev.run(
                    &[Method::Vo],
                    &s.exclude_labels,
                    progress,
                )?)?),
                Edit::Merge { from, into } => {
                    let mut map = ev.map.clone();
                    s.edit.apply_to(&mut map.footprints)?;
                    let mut renamed = ds.clone();
                    rename_reports(&mut renamed.frames, from, into);
                    let after =
                        Evaluator::with_map(&renamed, map, settings.clone(), &[Method::Vo])?;
                    Some(summary(after.run(&[Method::Vo], &[], progress)?)?)
                }
                Edit::Split { .. } | Edit::LabelFace { .. } => None,
            };
            Some(CheckedSuggestion {
                kind: s.kind,
                labels: s.labels.clone(),
                sentence: s.sentence.clone(),
                predicted_after_m: s
                    .probes_after
                    .as_ref()
                    .map_or(f64::NAN, |p| p.mean_expected_error_m),
                measured_after,
            })
        }
    };
    Ok(AdvisorCheck {
        predicted_before_m,
        ranked,
        top,
        advise_ms,
    })
}

fn summary(r: crate::eval::run::EvalReport) -> Result<MethodSummary> {
    r.summary(Method::Vo)
        .cloned()
        .ok_or_else(|| Error::invalid("advisor check: VO did not run"))
}

/// Every report of a label in `from` renamed `into` (once per camera): what the recognizer
/// says when asked for the merged vocabulary. A report with an extent keeps it (the merged
/// label is then seen in each of those places); a repeat without one is dropped.
fn rename_reports(frames: &mut [FrameRecord], from: &[String], into: &str) {
    for f in frames {
        let Some(d) = &mut f.detections else {
            continue;
        };
        for (c, cam) in d.cameras.iter_mut().enumerate() {
            let extents = d.extents.get(c).cloned();
            let mut names: Vec<String> = vec![];
            let mut kept_extents = vec![];
            for (j, l) in cam.drain(..).enumerate() {
                let l = if from.contains(&l) {
                    into.to_string()
                } else {
                    l
                };
                let extent = extents.as_ref().and_then(|e| e.get(j).copied().flatten());
                if extent.is_some() || !names.contains(&l) {
                    names.push(l);
                    kept_extents.push(extent);
                }
            }
            *cam = names;
            if let Some(e) = d.extents.get_mut(c) {
                *e = kept_extents;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vlgloc_core::observation::Detections;

    #[test]
    fn renaming_merges_reports_once_per_camera() {
        let mut f: FrameRecord =
            serde_json::from_value(serde_json::json!({"id": "0", "t": 0.0, "ground_truth": null}))
                .unwrap();
        f.detections = Some(Detections {
            cameras: vec![
                vec!["gum".into(), "snack".into(), "drink".into()],
                vec!["chocolate".into()],
            ],
            extents: vec![],
        });
        let mut frames = vec![f];
        rename_reports(&mut frames, &["gum".into(), "chocolate".into()], "snack");
        let cams = &frames[0].detections.as_ref().unwrap().cameras;
        assert_eq!(cams[0], vec!["snack".to_string(), "drink".to_string()]);
        assert_eq!(cams[1], vec!["snack".to_string()]);

        // With extents, each placed report stays where it was seen.
        let e = |u0, u1| Some(vlgloc_core::observation::Extent { u0, u1 });
        frames[0].detections = Some(Detections {
            cameras: vec![vec!["gum".into(), "snack".into(), "gum".into()]],
            extents: vec![vec![e(0.1, 0.2), e(0.5, 0.6), None]],
        });
        rename_reports(&mut frames, &["gum".into()], "snack");
        let d = frames[0].detections.as_ref().unwrap();
        assert_eq!(d.cameras[0], vec!["snack".to_string(), "snack".to_string()]);
        assert_eq!(d.extents[0], vec![e(0.1, 0.2), e(0.5, 0.6)]);
        assert!(d.validate().is_ok());
    }
}
