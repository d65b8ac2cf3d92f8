//! The labeled footprint map M = {(l_i, R_i)}: polygons in the map frame, each carrying a
//! text label. Several footprints may share a label. Labels are interned to [`LabelId`]s so
//! hot loops never touch strings; relabeling changes only the footprint → label table.

use crate::geometry::Aabb;
use std::collections::BTreeMap;

/// Index of a distinct label in [`FootprintMap::labels`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct LabelId(pub u16);

impl LabelId {
    /// No label: what [`LabelTable::footprint_labels_excluding`] gives an excluded
    /// footprint (it still blocks the rays, but nobody can report it).
    pub const NONE: LabelId = LabelId(u16::MAX);
}

/// Index of a footprint in [`FootprintMap::footprints`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct FootprintIndex(pub u16);

/// A simple polygon with optional holes. Rings are stored as given in the file (open: the
/// closing vertex is not repeated); orientation is normalised only where geometry is built.
#[derive(Clone, Debug, PartialEq)]
pub struct Polygon {
    pub exterior: Vec<[f64; 2]>,
    pub holes: Vec<Vec<[f64; 2]>>,
}

impl Polygon {
    pub fn rectangle(min: [f64; 2], max: [f64; 2]) -> Self {
        Polygon {
            exterior: vec![min, [max[0], min[1]], max, [min[0], max[1]]],
            holes: vec![],
        }
    }

    pub fn rings(&self) -> impl Iterator<Item = &Vec<[f64; 2]>> {
        std::iter::once(&self.exterior).chain(self.holes.iter())
    }

    /// Point-in-polygon by the even-odd rule (holes excluded).
    pub fn contains(&self, p: [f64; 2]) -> bool {
        self.rings().filter(|r| ring_contains(r, p)).count() % 2 == 1
    }

    pub fn area_m2(&self) -> f64 {
        signed_area(&self.exterior).abs()
            - self.holes.iter().map(|h| signed_area(h).abs()).sum::<f64>()
    }

    pub fn aabb(&self) -> Aabb {
        Aabb::of_points(&self.exterior)
    }
}

/// Shoelace signed area; positive for counter-clockwise rings.
pub fn signed_area(ring: &[[f64; 2]]) -> f64 {
    let n = ring.len();
    (0..n)
        .map(|i| {
            let (a, b) = (ring[i], ring[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        * 0.5
}

/// Crossing-number test of one ring.
pub fn ring_contains(ring: &[[f64; 2]], p: [f64; 2]) -> bool {
    let n = ring.len();
    let mut inside = false;
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (ring[i], ring[j]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
            if p[0] < x {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

/// One GeoJSON Feature: a stable id, a label and one or more polygons (a MultiPolygon is
/// one footprint with several parts). `properties` holds every other property verbatim and
/// `extra` every foreign member of the Feature, so a load–save round trip loses nothing.
#[derive(Clone, Debug, PartialEq)]
pub struct Footprint {
    pub id: String,
    pub label: String,
    pub polygons: Vec<Polygon>,
    /// True when the file stored a MultiPolygon (kept so saving writes the same type).
    pub multi: bool,
    pub properties: serde_json::Map<String, serde_json::Value>,
    pub extra: serde_json::Map<String, serde_json::Value>,
}

impl Footprint {
    pub fn new(id: impl Into<String>, label: impl Into<String>, polygon: Polygon) -> Self {
        Footprint {
            id: id.into(),
            label: label.into(),
            polygons: vec![polygon],
            multi: false,
            properties: Default::default(),
            extra: Default::default(),
        }
    }

    pub fn contains(&self, p: [f64; 2]) -> bool {
        self.polygons.iter().any(|poly| poly.contains(p))
    }

    pub fn aabb(&self) -> Aabb {
        self.polygons
            .iter()
            .fold(Aabb::empty(), |bb, p| bb.union(&p.aabb()))
    }
}

/// The labeled footprint map, with labels interned.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FootprintMap {
    pub footprints: Vec<Footprint>,
    /// Foreign members of the FeatureCollection (e.g. `name`, `crs`), preserved.
    pub extra: serde_json::Map<String, serde_json::Value>,
}

impl FootprintMap {
    pub fn new(footprints: Vec<Footprint>) -> Self {
        FootprintMap {
            footprints,
            extra: Default::default(),
        }
    }

    /// Distinct labels, sorted; a label's position here is its [`LabelId`].
    pub fn labels(&self) -> Vec<String> {
        let mut l: Vec<String> = self.footprints.iter().map(|f| f.label.clone()).collect();
        l.sort();
        l.dedup();
        l
    }

    /// The footprint → label table for the current labels.
    pub fn label_table(&self) -> LabelTable {
        let labels = self.labels();
        let footprint_label = self
            .footprints
            .iter()
            .map(|f| LabelId(labels.binary_search(&f.label).expect("label listed") as u16))
            .collect();
        LabelTable {
            labels,
            footprint_label,
        }
    }

    /// Number of footprints per label, sorted by label.
    pub fn label_counts(&self) -> BTreeMap<String, usize> {
        let mut m = BTreeMap::new();
        for f in &self.footprints {
            *m.entry(f.label.clone()).or_insert(0) += 1;
        }
        m
    }

    pub fn aabb(&self) -> Aabb {
        self.footprints
            .iter()
            .fold(Aabb::empty(), |bb, f| bb.union(&f.aabb()))
    }

    /// Whether a point lies inside any footprint.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        self.footprints.iter().any(|f| f.contains(p))
    }

    pub fn is_empty(&self) -> bool {
        self.footprints.is_empty()
    }
}

/// What `new` changes in `old` besides labels, one line per difference (empty: labels
/// only). Footprints are matched by id; their order does not matter. Used for the
/// label-only role: staff may relabel, not move, add, remove or reshape footprints.
pub fn changes_beyond_labels(old: &FootprintMap, new: &FootprintMap) -> Vec<String> {
    let mut out = Vec::new();
    let by_id: BTreeMap<&str, &Footprint> =
        old.footprints.iter().map(|f| (f.id.as_str(), f)).collect();
    let new_ids: std::collections::BTreeSet<&str> =
        new.footprints.iter().map(|f| f.id.as_str()).collect();
    for f in &new.footprints {
        let Some(o) = by_id.get(f.id.as_str()) else {
            out.push(format!("adds footprint {:?}", f.id));
            continue;
        };
        if o.polygons != f.polygons || o.multi != f.multi {
            out.push(format!("changes the shape of footprint {:?}", f.id));
        }
        if o.properties != f.properties {
            let mut keys: Vec<&String> = o
                .properties
                .iter()
                .filter(|(k, v)| f.properties.get(*k) != Some(v))
                .map(|(k, _)| k)
                .chain(
                    f.properties
                        .keys()
                        .filter(|k| !o.properties.contains_key(*k)),
                )
                .collect();
            keys.sort();
            keys.dedup();
            out.push(format!(
                "changes properties {keys:?} of footprint {:?}",
                f.id
            ));
        }
        if o.extra != f.extra {
            out.push(format!("changes the members of footprint {:?}", f.id));
        }
    }
    for f in &old.footprints {
        if !new_ids.contains(f.id.as_str()) {
            out.push(format!("removes footprint {:?}", f.id));
        }
    }
    if old.extra != new.extra {
        out.push("changes the collection's members".to_string());
    }
    out
}

/// Interned labels: `labels[LabelId]` and `footprint_label[FootprintIndex]`.
#[derive(Clone, Debug, PartialEq)]
pub struct LabelTable {
    pub labels: Vec<String>,
    pub footprint_label: Vec<LabelId>,
}

impl LabelTable {
    pub fn id(&self, label: &str) -> Option<LabelId> {
        self.labels
            .binary_search_by(|l| l.as_str().cmp(label))
            .ok()
            .map(|i| LabelId(i as u16))
    }

    pub fn name(&self, id: LabelId) -> &str {
        &self.labels[id.0 as usize]
    }

    pub fn label_of(&self, f: FootprintIndex) -> LabelId {
        self.footprint_label[f.0 as usize]
    }

    /// Each footprint's label, [`LabelId::NONE`] for those whose label is in `excluded`.
    pub fn footprint_labels_excluding(&self, excluded: &[LabelId]) -> Vec<LabelId> {
        self.footprint_label
            .iter()
            .map(|l| {
                if excluded.contains(l) {
                    LabelId::NONE
                } else {
                    *l
                }
            })
            .collect()
    }

    /// Resolve the names of labels to exclude (`--exclude-label`), rejecting ones the map
    /// does not have.
    pub fn ids_to_exclude(&self, names: &[String]) -> crate::Result<Vec<LabelId>> {
        names
            .iter()
            .map(|n| {
                self.id(n.trim()).ok_or_else(|| {
                    const SHOWN: usize = 30;
                    let mut shown = self.labels[..self.labels.len().min(SHOWN)].join(", ");
                    if self.labels.len() > SHOWN {
                        shown.push_str(&format!(", … ({} in all)", self.labels.len()));
                    }
                    crate::Error::invalid(format!(
                        "cannot exclude label {n:?}: the map has no such label (labels: {shown})"
                    ))
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polygon_with_hole_contains() {
        let mut p = Polygon::rectangle([0.0, 0.0], [4.0, 4.0]);
        p.holes
            .push(vec![[1.0, 1.0], [3.0, 1.0], [3.0, 3.0], [1.0, 3.0]]);
        assert!(p.contains([0.5, 0.5]));
        assert!(!p.contains([2.0, 2.0]));
        assert!(!p.contains([5.0, 2.0]));
        assert!((p.area_m2() - 12.0).abs() < 1e-12);
    }

    #[test]
    fn labels_are_interned_sorted() {
        let m = FootprintMap::new(vec![
            Footprint::new("a", "snack", Polygon::rectangle([0.0, 0.0], [1.0, 1.0])),
            Footprint::new("b", "drink", Polygon::rectangle([2.0, 0.0], [3.0, 1.0])),
            Footprint::new("c", "snack", Polygon::rectangle([4.0, 0.0], [5.0, 1.0])),
        ]);
        let t = m.label_table();
        assert_eq!(t.labels, vec!["drink", "snack"]);
        assert_eq!(t.footprint_label, vec![LabelId(1), LabelId(0), LabelId(1)]);
        assert_eq!(t.id("snack"), Some(LabelId(1)));
        assert_eq!(t.id("gum"), None);
    }
}
