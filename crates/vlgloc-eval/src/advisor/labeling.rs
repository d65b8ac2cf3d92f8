//! [`Labeling`]: which recognizable label each footprint carries — the map's labels minus
//! those dropped from recognition (their footprints still block the rays: unlabeled
//! solids) — as ids, so the hot loops of the advisor never touch strings. Label sets are
//! bitsets of [`Labeling::words`] u64 words per camera.

use vlgloc_core::map::FootprintMap;
use vlgloc_core::{Error, Result};

#[derive(Clone, Debug, PartialEq)]
pub struct Labeling {
    /// Recognizable labels, sorted; a label's position is its id.
    pub names: Vec<String>,
    /// Per footprint (map order), its label id, `None` for an unlabeled solid.
    pub of_footprint: Vec<Option<u16>>,
}

impl Labeling {
    /// The map's labels, with `excluded` dropped from recognition (each must be a label of
    /// the map, as for the localizer's `exclude_labels`).
    pub fn new(map: &FootprintMap, excluded: &[String]) -> Result<Labeling> {
        map.label_table().ids_to_exclude(excluded)?;
        let labels: Vec<Option<&str>> = map
            .footprints
            .iter()
            .map(|f| {
                let dropped = excluded.iter().any(|e| e.trim() == f.label);
                (!dropped).then_some(f.label.as_str())
            })
            .collect();
        Labeling::from_footprint_labels(&labels)
    }

    /// From each footprint's label (`None`: unlabeled solid).
    pub fn from_footprint_labels(labels: &[Option<&str>]) -> Result<Labeling> {
        let mut names: Vec<String> = labels.iter().flatten().map(|s| s.to_string()).collect();
        names.sort();
        names.dedup();
        if names.len() >= u16::MAX as usize {
            return Err(Error::invalid(format!(
                "{} labels; the advisor handles at most {}",
                names.len(),
                u16::MAX - 1
            )));
        }
        let of_footprint = labels
            .iter()
            .map(|l| l.map(|l| names.binary_search_by(|n| n.as_str().cmp(l)).unwrap() as u16))
            .collect();
        Ok(Labeling {
            names,
            of_footprint,
        })
    }

    pub fn id(&self, name: &str) -> Option<u16> {
        self.names
            .binary_search_by(|n| n.as_str().cmp(name))
            .ok()
            .map(|i| i as u16)
    }

    pub fn name(&self, id: u16) -> &str {
        &self.names[id as usize]
    }

    /// u64 words of one camera's label set.
    pub fn words(&self) -> usize {
        self.names.len().div_ceil(64).max(1)
    }

    /// The label (as its name) of each footprint, `None` where unlabeled.
    pub fn footprint_names(&self) -> Vec<Option<&str>> {
        self.of_footprint
            .iter()
            .map(|l| l.map(|l| self.name(l)))
            .collect()
    }
}

/// Set bit `id` of a label set.
#[inline]
pub fn set_bit(words: &mut [u64], id: u16) {
    words[id as usize / 64] |= 1u64 << (id % 64);
}

/// The ids of the bits set in a label set, ascending.
pub fn bits(words: &[u64]) -> impl Iterator<Item = u16> + '_ {
    words.iter().enumerate().flat_map(|(w, &word)| {
        let mut v = word;
        std::iter::from_fn(move || {
            if v == 0 {
                return None;
            }
            let b = v.trailing_zeros();
            v &= v - 1;
            Some((w * 64) as u16 + b as u16)
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use vlgloc_core::map::{Footprint, Polygon};

    #[test]
    fn excluded_labels_leave_unlabeled_solids() {
        let r = |x: f64| Polygon::rectangle([x, 0.0], [x + 1.0, 1.0]);
        let map = FootprintMap::new(vec![
            Footprint::new("a", "snack", r(0.0)),
            Footprint::new("b", "drink", r(2.0)),
            Footprint::new("c", "snack", r(4.0)),
        ]);
        let l = Labeling::new(&map, &["snack".into()]).unwrap();
        assert_eq!(l.names, vec!["drink"]);
        assert_eq!(l.of_footprint, vec![None, Some(0), None]);
        assert!(Labeling::new(&map, &["gum".into()]).is_err());
        let mut w = vec![0u64; 2];
        set_bit(&mut w, 3);
        set_bit(&mut w, 70);
        assert_eq!(bits(&w).collect::<Vec<_>>(), vec![3, 70]);
    }
}
