//! The recognizer's errors on top of what the cameras see: confusions between related
//! labels (`gum` reported as `snack`), and false positives — names reported where nothing
//! of the kind is (a map label, or an unmapped name such as `wooden panel`).

use crate::observation::Detections;
use crate::sim::world::Env;
use crate::{Error, Result};
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

/// A confusion: a recognizer that sees `seen` reports `reported` with probability `p`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Confusion {
    pub seen: String,
    pub reported: String,
    pub p: f64,
}

/// The recognizer's errors beyond missed detections.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PerceptionModel {
    pub confusions: Vec<Confusion>,
    /// Probability, per camera and frame, of one false positive.
    pub p_false_positive: f64,
    /// Share of false positives that name a map label (the rest name `unmapped_names`).
    pub false_positive_mapped_share: f64,
    /// Names a recognizer invents that the map does not have.
    pub unmapped_names: Vec<String>,
}

impl Default for PerceptionModel {
    fn default() -> Self {
        PerceptionModel {
            confusions: vec![],
            p_false_positive: 0.08,
            false_positive_mapped_share: 0.5,
            unmapped_names: vec!["wooden panel".into()],
        }
    }
}

impl PerceptionModel {
    /// A recognizer that reports exactly what is visible.
    pub fn perfect() -> Self {
        PerceptionModel {
            confusions: vec![],
            p_false_positive: 0.0,
            false_positive_mapped_share: 0.0,
            unmapped_names: vec![],
        }
    }

    /// The failure modes the paper shows, per environment.
    pub fn for_env(env: Env) -> Self {
        let c = |seen: &str, reported: &str, p: f64| Confusion {
            seen: seen.into(),
            reported: reported.into(),
            p,
        };
        let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        match env {
            Env::UgUa => PerceptionModel {
                unmapped_names: names(&["wooden panel", "pillar"]),
                ..Default::default()
            },
            Env::UgDa => PerceptionModel {
                // Letters of similar shape.
                confusions: [("E", "F"), ("F", "E"), ("O", "Q"), ("Q", "O"), ("C", "G")]
                    .iter()
                    .chain(&[("P", "R"), ("R", "P"), ("M", "N"), ("N", "M"), ("U", "V")])
                    .chain(&[("V", "U"), ("I", "J")])
                    .map(|(a, b)| c(a, b, 0.1))
                    .collect(),
                unmapped_names: names(&["wooden panel", "book"]),
                ..Default::default()
            },
            Env::DgUa => PerceptionModel {
                confusions: vec![
                    c("desk", "table", 0.3),
                    c("cabinet", "shelf", 0.3),
                    c("sofa", "chair", 0.1),
                ],
                unmapped_names: names(&["wooden panel", "monitor", "picture frame"]),
                ..Default::default()
            },
            Env::DgDa => PerceptionModel {
                confusions: vec![
                    c("armchair", "sofa", 0.3),
                    c("bookcase", "shelf", 0.4),
                    c("wardrobe", "cupboard", 0.2),
                    c("dining table", "coffee table", 0.15),
                    c("coffee table", "dining table", 0.15),
                    c("office chair", "dining chair", 0.2),
                    c("dishwasher", "washing machine", 0.2),
                ],
                unmapped_names: names(&["wooden panel", "curtain", "picture frame"]),
                ..Default::default()
            },
            Env::Retail => PerceptionModel {
                // Packaged confectionery is "snack" to a VLM; bread sometimes too.
                confusions: vec![
                    c("gum", "snack", 0.6),
                    c("chocolate", "snack", 0.5),
                    c("bread", "snack", 0.2),
                    c("rice ball", "bread", 0.1),
                ],
                p_false_positive: 0.12,
                unmapped_names: names(&["wooden panel", "magazine", "ice cream"]),
                ..Default::default()
            },
            Env::RetailSubst => PerceptionModel {
                // Tiles are unambiguous; an occasional misread tile.
                p_false_positive: 0.03,
                false_positive_mapped_share: 0.8,
                unmapped_names: names(&["Z0"]),
                ..Default::default()
            },
            Env::Tiny => PerceptionModel::perfect(),
        }
    }

    /// The model with `seen` reported as `reported` at rate `p`, replacing that pair's
    /// rate if it had one (the sensitivity sweep's knob).
    pub fn with_confusion(mut self, seen: &str, reported: &str, p: f64) -> Self {
        self.confusions
            .retain(|c| !(c.seen == seen && c.reported == reported));
        self.confusions.push(Confusion {
            seen: seen.into(),
            reported: reported.into(),
            p,
        });
        self
    }

    /// Parse `SEEN=REPORTED:P` (e.g. `gum=snack:0.9`).
    pub fn parse_confusion(text: &str) -> Result<(String, String, f64)> {
        let bad = || {
            Error::invalid(format!(
                "confusion {text:?}: write SEEN=REPORTED:P, e.g. gum=snack:0.9"
            ))
        };
        let (seen, rest) = text.split_once('=').ok_or_else(bad)?;
        let (reported, p) = rest.rsplit_once(':').ok_or_else(bad)?;
        let p: f64 = p.trim().parse().map_err(|_| bad())?;
        if seen.trim().is_empty() || reported.trim().is_empty() || !(0.0..=1.0).contains(&p) {
            return Err(bad());
        }
        Ok((seen.trim().to_string(), reported.trim().to_string(), p))
    }

    pub fn validate(&self) -> Result<()> {
        for (i, c) in self.confusions.iter().enumerate() {
            if !(0.0..=1.0).contains(&c.p)
                || c.seen.trim().is_empty()
                || c.reported.trim().is_empty()
            {
                return Err(Error::invalid(format!(
                    "perception model: confusions[{i}] needs non-empty labels and p in [0, 1]: {c:?}"
                )));
            }
        }
        if !(0.0..=1.0).contains(&self.p_false_positive)
            || !(0.0..=1.0).contains(&self.false_positive_mapped_share)
        {
            return Err(Error::invalid(
                "perception model: p_false_positive and false_positive_mapped_share must be in [0, 1]",
            ));
        }
        Ok(())
    }

    /// Turn the visible labels of each camera into what the recognizer reports.
    /// `map_labels` are the labels a false positive may name. Every camera draws the same
    /// number of random values per visible label, so outcomes are stable under the seed.
    pub fn apply(
        &self,
        visible: &[Vec<String>],
        map_labels: &[String],
        rng: &mut impl Rng,
    ) -> Detections {
        let cameras = visible
            .iter()
            .map(|labels| {
                let mut out: Vec<String> = labels
                    .iter()
                    .map(|l| {
                        let u: f64 = rng.random();
                        let mut acc = 0.0;
                        for c in self.confusions.iter().filter(|c| &c.seen == l) {
                            acc += c.p;
                            if u < acc {
                                return c.reported.clone();
                            }
                        }
                        l.clone()
                    })
                    .collect();
                let (u_fp, u_kind, u_pick): (f64, f64, f64) =
                    (rng.random(), rng.random(), rng.random());
                if u_fp < self.p_false_positive {
                    let mapped = u_kind < self.false_positive_mapped_share;
                    // Mapped false positives name a label this camera does not see.
                    let pool: Vec<&String> = if mapped {
                        map_labels.iter().filter(|m| !labels.contains(m)).collect()
                    } else {
                        self.unmapped_names.iter().collect()
                    };
                    if !pool.is_empty() {
                        let k = ((u_pick * pool.len() as f64) as usize).min(pool.len() - 1);
                        out.push(pool[k].clone());
                    }
                }
                out.sort();
                out.dedup();
                out
            })
            .collect();
        Detections { cameras }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn confusions_and_false_positives() {
        let m = PerceptionModel {
            confusions: vec![Confusion {
                seen: "gum".into(),
                reported: "snack".into(),
                p: 1.0,
            }],
            p_false_positive: 1.0,
            false_positive_mapped_share: 0.0,
            unmapped_names: vec!["wooden panel".into()],
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let d = m.apply(&[vec!["gum".into(), "drink".into()]], &[], &mut rng);
        assert_eq!(d.cameras[0], vec!["drink", "snack", "wooden panel"]);
    }

    #[test]
    fn confusion_rates_are_set_from_text() {
        let (s, r, p) = PerceptionModel::parse_confusion("gum=snack:0.9").unwrap();
        let m = PerceptionModel::for_env(Env::Retail).with_confusion(&s, &r, p);
        let gum: Vec<_> = m.confusions.iter().filter(|c| c.seen == "gum").collect();
        assert_eq!(gum.len(), 1);
        assert_eq!(gum[0].p, 0.9);
        for bad in ["gum", "gum=snack", "gum=snack:2", "=snack:0.1"] {
            assert!(PerceptionModel::parse_confusion(bad).is_err(), "{bad}");
        }
    }
}
