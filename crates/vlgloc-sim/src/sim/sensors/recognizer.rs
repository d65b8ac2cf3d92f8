//! The recognizer's errors on top of what the cameras see: confusions between related
//! labels (`gum` reported as `snack`), and false positives — names reported where nothing
//! of the kind is (a map label, or an unmapped name such as `wooden panel`); and, when it
//! says where in the image each label is, errors in those extents ([`ExtentNoise`]).

use super::true_geometry::{SeenObject, labels_of};
use crate::sim::world::Env;
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};
use vlgloc_core::observation::{Detections, Extent};
use vlgloc_core::{Error, Result};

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
    /// Whether and how precisely the recognizer says where in the image each label is
    /// (`None`: labels only, the paper's observation).
    #[serde(default)]
    pub extents: Option<ExtentNoise>,
}

/// Errors of the extents a recognizer reports: each end of an object's true extent moves by
/// a Gaussian error, and some labels come without an extent. A false positive gets an
/// extent of its own (a random place and width), as a model would invent one.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExtentNoise {
    /// σ of the error of each end, as a fraction of the image width.
    pub sigma: f64,
    /// Probability that a reported object comes without its extent (a plain label).
    pub p_missing: f64,
}

impl ExtentNoise {
    /// What we call realistic for a VLM asked for each label's horizontal extent: each end
    /// off by σ = 5 % of the image width (4.4° of an 87° camera), one extent in ten missing.
    /// An assumption, not a measurement (see docs/results.md, "where in the image").
    pub const REALISTIC: ExtentNoise = ExtentNoise {
        sigma: 0.05,
        p_missing: 0.1,
    };
    /// Exact extents, never missing.
    pub const PERFECT: ExtentNoise = ExtentNoise {
        sigma: 0.0,
        p_missing: 0.0,
    };

    pub fn validate(&self) -> Result<()> {
        if !(self.sigma.is_finite()
            && (0.0..=1.0).contains(&self.sigma)
            && (0.0..=1.0).contains(&self.p_missing))
        {
            return Err(Error::invalid(format!(
                "perception model: extents need sigma in [0, 1] (a fraction of the image width) and p_missing in [0, 1], got {self:?}"
            )));
        }
        Ok(())
    }

    /// `e` as reported: each end moved by N(0, σ²), clamped to [0, 1] and put in order, or
    /// `None` when missing. Draws three values whatever happens.
    pub fn report(&self, e: Extent, rng: &mut impl Rng) -> Option<Extent> {
        let (miss, [n0, n1]) = (rng.random::<f64>(), normal_pair(rng));
        let (a, b) = (
            (e.u0 + self.sigma * n0).clamp(0.0, 1.0),
            (e.u1 + self.sigma * n1).clamp(0.0, 1.0),
        );
        (miss >= self.p_missing).then(|| Extent {
            u0: a.min(b),
            u1: a.max(b),
        })
    }
}

/// Two independent standard normal values (Box–Muller), from two uniform draws.
fn normal_pair(rng: &mut impl Rng) -> [f64; 2] {
    let (u, v): (f64, f64) = (rng.random(), rng.random());
    let r = (-2.0 * (1.0 - u).ln()).sqrt();
    let a = std::f64::consts::TAU * v;
    [r * a.cos(), r * a.sin()]
}

impl Default for PerceptionModel {
    fn default() -> Self {
        PerceptionModel {
            confusions: vec![],
            p_false_positive: 0.08,
            false_positive_mapped_share: 0.5,
            unmapped_names: vec!["wooden panel".into()],
            extents: Some(ExtentNoise::REALISTIC),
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
            extents: Some(ExtentNoise::PERFECT),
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
            Env::Supermarket => PerceptionModel {
                // A family's specific names reported as its general one, and neighbours
                // within a family taken for each other.
                confusions: vec![
                    c("soft drinks", "drinks", 0.3),
                    c("juice", "drinks", 0.2),
                    c("energy drinks", "soft drinks", 0.2),
                    c("cookies", "biscuits", 0.3),
                    c("biscuits", "cookies", 0.3),
                    c("candy", "chocolate", 0.2),
                    c("apples", "fruit", 0.3),
                    c("citrus", "fruit", 0.3),
                    c("berries", "fruit", 0.2),
                    c("salad", "vegetables", 0.2),
                    c("frozen meals", "frozen pizza", 0.2),
                    c("cider", "beer", 0.2),
                ],
                p_false_positive: 0.12,
                unmapped_names: names(&["wooden panel", "price sign", "shopping cart", "sale"]),
                ..Default::default()
            },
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
        if let Some(e) = &self.extents {
            e.validate()?;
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
        Detections::new(
            self.apply_traced(visible, map_labels, rng)
                .into_iter()
                .map(|cam| cam.into_iter().map(|(name, _)| name).collect())
                .collect(),
        )
    }

    /// [`PerceptionModel::apply`] to the detected objects of each camera, with the extents
    /// the recognizer reports ([`PerceptionModel::extents`]): each object of a reported
    /// label carries its true extent moved by [`ExtentNoise`] (a label seen as two objects
    /// is reported twice), a confused label the extents of what was seen, a false positive
    /// a random extent. The labels are exactly `apply`'s from the same `rng`; the extents
    /// draw from `extent_rng` only, so they never change which labels are reported.
    pub fn apply_with_extents(
        &self,
        detected: &[Vec<SeenObject>],
        map_labels: &[String],
        rng: &mut impl Rng,
        extent_rng: &mut impl Rng,
    ) -> Detections {
        let traced = self.apply_traced(&labels_of(detected), map_labels, rng);
        let Some(noise) = self.extents else {
            return Detections::new(
                traced
                    .into_iter()
                    .map(|cam| cam.into_iter().map(|(name, _)| name).collect())
                    .collect(),
            );
        };
        let mut out = Detections::default();
        for (i, (cam, objects)) in traced.iter().zip(detected).enumerate() {
            // Through `ensure_cameras`, so that a camera that reports nothing after one
            // that reported an extent keeps `extents` in step with `cameras`.
            out.ensure_cameras(i + 1);
            for (name, sources) in cam {
                let seen: Vec<&SeenObject> = objects
                    .iter()
                    .filter(|o| {
                        sources
                            .iter()
                            .any(|s| s.as_deref() == Some(o.label.as_str()))
                    })
                    .collect();
                if seen.is_empty() {
                    // A false positive: an invented place and width.
                    let (c, w): (f64, f64) = (extent_rng.random(), extent_rng.random());
                    let w = 0.05 + 0.25 * w;
                    let e = Extent {
                        u0: (c - w / 2.0).max(0.0),
                        u1: (c + w / 2.0).min(1.0),
                    };
                    out.push(i, name.clone(), noise.report(e, extent_rng));
                }
                for o in seen {
                    out.push(i, name.clone(), noise.report(o.extent, extent_rng));
                }
            }
        }
        out
    }

    /// What `apply` reports per camera, sorted and distinct, each name with the visible
    /// labels it stands for (`None`: a false positive).
    fn apply_traced(
        &self,
        visible: &[Vec<String>],
        map_labels: &[String],
        rng: &mut impl Rng,
    ) -> Vec<Vec<(String, Vec<Option<String>>)>> {
        visible
            .iter()
            .map(|labels| {
                let mut out: Vec<(String, Option<String>)> = labels
                    .iter()
                    .map(|l| {
                        let u: f64 = rng.random();
                        let mut acc = 0.0;
                        for c in self.confusions.iter().filter(|c| &c.seen == l) {
                            acc += c.p;
                            if u < acc {
                                return (c.reported.clone(), Some(l.clone()));
                            }
                        }
                        (l.clone(), Some(l.clone()))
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
                        out.push((pool[k].clone(), None));
                    }
                }
                out.sort_by(|a, b| a.0.cmp(&b.0));
                let mut merged: Vec<(String, Vec<Option<String>>)> = vec![];
                for (name, source) in out {
                    match merged.last_mut() {
                        Some((last, sources)) if *last == name => sources.push(source),
                        _ => merged.push((name, vec![source])),
                    }
                }
                merged
            })
            .collect()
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
            extents: None,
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

    #[test]
    fn a_camera_that_sees_nothing_keeps_the_extents_in_step() {
        let obj = SeenObject {
            label: "drink".into(),
            apparent_deg: 10.0,
            range_m: 2.0,
            extent: Extent { u0: 0.1, u1: 0.2 },
        };
        let m = PerceptionModel {
            p_false_positive: 0.0,
            extents: Some(ExtentNoise::PERFECT),
            ..Default::default()
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut ext_rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let d = m.apply_with_extents(&[vec![obj], vec![], vec![]], &[], &mut rng, &mut ext_rng);
        assert_eq!(d.cameras.len(), 3);
        assert_eq!(d.extents.len(), 3);
        assert!(d.validate().is_ok());
    }

    #[test]
    fn extents_follow_the_objects_and_never_change_the_labels() {
        let obj = |label: &str, u0, u1| SeenObject {
            label: label.into(),
            apparent_deg: 10.0,
            range_m: 2.0,
            extent: Extent { u0, u1 },
        };
        let detected = vec![vec![
            obj("drink", 0.1, 0.2),
            obj("drink", 0.6, 0.7),
            obj("gum", 0.3, 0.4),
        ]];
        let m = PerceptionModel {
            confusions: vec![Confusion {
                seen: "gum".into(),
                reported: "snack".into(),
                p: 1.0,
            }],
            p_false_positive: 0.0,
            extents: Some(ExtentNoise::PERFECT),
            ..Default::default()
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut ext_rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let d = m.apply_with_extents(&detected, &[], &mut rng, &mut ext_rng);
        assert_eq!(d.cameras[0], vec!["drink", "drink", "snack"]);
        assert_eq!(d.extent(0, 1), Some(Extent { u0: 0.6, u1: 0.7 }));
        assert_eq!(
            d.extent(0, 2),
            Some(Extent { u0: 0.3, u1: 0.4 }),
            "gum's place"
        );
        // The labels are those of `apply`, whatever the extent noise.
        for noise in [
            ExtentNoise::PERFECT,
            ExtentNoise::REALISTIC,
            ExtentNoise {
                sigma: 0.3,
                p_missing: 0.5,
            },
        ] {
            let m = PerceptionModel {
                extents: Some(noise),
                ..PerceptionModel::for_env(Env::Retail)
            };
            let mut a = rand_chacha::ChaCha8Rng::seed_from_u64(7);
            let mut b = rand_chacha::ChaCha8Rng::seed_from_u64(7);
            let mut e = rand_chacha::ChaCha8Rng::seed_from_u64(8);
            let with = m.apply_with_extents(&detected, &["bread".into()], &mut a, &mut e);
            let plain = m.apply(&labels_of(&detected), &["bread".into()], &mut b);
            let mut names = with.cameras[0].clone();
            names.dedup();
            assert_eq!(names, plain.cameras[0]);
            assert!(with.validate().is_ok());
        }
    }
}
