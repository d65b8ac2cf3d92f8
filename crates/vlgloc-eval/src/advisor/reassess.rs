//! [`reassess`]: the localizability after a label edit from the one before it, recomputing
//! only the evaluation poses whose answer the edit can change.
//!
//! Let A be the labels an edit involves ([`Edit::labels`]: the merged ones and their
//! target, a split label and its new name, a dropped label, a face's new label). Only
//! footprints whose label or [`Face`](super::outcomes::Face) the edit changes carry a different label, and the
//! labels recognized before and after differ only within A. S(x) = Σ_i |L_i ∩ L̄_i(x)|
//! counts only the observed labels, so an observation holding no label of A scores every
//! hypothesis alike before and after: its tie set is the same set of poses. What the
//! cameras report at a pose x* — exactly L̄_i(x*), or a draw of the confusion model keyed by
//! (pose, sample, camera, face) — can hold a label of A, or change at all, only if x* sees
//! a footprint that is changed or that can be reported as a label of A (its correct report,
//! or a confusion the model gives a probability). Every other pose keeps its value; a false
//! positive of a label of A can appear anywhere, and then every pose is recomputed.
//!
//! The kept values are those a full recomputation gives up to the order of a sum: the tied
//! groups are summed in group order, and the groups of two labelings differ.

use super::confusion::ConfusionModel;
use super::edits::{Edit, LabelState};
use super::groups::LabelGroups;
use super::localizability::{Localizability, localizability_changed_at};
use super::outcomes::Outcomes;
use super::signatures::FootprintSignatures;
use rayon::prelude::*;
use vlgloc_core::Result;

/// The localizability of `after` (the state `before_state` edited by `edit`), from
/// `before`, the localizability of `before_state` on the same signatures under the same
/// model and samples.
pub fn reassess(
    sigs: &FootprintSignatures,
    before_state: &LabelState,
    before: &Localizability,
    edit: &Edit,
    after: &LabelState,
    model: Option<&ConfusionModel>,
    samples: usize,
) -> Result<Localizability> {
    let labeling = after.labeling()?;
    let groups = LabelGroups::new(sigs, &labeling);
    let outcomes = model.map(|m| Outcomes::new(m, &after.faces, &labeling));
    let changed = changed_poses(sigs, before_state, edit, after, model);
    Ok(localizability_changed_at(
        sigs,
        &groups,
        outcomes.as_ref(),
        samples,
        before,
        &changed,
    ))
}

/// The evaluation poses (ascending) whose answer `edit` can change (see the module's
/// documentation).
pub fn changed_poses(
    sigs: &FootprintSignatures,
    before: &LabelState,
    edit: &Edit,
    after: &LabelState,
    model: Option<&ConfusionModel>,
) -> Vec<usize> {
    let involved = edit.labels();
    let in_a = |l: &str| involved.iter().any(|a| a == l);
    if model.is_some_and(|m| m.false_positives.iter().any(|(l, p)| *p > 0.0 && in_a(l))) {
        return (0..sigs.poses()).collect();
    }
    let reports_a = |s: &LabelState, f: usize| {
        let recognized = !s.excluded.contains(&s.labels[f]);
        match model {
            None => recognized && in_a(&s.labels[f]),
            Some(m) => {
                in_a(&s.faces[f].correct_report)
                    || in_a(&s.labels[f])
                    || m.of(&s.faces[f].class)
                        .reported_as
                        .iter()
                        .any(|(r, p)| *p > 0.0 && in_a(r))
            }
        }
    };
    let marked: Vec<bool> = (0..before.labels.len())
        .map(|f| {
            let recognized = |s: &LabelState| !s.excluded.contains(&s.labels[f]);
            before.labels[f] != after.labels[f]
                || before.faces[f] != after.faces[f]
                || recognized(before) != recognized(after)
                || reports_a(before, f)
                || reports_a(after, f)
        })
        .collect();
    (0..sigs.poses())
        .into_par_iter()
        .filter(|&k| {
            let mut seen = false;
            sigs.for_each_footprint(sigs.pose_signature(k), |_, f| {
                seen |= marked[f.0 as usize];
            });
            seen
        })
        .collect()
}
