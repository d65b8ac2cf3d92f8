//! [`Outcomes`]: a [`ConfusionModel`] applied to a map under one [`Labeling`] — what each
//! camera reports when it sees given faces, drawn reproducibly.
//!
//! Each footprint is a [`Face`]: what it *is* (the label the model describes it by) and what
//! a correct report of it is called now. A report names a label of the current labeling or
//! is lost: after `gum` is merged into `snack`, a `gum` face reported as `gum` reports nothing
//! (the map no longer has `gum`; recorded detections replayed on the edited map behave so)
//! and reported as `snack` matches; after `snack` is dropped from recognition its reports are
//! lost. A camera that sees several footprints of one face class reports the class once.
//! Draws are keyed by (pose, sample, camera, face class name), so two labelings of the same
//! map see the same random numbers (common random numbers make their difference less noisy).

use super::confusion::ConfusionModel;
use super::labeling::{Labeling, set_bit};
use super::signatures::FootprintSignatures;
use std::collections::HashMap;
use vlgloc_core::mcl::hypotheses::splitmix64 as mix;

const NOTHING: u16 = u16::MAX;

/// What a footprint is, and what a correct report of it names now.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Face {
    /// The label the confusion model describes it by.
    pub class: String,
    /// The label a correct report names (its class, unless an edit renamed this face).
    pub correct_report: String,
    /// Recall replacing the model's, per mille (a newly labeled face).
    pub recall_per_mille: Option<u16>,
}

impl Face {
    pub fn of_label(label: &str) -> Face {
        Face {
            class: label.to_string(),
            correct_report: label.to_string(),
            recall_per_mille: None,
        }
    }
}

/// The model compiled for one labeling.
pub struct Outcomes {
    /// Face class per footprint.
    class_of_footprint: Vec<u16>,
    /// Per face class: cumulative (reported label id or `NOTHING`, P) outcomes.
    tables: Vec<Vec<(u16, f64)>>,
    /// Per face class: the hash of its name (key of its draws).
    class_keys: Vec<u64>,
    /// (label id, P, key) of false positives.
    false_positives: Vec<(u16, f64, u64)>,
    words: usize,
}

impl Outcomes {
    /// `faces[f]` for footprint f (map order).
    pub fn new(model: &ConfusionModel, faces: &[Face], labeling: &Labeling) -> Outcomes {
        let id = |name: &str| labeling.id(name).unwrap_or(NOTHING);
        let mut class_of: HashMap<&Face, u16> = HashMap::new();
        let mut tables = vec![];
        let mut class_keys = vec![];
        let class_of_footprint = faces
            .iter()
            .map(|face| {
                *class_of.entry(face).or_insert_with(|| {
                    let c = model.of(&face.class);
                    let recall = face
                        .recall_per_mille
                        .map_or(c.recall, |r| r as f64 / 1000.0);
                    let mut table = vec![(id(&face.correct_report), recall)];
                    for (r, p) in &c.reported_as {
                        table.push((id(r), *p));
                    }
                    let mut acc = 0.0;
                    for e in &mut table {
                        acc += e.1;
                        e.1 = acc;
                    }
                    tables.push(table);
                    class_keys.push(hash_str(&format!(
                        "{}\u{0}{}",
                        face.class, face.correct_report
                    )));
                    (tables.len() - 1) as u16
                })
            })
            .collect();
        let false_positives = model
            .false_positives
            .iter()
            .filter(|(_, p)| **p > 0.0)
            .filter_map(|(l, p)| labeling.id(l).map(|i| (i, *p, hash_str(l))))
            .collect();
        Outcomes {
            class_of_footprint,
            tables,
            class_keys,
            false_positives,
            words: labeling.words(),
        }
    }

    /// What the cameras report at evaluation pose `k` of `sigs`, draw `sample`: written as
    /// a label signature into `out` (`n_cameras × words` words); `classes` is scratch.
    pub fn draw(
        &self,
        sigs: &FootprintSignatures,
        k: usize,
        sample: u64,
        classes: &mut Vec<(usize, u16)>,
        out: &mut [u64],
    ) {
        let w = self.words;
        out.fill(0);
        classes.clear();
        sigs.for_each_footprint(sigs.pose_signature(k), |cam, f| {
            classes.push((cam, self.class_of_footprint[f.0 as usize]))
        });
        classes.sort_unstable();
        classes.dedup();
        let base = mix(mix(k as u64 ^ 0x9E37_79B9_7F4A_7C15) ^ sample);
        for &(cam, class) in classes.iter() {
            let u = uniform(mix(base ^ cam as u64) ^ self.class_keys[class as usize]);
            if let Some(&(label, _)) = self.tables[class as usize].iter().find(|e| u < e.1)
                && label != NOTHING
            {
                set_bit(&mut out[cam * w..(cam + 1) * w], label);
            }
        }
        let cameras = out.len() / w;
        for cam in 0..cameras {
            for &(label, p, key) in &self.false_positives {
                if uniform(mix(base ^ (cam as u64).wrapping_add(0x51)) ^ key) < p {
                    set_bit(&mut out[cam * w..(cam + 1) * w], label);
                }
            }
        }
    }
}

/// FNV-1a of a string.
fn hash_str(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

/// A uniform number in [0, 1) from a hash.
fn uniform(h: u64) -> f64 {
    (mix(h) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniforms_are_uniform() {
        let n = 100_000;
        let mean = (0..n).map(uniform).sum::<f64>() / n as f64;
        assert!((mean - 0.5).abs() < 0.01, "{mean}");
        assert!((0..n).all(|i| (0.0..1.0).contains(&uniform(i))));
    }
}
