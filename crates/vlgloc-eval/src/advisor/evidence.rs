//! A [`ConfusionModel`] measured from logged localizations ([`super::log`]): per camera
//! view, the labels the map predicts at the ground truth are what the camera could see
//! (P) and the map labels it reported are R.
//!
//! - recall of l: share of views with l ∈ P that report l;
//! - `reported_as` (l → r): a view that misses the labels M = P \ R and reports the extra
//!   labels E = R \ P pairs each of M with each of E at weight 1 / max(|M|, |E|) (so no view
//!   counts more than once for a label), per view where l was seen;
//! - false positives of r: the rest of r's weight as an extra, per view;
//! - precision of r: share of its reports with r ∈ P.
//!
//! Records without a ground truth are used only when no record has one, through the map's
//! prediction at the estimate (which agrees with the reports more than the truth would; the
//! model says so in its `source`). Labels a run excluded were not asked for: views ignore
//! them. Labels the current map lacks are ignored.

use super::confusion::{ConfusionModel, LabelConfusion};
use super::log::LogRecord;
use std::collections::{BTreeMap, BTreeSet};

#[derive(Default)]
struct Counts {
    seen: f64,
    correct: f64,
    reported: f64,
    reported_seen: f64,
    as_other: BTreeMap<String, f64>,
    false_positive: f64,
}

/// Measure a model from `records`, for a map whose labels are `map_labels`.
pub fn from_records(records: &[LogRecord], map_labels: &[String]) -> ConfusionModel {
    let with_truth = records
        .iter()
        .filter(|r| {
            r.cameras
                .iter()
                .any(|c| c.predicted_at_ground_truth.is_some())
        })
        .count();
    let use_estimate = with_truth == 0;
    let known: BTreeSet<&str> = map_labels.iter().map(String::as_str).collect();
    let mut tally = Tally::default();
    for r in records {
        let excluded: BTreeSet<&str> = r.exclude_labels.iter().map(|s| s.trim()).collect();
        let keep = |l: &&str| known.contains(l) && !excluded.contains(l);
        for c in &r.cameras {
            let truth = match (&c.predicted_at_ground_truth, use_estimate) {
                (Some(t), _) => t,
                (None, true) => &c.predicted_at_estimate,
                (None, false) => continue,
            };
            let p: BTreeSet<&str> = truth.iter().map(String::as_str).filter(keep).collect();
            let reported: BTreeSet<&str> = c
                .recognized
                .iter()
                .chain(&c.excluded)
                .map(String::as_str)
                .filter(keep)
                .collect();
            tally.add_view(&p, &reported);
        }
    }
    let views = tally.views;
    let (default_recall, labels, false_positives) = tally.rates();
    ConfusionModel {
        source: format!(
            "{} logged localizations ({views} camera views{})",
            records.len(),
            if use_estimate {
                "; no ground truth logged, so against the map's prediction at the estimate"
            } else {
                ", against the map's prediction at the ground truth"
            }
        ),
        default_recall,
        labels,
        false_positives,
    }
}

/// The counts of every label over the camera views, before they become rates.
#[derive(Default)]
struct Tally {
    counts: BTreeMap<String, Counts>,
    views: usize,
}

impl Tally {
    /// One camera view: `p`, the labels it could see, and `reported`, those it reported.
    fn add_view(&mut self, p: &BTreeSet<&str>, reported: &BTreeSet<&str>) {
        let counts = &mut self.counts;
        self.views += 1;
        let missed: Vec<&str> = p.difference(reported).copied().collect();
        let extra: Vec<&str> = reported.difference(p).copied().collect();
        for &l in p {
            let e = counts.entry(l.to_string()).or_default();
            e.seen += 1.0;
            if reported.contains(l) {
                e.correct += 1.0;
            }
        }
        for &l in reported {
            let e = counts.entry(l.to_string()).or_default();
            e.reported += 1.0;
            if p.contains(l) {
                e.reported_seen += 1.0;
            }
        }
        // Each missed label pairs with each extra one, a view counting at most once per label.
        let w = 1.0 / missed.len().max(extra.len()).max(1) as f64;
        for &r in &extra {
            for &m in &missed {
                *counts
                    .entry(m.to_string())
                    .or_default()
                    .as_other
                    .entry(r.to_string())
                    .or_insert(0.0) += w;
            }
            counts.entry(r.to_string()).or_default().false_positive +=
                1.0 - w * missed.len() as f64;
        }
    }

    /// The rates: the recall of labels no view saw (the share of every label seen that was
    /// reported), per label seen its confusion, and per label its false positives per view.
    fn rates(&self) -> (f64, BTreeMap<String, LabelConfusion>, BTreeMap<String, f64>) {
        let (seen, correct) = self
            .counts
            .values()
            .fold((0.0, 0.0), |(s, c), k| (s + k.seen, c + k.correct));
        let default_recall = if seen > 0.0 { correct / seen } else { 1.0 };
        let mut labels = BTreeMap::new();
        let mut false_positives = BTreeMap::new();
        for (l, k) in &self.counts {
            if k.seen > 0.0 {
                labels.insert(
                    l.clone(),
                    LabelConfusion {
                        recall: k.correct / k.seen,
                        reported_as: k
                            .as_other
                            .iter()
                            .map(|(r, w)| (r.clone(), w / k.seen))
                            .collect(),
                        precision: (k.reported > 0.0).then(|| k.reported_seen / k.reported),
                        seen: Some(k.seen as u64),
                        reported: Some(k.reported as u64),
                    },
                );
            }
            if k.false_positive > 1e-12 && self.views > 0 {
                false_positives.insert(l.clone(), k.false_positive / self.views as f64);
            }
        }
        (default_recall, labels, false_positives)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::advisor::log::CameraLog;

    fn view(truth: &[&str], reported: &[&str]) -> CameraLog {
        let v = |s: &[&str]| s.iter().map(|x| x.to_string()).collect::<Vec<_>>();
        CameraLog {
            recognized: v(reported),
            predicted_at_ground_truth: Some(v(truth)),
            ..Default::default()
        }
    }

    #[test]
    fn confusions_recall_and_false_positives_are_counted() {
        let rec = |cameras| LogRecord {
            t: 0.0,
            source: "eval".into(),
            map: "m".into(),
            frame: None,
            exclude_labels: vec![],
            error_m: None,
            cameras,
        };
        let records = vec![
            rec(vec![
                view(&["gum"], &["snack"]),
                view(&["snack"], &["snack"]),
            ]),
            rec(vec![
                view(&["gum"], &["gum"]),
                view(&["drink"], &["drink", "snack"]),
            ]),
            rec(vec![view(
                &["gum", "drink"],
                &["snack", "drink", "magazine"],
            )]),
        ];
        let labels: Vec<String> = ["drink", "gum", "snack"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let m = from_records(&records, &labels);
        m.validate().unwrap();
        let gum = &m.labels["gum"];
        assert!((gum.recall - 1.0 / 3.0).abs() < 1e-12);
        assert!((gum.reported_as["snack"] - 2.0 / 3.0).abs() < 1e-12);
        let snack = &m.labels["snack"];
        assert_eq!(snack.reported, Some(4));
        assert!((snack.precision.unwrap() - 0.25).abs() < 1e-12);
        // One snack reported beside a drink seen and reported: a false positive in 5 views.
        assert!((m.false_positives["snack"] - 0.2).abs() < 1e-12);
        assert!(!m.false_positives.contains_key("magazine"));
        assert!(m.source.contains("ground truth"));
    }
}
