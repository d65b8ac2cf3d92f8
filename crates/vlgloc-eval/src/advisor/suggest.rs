//! Suggestions: candidate label edits ([`candidates`]), each evaluated by recomputing the
//! localizability of the map after it on the same signatures, at the poses it can change
//! ([`reassess`]), ranked by gain per edited footprint.
//!
//! The search is exhaustive over single edits from the candidate generator, and greedy over
//! sequences: [`suggest`] ranks every single edit against the map as it is; applying the
//! top one and advising again is the next greedy step (the editor's Apply does exactly that).
//!
//! Candidates, from the confusion model and the map:
//! - `merge` for every (seen → reported) pair the model puts at ≥ [`MIN_CONFUSION`] between
//!   two recognized labels, and one merge of all such sources of a reported label;
//! - `drop` for every recognized label (all of them up to [`MAX_DROP_CANDIDATES`] labels, else
//!   those reported as something else or with a measured precision below 90 %), never under
//!   perfect detections, where dropping can only merge tie sets;
//! - `split` for each footprint of a label carried by several (up to [`MAX_SPLITS`]);
//! - `label_face` for each footprint whose label is dropped from recognition.
//!
//! Gain is the reduction of the grid's mean expected error (metres); an edit is suggested
//! when it reduces it by at least [`MIN_GAIN_M`], ranked by gain per edited footprint.
//! Under a confusion model, `split` and `label_face` are *speculative*: their effect rests on
//! how the recognizer will read a label it has never been asked for (and labels that are
//! too specific are hard for it to recognise), which no evidence covers, so they are listed
//! after the edits the evidence covers (`merge`, `drop`), each group by gain per footprint.

use super::confusion::ConfusionModel;
use super::edits::{Edit, LabelState, Relabel};
use super::groups::LabelGroups;
use super::localizability::{Localizability, PoseValue, Summary, localizability_in_bands};
use super::outcomes::Outcomes;
use super::reassess::reassess;
use super::signatures::FootprintSignatures;
use serde::Serialize;
use vlgloc_core::Result;
use vlgloc_core::limits::Cancel;
use vlgloc_core::map::FootprintMap;

pub const MIN_CONFUSION: f64 = 0.1;
pub const MAX_DROP_CANDIDATES: usize = 30;
pub const MAX_SPLITS: usize = 24;
pub const MIN_GAIN_M: f64 = 0.005;

/// The localizability of a labeling of the map.
pub fn assess(
    sigs: &FootprintSignatures,
    state: &LabelState,
    model: Option<&ConfusionModel>,
    samples: usize,
) -> Result<Localizability> {
    assess_in_bands(
        sigs,
        state,
        model,
        samples,
        &Cancel::never(),
        &mut |_, _| {},
    )
}

/// [`assess`], saying after each band of the layer what is known
/// ([`localizability_in_bands`]); stopped by `cancel` between bands.
pub fn assess_in_bands(
    sigs: &FootprintSignatures,
    state: &LabelState,
    model: Option<&ConfusionModel>,
    samples: usize,
    cancel: &Cancel,
    on_band: &mut dyn FnMut(usize, &[PoseValue]),
) -> Result<Localizability> {
    let labeling = state.labeling()?;
    let groups = LabelGroups::new(sigs, &labeling);
    let outcomes = model.map(|m| Outcomes::new(m, &state.faces, &labeling));
    localizability_in_bands(sigs, &groups, outcomes.as_ref(), samples, cancel, on_band)
}

/// One suggestion with its predicted effect.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Suggestion {
    pub rank: usize,
    pub kind: &'static str,
    /// The labels involved.
    pub labels: Vec<String>,
    /// Ids of the footprints it edits.
    pub footprints: Vec<String>,
    pub coverage_after: f64,
    pub mean_expected_error_m_after: f64,
    /// Reduction of the mean expected error, metres, in all and per edited footprint.
    pub gain_m: f64,
    pub gain_per_footprint_m: f64,
    /// Whether the effect rests on an assumption about a new label's recognition.
    pub speculative: bool,
    /// How labels dropped from recognition are excluded (`unlabel`: footprints stay).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exclude_mode: Option<&'static str>,
    /// What to do: footprint relabels, and labels to drop from recognition.
    pub relabel: Vec<Relabel>,
    pub exclude_labels: Vec<String>,
    pub edit: Edit,
    /// The prediction over the probes (a dataset's ground-truth poses), when given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub probes_after: Option<Summary>,
    pub sentence: String,
}

/// Candidate edits of `state` under `model` (`None`: perfect detections).
pub fn candidates(state: &LabelState, model: Option<&ConfusionModel>) -> Vec<Edit> {
    let recognized = state.recognized();
    let is_recognized = |l: &str| recognized.contains_key(l);
    let mut out = vec![];
    if let Some(m) = model {
        let pairs: Vec<(String, String, f64)> = m
            .pairs()
            .into_iter()
            .filter(|(s, r, p)| {
                *p >= MIN_CONFUSION && s != r && is_recognized(s) && is_recognized(r)
            })
            .collect();
        for (s, r, _) in &pairs {
            out.push(Edit::Merge {
                from: vec![s.clone()],
                into: r.clone(),
            });
        }
        let mut targets: Vec<&String> = pairs.iter().map(|p| &p.1).collect();
        targets.sort();
        targets.dedup();
        for t in targets {
            let mut from: Vec<String> = pairs
                .iter()
                .filter(|p| &p.1 == t && &p.0 != t)
                .map(|p| p.0.clone())
                .collect();
            from.sort();
            from.dedup();
            if from.len() > 1 {
                out.push(Edit::Merge {
                    from,
                    into: t.clone(),
                });
            }
        }
        if !m.is_perfect() {
            let confused_into: Vec<&String> = pairs.iter().map(|p| &p.1).collect();
            for l in recognized.keys() {
                let keep = recognized.len() <= MAX_DROP_CANDIDATES
                    || confused_into.iter().any(|t| t.as_str() == *l)
                    || m.labels
                        .get(*l)
                        .and_then(|c| c.precision)
                        .is_some_and(|p| p < 0.9);
                if keep {
                    out.push(Edit::Drop {
                        label: l.to_string(),
                    });
                }
            }
        }
    }
    let taken = |name: &str| state.labels.iter().any(|l| l == name);
    let fresh = |base: &str, k: usize| {
        (k..)
            .map(|n| format!("{base} {n}"))
            .find(|n| !taken(n))
            .expect("a free name")
    };
    let mut splits = 0;
    for (label, &count) in &recognized {
        if count < 2 {
            continue;
        }
        let mut k = 0;
        for (i, l) in state.labels.iter().enumerate() {
            if l == label && splits < MAX_SPLITS {
                k += 1;
                out.push(Edit::Split {
                    label: label.to_string(),
                    footprint: state.ids[i].clone(),
                    new_label: fresh(label, k),
                });
                splits += 1;
            }
        }
    }
    for (i, l) in state.labels.iter().enumerate() {
        if state.excluded.contains(l) {
            out.push(Edit::LabelFace {
                footprint: state.ids[i].clone(),
                new_label: fresh(&format!("{l} face"), 1),
            });
        }
    }
    out
}

/// What [`suggest`] found.
pub struct Suggestions {
    pub suggestions: Vec<Suggestion>,
    /// Candidates evaluated.
    pub evaluated: usize,
}

/// Evaluate every candidate against `before` (the map's localizability under `state`, with
/// `model` and `samples`) and
/// rank those that help; at most `max` are returned. Stops between candidates once
/// `cancel` is cancelled (the caller checks it).
#[allow(clippy::too_many_arguments)]
pub fn suggest(
    map: &FootprintMap,
    sigs: &FootprintSignatures,
    state: &LabelState,
    model: Option<&ConfusionModel>,
    before: &Localizability,
    samples: usize,
    max: usize,
    cancel: &Cancel,
    on_candidate: &mut dyn FnMut(usize, usize),
) -> Result<Suggestions> {
    let edits = candidates(state, model);
    let mean_recall = model.map_or(1.0, |m| m.mean_recall());
    let mut found = vec![];
    for (k, edit) in edits.iter().enumerate() {
        if cancel.is_cancelled() {
            break;
        }
        on_candidate(k, edits.len());
        let after_state = state.after(edit, mean_recall)?;
        let after = reassess(sigs, state, before, edit, &after_state, model, samples)?;
        let gain = before.grid.mean_expected_error_m - after.grid.mean_expected_error_m;
        if gain < MIN_GAIN_M {
            continue;
        }
        let footprints = edit.footprints(map);
        let n = footprints.len().max(1);
        found.push(Suggestion {
            rank: 0,
            kind: edit.kind(),
            labels: edit.labels(),
            coverage_after: after.grid.coverage,
            mean_expected_error_m_after: after.grid.mean_expected_error_m,
            gain_m: gain,
            gain_per_footprint_m: gain / n as f64,
            speculative: model.is_some()
                && matches!(edit, Edit::Split { .. } | Edit::LabelFace { .. }),
            exclude_mode: matches!(edit, Edit::Drop { .. }).then_some("unlabel"),
            relabel: edit.relabels(map),
            exclude_labels: edit.excluded(),
            sentence: sentence(edit, &footprints, model, before, &after),
            footprints,
            edit: edit.clone(),
            probes_after: after.probes,
        });
    }
    found.sort_by(|a, b| {
        a.speculative
            .cmp(&b.speculative)
            .then(b.gain_per_footprint_m.total_cmp(&a.gain_per_footprint_m))
            .then(b.gain_m.total_cmp(&a.gain_m))
            .then(a.kind.cmp(b.kind))
            .then(a.labels.cmp(&b.labels))
    });
    found.truncate(max);
    for (i, s) in found.iter_mut().enumerate() {
        s.rank = i + 1;
    }
    Ok(Suggestions {
        suggestions: found,
        evaluated: edits.len(),
    })
}

fn percent(x: f64) -> String {
    format!("{:.0}%", 100.0 * x)
}

/// The human sentence of a suggestion.
fn sentence(
    edit: &Edit,
    footprints: &[String],
    model: Option<&ConfusionModel>,
    before: &Localizability,
    after: &Localizability,
) -> String {
    let fps = |v: &[String]| {
        let shown: Vec<&str> = v.iter().take(4).map(String::as_str).collect();
        let more = if v.len() > 4 {
            format!(" and {} more", v.len() - 4)
        } else {
            String::new()
        };
        format!("{}{more}", shown.join(", "))
    };
    let p = |s: &str, r: &str| {
        model
            .and_then(|m| m.labels.get(s))
            .and_then(|c| c.reported_as.get(r))
            .copied()
    };
    let what = match edit {
        Edit::Merge { from, into } => {
            let why: Vec<String> = from
                .iter()
                .map(|f| match p(f, into) {
                    Some(x) => format!("`{f}` is reported as `{into}` {}", percent(x)),
                    None => format!("`{f}`"),
                })
                .collect();
            format!(
                "Relabel `{}` as `{into}` ({}): {} of the time, so the map predicts what the recognizer says (its own reports of `{}` are lost).",
                from.join("`, `"),
                fps(footprints),
                why.join(", "),
                from.join("`, `")
            )
        }
        Edit::Split {
            label,
            footprint,
            new_label,
        } => format!(
            "Give footprint {footprint} (now `{label}`) a label of its own, e.g. what its shelf holds (shown as `{new_label}`): `{label}` is on several faces, so seeing it does not say which (assumes the recognizer reports the new label as well as it reports `{label}`)."
        ),
        Edit::Drop { label } => {
            let precision = model
                .and_then(|m| m.labels.get(label))
                .and_then(|c| c.precision)
                .map(|x| format!(" (its reports are right {})", percent(x)))
                .unwrap_or_default();
            format!(
                "Drop `{label}` from recognition{precision}: its {} footprint(s) stay as unlabeled solids that still block the cameras (exclude mode unlabel).",
                footprints.len()
            )
        }
        Edit::LabelFace {
            footprint,
            new_label,
        } => format!(
            "Give the unlabeled footprint {footprint} a label the recognizer can read (shown as `{new_label}`), recognized as well as the average label."
        ),
    };
    format!(
        "{what} Predicted: coverage {} → {}, mean expected error {:.2} → {:.2} m.",
        percent(before.grid.coverage),
        percent(after.grid.coverage),
        before.grid.mean_expected_error_m,
        after.grid.mean_expected_error_m
    )
}
