//! [`ConfusionModel`]: how a recognizer reports what a camera sees, per label: how often a
//! seen label is reported as itself (`recall`), as another label (`reported_as`, e.g.
//! `gum` → `snack`) or not at all, and how often a camera reports a label it does not see
//! (`false_positives`). Also its file format (a hand-written confusion file is this JSON),
//! and a simulated dataset's perception settings as a model
//! ([`ConfusionModel::from_perception`]). Models measured from logged localizations are
//! built in [`super::evidence`]; how a model applies to a map after label edits, in
//! [`super::outcomes`].
//!
//! Labels here name what a face *is* (its label in the map the model was made for): a model
//! describes the recognizer looking at the store, which an edit of the map does not change.
//!
//! ```json
//! {"source": "by hand", "default_recall": 0.9,
//!  "labels": {"gum": {"recall": 0.3, "reported_as": {"snack": 0.6}}},
//!  "false_positives": {"snack": 0.02}}
//! ```

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;
use vlgloc_core::{Error, Result};
use vlgloc_sim::sim::sensors::recognizer::PerceptionModel;
use vlgloc_sim::sim::sensors::true_geometry::RecognitionModel;

/// The largest confusion file read.
pub const MAX_CONFUSION_BYTES: usize = 4 << 20;

/// How one seen label is reported.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LabelConfusion {
    /// P(reported as itself | seen).
    pub recall: f64,
    /// P(reported as this other label instead | seen); the rest of 1 − recall is missed.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub reported_as: BTreeMap<String, f64>,
    /// Of the reports of this label, the share where the camera could see it (measured).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub precision: Option<f64>,
    /// Camera views where the map predicts the label at the ground truth (measured).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seen: Option<u64>,
    /// Camera views that reported it (measured).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reported: Option<u64>,
}

impl LabelConfusion {
    pub fn exact(recall: f64) -> LabelConfusion {
        LabelConfusion {
            recall,
            reported_as: BTreeMap::new(),
            precision: None,
            seen: None,
            reported: None,
        }
    }
}

/// A recognizer's errors, label by label.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConfusionModel {
    /// Where the numbers come from.
    #[serde(default)]
    pub source: String,
    /// Recall of labels not listed in `labels`.
    #[serde(default = "one")]
    pub default_recall: f64,
    #[serde(default)]
    pub labels: BTreeMap<String, LabelConfusion>,
    /// P(a camera reports the label without seeing it), per camera view.
    #[serde(default)]
    pub false_positives: BTreeMap<String, f64>,
}

fn one() -> f64 {
    1.0
}

impl ConfusionModel {
    /// A recognizer that reports exactly what the map predicts.
    pub fn perfect() -> ConfusionModel {
        ConfusionModel {
            source: "perfect detections".into(),
            default_recall: 1.0,
            labels: BTreeMap::new(),
            false_positives: BTreeMap::new(),
        }
    }

    /// Whether every seen label is reported as itself and nothing else is reported.
    pub fn is_perfect(&self) -> bool {
        self.default_recall == 1.0
            && self
                .labels
                .values()
                .all(|l| l.recall == 1.0 && l.reported_as.values().all(|&p| p == 0.0))
            && self.false_positives.values().all(|&p| p == 0.0)
    }

    /// A confusion file.
    pub fn load(path: &Path) -> Result<ConfusionModel> {
        let text =
            vlgloc_core::files::read_text_within(path, MAX_CONFUSION_BYTES, "a confusion file")?;
        let m: ConfusionModel = serde_json::from_str(&text)
            .map_err(|e| Error::format(path.display().to_string(), e.to_string()))?;
        m.validate()
            .map_err(|e| Error::format(path.display().to_string(), e.to_string()))?;
        Ok(m)
    }

    pub fn validate(&self) -> Result<()> {
        let p01 = |p: f64| (0.0..=1.0).contains(&p);
        if !p01(self.default_recall) {
            return Err(Error::invalid(format!(
                "default_recall {} is not in [0, 1]",
                self.default_recall
            )));
        }
        for (l, c) in &self.labels {
            let total = c.recall + c.reported_as.values().sum::<f64>();
            if !p01(c.recall) || c.reported_as.values().any(|&p| !p01(p)) || total > 1.0 + 1e-9 {
                return Err(Error::invalid(format!(
                    "labels.{l:?}: recall and reported_as must be probabilities summing to at most 1 (they sum to {total:.3})"
                )));
            }
            if c.reported_as.contains_key(l) {
                return Err(Error::invalid(format!(
                    "labels.{l:?}: reported_as names the label itself; that is its recall"
                )));
            }
        }
        if let Some((l, p)) = self.false_positives.iter().find(|(_, p)| !p01(**p)) {
            return Err(Error::invalid(format!(
                "false_positives.{l:?} = {p} is not in [0, 1]"
            )));
        }
        Ok(())
    }

    /// How a seen `label` is reported: its recall and the labels it is reported as.
    pub fn of(&self, label: &str) -> LabelConfusion {
        self.labels
            .get(label)
            .cloned()
            .unwrap_or_else(|| LabelConfusion::exact(self.default_recall))
    }

    /// The perception settings of a simulated dataset ([`Self::from_perception`]).
    pub fn from_dataset(
        info: &vlgloc_sim::dataset::format::DatasetInfo,
        map_labels: &[String],
    ) -> Result<ConfusionModel> {
        let p = info.perception.as_ref().ok_or_else(|| {
            Error::invalid(format!(
                "dataset {}: no perception settings (only simulated datasets have them); measure a model instead: `vlgloc eval --log FILE`, then `vlgloc advise --log FILE`",
                info.name
            ))
        })?;
        Ok(ConfusionModel::from_perception(
            p,
            info.recognition.as_ref(),
            map_labels,
        ))
    }

    /// A simulated dataset's perception settings (`dataset.json`): its confusions (`gum`
    /// → `snack` with p) and false positives (a share naming map labels, spread evenly over
    /// `map_labels`); with the recognition settings, a seen label is reported at all with
    /// their near-range detection probability. The simulator's denser, occluded visibility
    /// is not part of it (a measured model from logs has that).
    pub fn from_perception(
        perception: &PerceptionModel,
        recognition: Option<&RecognitionModel>,
        map_labels: &[String],
    ) -> ConfusionModel {
        let detect = recognition.map_or(1.0, |r| r.p_near);
        let mut labels: BTreeMap<String, LabelConfusion> = BTreeMap::new();
        for l in map_labels {
            let confusions: Vec<_> = perception
                .confusions
                .iter()
                .filter(|c| &c.seen == l)
                .collect();
            let confused: f64 = confusions.iter().map(|c| c.p).sum::<f64>().min(1.0);
            let mut reported_as = BTreeMap::new();
            for c in confusions {
                if map_labels.contains(&c.reported) && &c.reported != l {
                    *reported_as.entry(c.reported.clone()).or_insert(0.0) += detect * c.p;
                }
            }
            labels.insert(
                l.clone(),
                LabelConfusion {
                    recall: detect * (1.0 - confused),
                    reported_as,
                    precision: None,
                    seen: None,
                    reported: None,
                },
            );
        }
        let per_label = if map_labels.is_empty() {
            0.0
        } else {
            perception.p_false_positive * perception.false_positive_mapped_share
                / map_labels.len() as f64
        };
        ConfusionModel {
            source: format!(
                "perception settings: {} confusion(s), {:.0}% false positives per camera ({:.0}% naming map labels), detection {:.2}",
                perception.confusions.len(),
                100.0 * perception.p_false_positive,
                100.0 * perception.false_positive_mapped_share,
                detect
            ),
            default_recall: detect,
            labels,
            false_positives: map_labels
                .iter()
                .filter(|_| per_label > 0.0)
                .map(|l| (l.clone(), per_label))
                .collect(),
        }
    }

    /// Mean recall over the labels the model lists (its default when it lists none).
    pub fn mean_recall(&self) -> f64 {
        if self.labels.is_empty() {
            return self.default_recall;
        }
        self.labels.values().map(|c| c.recall).sum::<f64>() / self.labels.len() as f64
    }

    /// The (seen, reported, p) pairs, most likely first.
    pub fn pairs(&self) -> Vec<(String, String, f64)> {
        let mut v: Vec<(String, String, f64)> = self
            .labels
            .iter()
            .flat_map(|(l, c)| {
                c.reported_as
                    .iter()
                    .map(move |(r, p)| (l.clone(), r.clone(), *p))
            })
            .collect();
        v.sort_by(|a, b| b.2.total_cmp(&a.2).then(a.0.cmp(&b.0)).then(a.1.cmp(&b.1)));
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vlgloc_sim::sim::sensors::recognizer::Confusion;

    fn labels(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn perception_settings_become_a_model() {
        let p = PerceptionModel {
            confusions: vec![
                Confusion {
                    seen: "gum".into(),
                    reported: "snack".into(),
                    p: 0.6,
                },
                Confusion {
                    seen: "gum".into(),
                    reported: "not on the map".into(),
                    p: 0.1,
                },
            ],
            p_false_positive: 0.1,
            false_positive_mapped_share: 0.5,
            unmapped_names: vec![],
            extents: None,
        };
        let m = ConfusionModel::from_perception(&p, None, &labels(&["gum", "snack"]));
        m.validate().unwrap();
        let gum = m.of("gum");
        assert!((gum.recall - 0.3).abs() < 1e-12);
        assert_eq!(gum.reported_as["snack"], 0.6);
        assert_eq!(m.of("snack").recall, 1.0);
        assert!((m.false_positives["snack"] - 0.025).abs() < 1e-12);
        assert!(!m.is_perfect());
        assert!(ConfusionModel::perfect().is_perfect());
        assert_eq!(m.pairs(), vec![("gum".into(), "snack".into(), 0.6)]);
    }

    #[test]
    fn bad_files_are_refused_with_the_label() {
        let m: ConfusionModel = serde_json::from_str(
            r#"{"labels": {"gum": {"recall": 0.7, "reported_as": {"snack": 0.6}}}}"#,
        )
        .unwrap();
        let e = m.validate().unwrap_err().to_string();
        assert!(e.contains("gum") && e.contains("1.300"), "{e}");
        assert!(serde_json::from_str::<ConfusionModel>(r#"{"labelz": {}}"#).is_err());
    }
}
