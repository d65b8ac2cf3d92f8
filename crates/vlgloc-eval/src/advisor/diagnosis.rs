//! Per label, what the confusion model says about it ([`LabelReport`]): how often it is
//! recognized, how often its reports are right, and which labels are reported as it — a
//! label other labels are often reported as (`snack` for `gum` and `chocolate`) is the
//! over-abstract kind the paper warns of.

use super::confusion::ConfusionModel;
use super::suggest::MIN_CONFUSION;
use serde::Serialize;
use vlgloc_core::map::FootprintMap;

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LabelReport {
    pub label: String,
    pub footprints: usize,
    pub recall: f64,
    /// Measured share of its reports that were right (logs only).
    pub precision: Option<f64>,
    /// (seen label, P(reported as this label | seen)), most likely first.
    pub reported_for: Vec<(String, f64)>,
    /// Some other label is reported as this one at least [`MIN_CONFUSION`] of the time.
    pub over_abstract: bool,
}

/// One report per map label, over-abstract labels first (most confusions drawn first).
pub fn diagnose(map: &FootprintMap, model: &ConfusionModel) -> Vec<LabelReport> {
    let pairs = model.pairs();
    let mut out: Vec<LabelReport> = map
        .label_counts()
        .into_iter()
        .map(|(label, footprints)| {
            let reported_for: Vec<(String, f64)> = pairs
                .iter()
                .filter(|(s, r, _)| r == &label && s != &label)
                .map(|(s, _, p)| (s.clone(), *p))
                .collect();
            let c = model.of(&label);
            LabelReport {
                over_abstract: reported_for.iter().any(|(_, p)| *p >= MIN_CONFUSION),
                recall: c.recall,
                precision: c.precision,
                reported_for,
                footprints,
                label,
            }
        })
        .collect();
    let drawn = |r: &LabelReport| r.reported_for.iter().map(|x| x.1).sum::<f64>();
    out.sort_by(|a, b| {
        b.over_abstract
            .cmp(&a.over_abstract)
            .then(drawn(b).total_cmp(&drawn(a)))
            .then(a.label.cmp(&b.label))
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::advisor::confusion::LabelConfusion;
    use vlgloc_core::map::{Footprint, Polygon};

    #[test]
    fn the_label_others_are_reported_as_comes_first() {
        let r = |x: f64| Polygon::rectangle([x, 0.0], [x + 1.0, 1.0]);
        let map = FootprintMap::new(vec![
            Footprint::new("a", "gum", r(0.0)),
            Footprint::new("b", "snack", r(2.0)),
            Footprint::new("c", "drink", r(4.0)),
        ]);
        let mut m = ConfusionModel::perfect();
        m.labels.insert(
            "gum".into(),
            LabelConfusion {
                reported_as: [("snack".to_string(), 0.5)].into(),
                ..LabelConfusion::exact(0.4)
            },
        );
        let d = diagnose(&map, &m);
        assert_eq!(d[0].label, "snack");
        assert!(d[0].over_abstract);
        assert_eq!(d[0].reported_for, vec![("gum".to_string(), 0.5)]);
        assert!(!d[1].over_abstract);
    }
}
