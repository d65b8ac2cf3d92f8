//! The label edits the advisor suggests ([`Edit`]) and the labels they lead to
//! ([`LabelState`]): per footprint its map label and its [`Face`] (what it is, what a correct
//! report of it names), and the labels dropped from recognition.
//!
//! - `merge`: every footprint of `from` takes the label `into` (the recognizer reports `from`
//!   as `into` anyway). The faces stay what they are; their reports as `from` are lost.
//! - `split`: one footprint of an over-abstract label gets a label of its own (what its shelf
//!   holds); the recognizer is assumed to report it as it reported the old label.
//! - `drop`: the label is dropped from recognition, `unlabel` mode: its footprints stay and
//!   block the rays as unlabeled solids — the shelf is still there — so no geometry changes.
//! - `label_face`: an unlabeled solid (a footprint whose label is dropped) gets a label of its
//!   own, recognized with the model's mean recall.

use super::labeling::Labeling;
use super::outcomes::Face;
use serde::{Deserialize, Serialize};
use vlgloc_core::map::FootprintMap;
use vlgloc_core::{Error, Result};

/// One suggested edit; `footprint`s are footprint ids.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Edit {
    Merge {
        from: Vec<String>,
        into: String,
    },
    Split {
        label: String,
        footprint: String,
        new_label: String,
    },
    Drop {
        label: String,
    },
    LabelFace {
        footprint: String,
        new_label: String,
    },
}

/// A relabel of one footprint.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Relabel {
    pub footprint: String,
    pub label: String,
}

impl Edit {
    pub fn kind(&self) -> &'static str {
        match self {
            Edit::Merge { .. } => "merge",
            Edit::Split { .. } => "split",
            Edit::Drop { .. } => "drop",
            Edit::LabelFace { .. } => "label_face",
        }
    }

    /// The labels involved.
    pub fn labels(&self) -> Vec<String> {
        match self {
            Edit::Merge { from, into } => from.iter().chain([into]).cloned().collect(),
            Edit::Split {
                label, new_label, ..
            } => vec![label.clone(), new_label.clone()],
            Edit::Drop { label } => vec![label.clone()],
            Edit::LabelFace { new_label, .. } => vec![new_label.clone()],
        }
    }

    /// The footprints whose label (or recognition) the edit changes, in map order.
    pub fn footprints(&self, map: &FootprintMap) -> Vec<String> {
        let with = |pred: &dyn Fn(&str) -> bool| {
            map.footprints
                .iter()
                .filter(|f| pred(&f.label))
                .map(|f| f.id.clone())
                .collect()
        };
        match self {
            Edit::Merge { from, .. } => with(&|l| from.iter().any(|f| f == l)),
            Edit::Drop { label } => with(&|l| l == label),
            Edit::Split { footprint, .. } | Edit::LabelFace { footprint, .. } => {
                vec![footprint.clone()]
            }
        }
    }

    /// The footprint relabels that perform the edit on `map` (none for `drop`).
    pub fn relabels(&self, map: &FootprintMap) -> Vec<Relabel> {
        match self {
            Edit::Merge { into, .. } => self
                .footprints(map)
                .into_iter()
                .map(|footprint| Relabel {
                    footprint,
                    label: into.clone(),
                })
                .collect(),
            Edit::Split {
                footprint,
                new_label,
                ..
            }
            | Edit::LabelFace {
                footprint,
                new_label,
            } => vec![Relabel {
                footprint: footprint.clone(),
                label: new_label.clone(),
            }],
            Edit::Drop { .. } => vec![],
        }
    }

    /// Labels the edit drops from recognition.
    pub fn excluded(&self) -> Vec<String> {
        match self {
            Edit::Drop { label } => vec![label.clone()],
            _ => vec![],
        }
    }

    /// Perform the relabels on a footprint map (exclusions are a recognition setting, not
    /// part of the map).
    pub fn apply_to(&self, map: &mut FootprintMap) -> Result<()> {
        for r in self.relabels(map) {
            let f = map
                .footprints
                .iter_mut()
                .find(|f| f.id == r.footprint)
                .ok_or_else(|| {
                    Error::invalid(format!("the map has no footprint {:?}", r.footprint))
                })?;
            f.label = r.label;
        }
        Ok(())
    }
}

/// Labels, faces and recognition of a map, before or after edits.
#[derive(Clone, Debug, PartialEq)]
pub struct LabelState {
    pub ids: Vec<String>,
    pub labels: Vec<String>,
    pub faces: Vec<Face>,
    pub excluded: Vec<String>,
}

impl LabelState {
    /// The map as it is, with `excluded` dropped from recognition.
    pub fn of_map(map: &FootprintMap, excluded: &[String]) -> Result<LabelState> {
        map.label_table().ids_to_exclude(excluded)?;
        let mut excluded: Vec<String> = excluded.iter().map(|e| e.trim().to_string()).collect();
        excluded.sort();
        excluded.dedup();
        Ok(LabelState {
            ids: map.footprints.iter().map(|f| f.id.clone()).collect(),
            labels: map.footprints.iter().map(|f| f.label.clone()).collect(),
            faces: map
                .footprints
                .iter()
                .map(|f| Face::of_label(&f.label))
                .collect(),
            excluded,
        })
    }

    pub fn labeling(&self) -> Result<Labeling> {
        let labels: Vec<Option<&str>> = self
            .labels
            .iter()
            .map(|l| (!self.excluded.contains(l)).then_some(l.as_str()))
            .collect();
        Labeling::from_footprint_labels(&labels)
    }

    /// Recognized labels and their footprint counts, by label.
    pub fn recognized(&self) -> std::collections::BTreeMap<&str, usize> {
        let mut m = std::collections::BTreeMap::new();
        for l in &self.labels {
            if !self.excluded.contains(l) {
                *m.entry(l.as_str()).or_insert(0) += 1;
            }
        }
        m
    }

    fn index(&self, id: &str) -> Result<usize> {
        self.ids
            .iter()
            .position(|i| i == id)
            .ok_or_else(|| Error::invalid(format!("the map has no footprint {id:?}")))
    }

    /// The state after `edit`; `mean_recall` is a newly labeled face's recall.
    pub fn after(&self, edit: &Edit, mean_recall: f64) -> Result<LabelState> {
        let mut s = self.clone();
        match edit {
            Edit::Merge { from, into } => {
                for l in &mut s.labels {
                    if from.contains(l) {
                        *l = into.clone();
                    }
                }
            }
            Edit::Split {
                footprint,
                new_label,
                ..
            }
            | Edit::LabelFace {
                footprint,
                new_label,
            } => {
                let k = s.index(footprint)?;
                s.labels[k] = new_label.clone();
                s.faces[k].correct_report = new_label.clone();
                // A face that had no recognized label gets the recognizer's mean recall.
                if matches!(edit, Edit::LabelFace { .. }) {
                    s.faces[k].recall_per_mille =
                        Some((mean_recall.clamp(0.0, 1.0) * 1000.0).round() as u16);
                }
            }
            Edit::Drop { label } => {
                if !s.excluded.contains(label) {
                    s.excluded.push(label.clone());
                    s.excluded.sort();
                }
            }
        }
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vlgloc_core::map::{Footprint, Polygon};

    fn map() -> FootprintMap {
        let r = |x: f64| Polygon::rectangle([x, 0.0], [x + 1.0, 1.0]);
        FootprintMap::new(vec![
            Footprint::new("a", "gum", r(0.0)),
            Footprint::new("b", "snack", r(2.0)),
            Footprint::new("c", "snack", r(4.0)),
        ])
    }

    #[test]
    fn edits_relabel_and_drop() {
        let m = map();
        let s = LabelState::of_map(&m, &[]).unwrap();
        let merge = Edit::Merge {
            from: vec!["gum".into()],
            into: "snack".into(),
        };
        let after = s.after(&merge, 0.9).unwrap();
        assert_eq!(after.labels, vec!["snack", "snack", "snack"]);
        assert_eq!(after.faces[0].class, "gum");
        assert_eq!(merge.footprints(&m), vec!["a"]);
        let drop = Edit::Drop {
            label: "snack".into(),
        };
        let l = s.after(&drop, 0.9).unwrap().labeling().unwrap();
        assert_eq!(l.of_footprint, vec![Some(0), None, None]);
        assert_eq!(drop.footprints(&m).len(), 2);
        assert!(drop.relabels(&m).is_empty());
        let split = Edit::Split {
            label: "snack".into(),
            footprint: "c".into(),
            new_label: "snack 2".into(),
        };
        let mut m2 = m.clone();
        split.apply_to(&mut m2).unwrap();
        assert_eq!(m2.footprints[2].label, "snack 2");
        let json = serde_json::to_string(&split).unwrap();
        assert!(json.starts_with(r#"{"kind":"split""#), "{json}");
        assert_eq!(serde_json::from_str::<Edit>(&json).unwrap(), split);
        let face = s
            .after(
                &Edit::LabelFace {
                    footprint: "b".into(),
                    new_label: "crisps".into(),
                },
                0.84,
            )
            .unwrap();
        assert_eq!(face.faces[1].recall_per_mille, Some(840));
        assert!(s.after(&Edit::Drop { label: "x".into() }, 1.0).is_ok());
        assert!(
            s.after(
                &Edit::LabelFace {
                    footprint: "zz".into(),
                    new_label: "q".into()
                },
                1.0
            )
            .is_err()
        );
    }
}
