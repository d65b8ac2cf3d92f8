//! The labels each camera's recognizer reported (L_i), as given and as resolved against the
//! map's labels, with where in the image each was seen when the recognizer says so.

use super::extent::Extent;
use crate::error::{Error, Result};
use crate::map::LabelTable;
use crate::map::footprints::LabelId;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::path::Path;

/// Detections file: `{"cameras": [["snack", "drink"], [], ["microwave oven"]]}`, one list per
/// camera in rig order. A list may mix plain labels and objects that also say where in the
/// image the label is: `{"label": "snack", "extent": [u0, u1]}` with 0 ≤ u0 ≤ u1 ≤ 1 the
/// horizontal image fraction, 0 at the image's left edge (the counter-clockwise end of the
/// field of view) ([`Extent`]). A label may appear more than once (two shelves of `drink`,
/// each with its extent). Other top-level members (e.g. `unmatched`, `latency_ms` written by
/// a recognizer) are accepted and ignored here.
///
/// In memory the names stay one list per camera (`cameras`, as they always were); `extents`
/// runs alongside: `extents[i][j]` is the extent of `cameras[i][j]`, and `extents` is empty
/// when no name has one. Without extents the file is written exactly as before (plain
/// strings).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(try_from = "DetectionsIn", into = "DetectionsOut")]
pub struct Detections {
    pub cameras: Vec<Vec<String>>,
    /// Per camera, per name of `cameras`: its extent, when reported. Empty when no name has
    /// one; otherwise of the same shape as `cameras`.
    pub extents: Vec<Vec<Option<Extent>>>,
}

/// The file as read: each entry a string or an object.
#[derive(Deserialize)]
struct DetectionsIn {
    cameras: Vec<Vec<Value>>,
}

/// The file as written: plain strings, and objects for names with an extent.
#[derive(Serialize)]
struct DetectionsOut {
    cameras: Vec<Vec<EntryOut>>,
}

#[derive(Serialize)]
#[serde(untagged)]
enum EntryOut {
    Name(String),
    Located { label: String, extent: Extent },
}

impl TryFrom<DetectionsIn> for Detections {
    type Error = String;
    fn try_from(d: DetectionsIn) -> std::result::Result<Detections, String> {
        let mut out = Detections::default();
        for (i, cam) in d.cameras.iter().enumerate() {
            out.ensure_cameras(i + 1);
            for (j, entry) in cam.iter().enumerate() {
                let (name, extent) = parse_entry(entry)
                    .map_err(|why| format!("cameras[{i}][{j}] (camera {i}): {why}"))?;
                out.push(i, name, extent);
            }
        }
        Ok(out)
    }
}

/// One entry of a camera's list: `"snack"` or `{"label": "snack", "extent": [u0, u1]}`
/// (`extent` may be left out or null).
fn parse_entry(v: &Value) -> std::result::Result<(String, Option<Extent>), String> {
    let o = match v {
        Value::String(s) => return Ok((s.clone(), None)),
        Value::Object(o) => o,
        other => {
            return Err(format!(
                "expected a label or {{\"label\": …, \"extent\": [u0, u1]}}, got {other}"
            ));
        }
    };
    if let Some(k) = o.keys().find(|k| *k != "label" && *k != "extent") {
        return Err(format!(
            "unknown member {k:?} (an entry has `label` and optionally `extent`)"
        ));
    }
    let label = match o.get("label") {
        Some(Value::String(s)) => s.clone(),
        Some(other) => return Err(format!("`label` must be a string, got {other}")),
        None => return Err("an object entry needs a `label`".into()),
    };
    let extent = match o.get("extent") {
        None | Some(Value::Null) => None,
        Some(Value::Array(a)) if a.len() == 2 => {
            let end = |k: usize| {
                a[k].as_f64().ok_or_else(|| {
                    format!(
                        "label {label:?}: extent must be [u0, u1] of numbers, got {}",
                        Value::Array(a.clone())
                    )
                })
            };
            Some(Extent::new(end(0)?, end(1)?).map_err(|e| format!("label {label:?}: {e}"))?)
        }
        Some(other) => {
            return Err(format!(
                "label {label:?}: extent must be [u0, u1] (fractions of the image width, 0 = left edge), got {other}"
            ));
        }
    };
    Ok((label, extent))
}

impl From<Detections> for DetectionsOut {
    fn from(d: Detections) -> DetectionsOut {
        let cameras = d
            .cameras
            .iter()
            .enumerate()
            .map(|(i, cam)| {
                cam.iter()
                    .enumerate()
                    .map(|(j, name)| match d.extent(i, j) {
                        Some(extent) => EntryOut::Located {
                            label: name.clone(),
                            extent,
                        },
                        None => EntryOut::Name(name.clone()),
                    })
                    .collect()
            })
            .collect();
        DetectionsOut { cameras }
    }
}

impl Detections {
    /// Detections without extents: the paper's observation.
    pub fn new(cameras: Vec<Vec<String>>) -> Detections {
        Detections {
            cameras,
            extents: vec![],
        }
    }

    pub fn from_json_str(text: &str, location: &str) -> Result<Detections> {
        let d: Detections =
            serde_json::from_str(text).map_err(|e| Error::format(location, e.to_string()))?;
        for (i, cam) in d.cameras.iter().enumerate() {
            if let Some(j) = cam.iter().position(|l| l.trim().is_empty()) {
                return Err(Error::format(
                    location,
                    format!("cameras[{i}][{j}] is an empty label"),
                ));
            }
        }
        Ok(d)
    }

    pub fn load(path: &Path) -> Result<Detections> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Detections::from_json_str(&text, &path.display().to_string())
    }

    /// Whether any name carries an extent.
    pub fn has_extents(&self) -> bool {
        self.extents.iter().flatten().any(Option::is_some)
    }

    /// The extent of `cameras[camera][j]`, if reported.
    pub fn extent(&self, camera: usize, j: usize) -> Option<Extent> {
        self.extents.get(camera)?.get(j).copied().flatten()
    }

    /// Add a name to camera `camera`'s list (cameras up to it are created), keeping
    /// `extents` in step with `cameras`.
    pub fn push(&mut self, camera: usize, name: String, extent: Option<Extent>) {
        self.ensure_cameras(camera + 1);
        if extent.is_some() && self.extents.is_empty() {
            self.extents = self.cameras.iter().map(|c| vec![None; c.len()]).collect();
        }
        if !self.extents.is_empty() {
            self.extents[camera].push(extent);
        }
        self.cameras[camera].push(name);
    }

    /// At least `n` cameras (the new ones seeing nothing), `extents` kept in step.
    pub fn ensure_cameras(&mut self, n: usize) {
        while self.cameras.len() < n {
            self.cameras.push(vec![]);
        }
        if !self.extents.is_empty() {
            while self.extents.len() < self.cameras.len() {
                self.extents.push(vec![]);
            }
        }
    }

    /// The same names without any extent (what the paper's method sees).
    pub fn without_extents(&self) -> Detections {
        Detections::new(self.cameras.clone())
    }

    /// `extents` is empty or of the shape of `cameras`, and every extent is valid; errors
    /// name the camera and the label.
    pub fn validate(&self) -> Result<()> {
        if self.extents.is_empty() {
            return Ok(());
        }
        if self.extents.len() != self.cameras.len()
            || self
                .extents
                .iter()
                .zip(&self.cameras)
                .any(|(e, c)| e.len() != c.len())
        {
            return Err(Error::invalid(
                "detections: the extents do not line up with the names (one per name, or none)",
            ));
        }
        for (i, (names, extents)) in self.cameras.iter().zip(&self.extents).enumerate() {
            for (name, e) in names.iter().zip(extents) {
                if let Some(e) = e {
                    e.check().map_err(|why| {
                        Error::invalid(format!("detections: camera {i}, label {name:?}: {why}"))
                    })?;
                }
            }
        }
        Ok(())
    }
}

/// The extents one camera reported for one map label.
#[derive(Clone, Debug, PartialEq)]
pub struct LabelExtents {
    pub label: LabelId,
    /// In the order reported (a label seen twice has two).
    pub extents: Vec<Extent>,
    /// Every report of the label by this camera carried an extent, so the label is seen
    /// nowhere else in the image; false when it was also reported without one.
    pub complete: bool,
}

/// Detections resolved against a map's labels: L_i as label ids, plus the names that are not
/// map labels (kept and reported, never silently dropped) and those excluded on request.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct ResolvedDetections {
    /// L_i per camera: distinct map label ids, sorted.
    pub labels: Vec<Vec<LabelId>>,
    /// Per camera, the reported names that are not labels of the map.
    pub unmatched: Vec<Vec<String>>,
    /// Per camera, the reported map labels dropped because they were excluded.
    pub excluded: Vec<Vec<String>>,
    /// Per camera, the labels of `labels` reported with at least one extent, sorted by label.
    pub extents: Vec<Vec<LabelExtents>>,
}

impl ResolvedDetections {
    /// Resolve names to label ids. Matching is exact after trimming surrounding whitespace
    /// (the recognizers do the fuzzy matching and report what they changed).
    pub fn resolve(
        det: &Detections,
        table: &LabelTable,
        excluded: &[LabelId],
        n_cameras: usize,
    ) -> Result<Self> {
        if det.cameras.len() != n_cameras {
            return Err(Error::invalid(format!(
                "detections list {} camera(s) but the rig has {n_cameras}; give one list per camera in rig order (an empty list when a camera saw nothing)",
                det.cameras.len()
            )));
        }
        det.validate()?;
        // One flag per label: resolving is O(names · log labels), whatever the exclusions.
        let mut is_excluded = vec![false; table.labels.len()];
        for id in excluded {
            if let Some(flag) = is_excluded.get_mut(id.0 as usize) {
                *flag = true;
            }
        }
        let mut out = ResolvedDetections::default();
        for (i, cam) in det.cameras.iter().enumerate() {
            let (mut ids, mut unmatched, mut excl) = (vec![], vec![], vec![]);
            let mut located: Vec<(LabelId, Option<Extent>)> = vec![];
            for (j, name) in cam.iter().enumerate() {
                let name = name.trim();
                match table.id(name) {
                    Some(id) if is_excluded[id.0 as usize] => excl.push(name.to_string()),
                    Some(id) => {
                        ids.push(id);
                        located.push((id, det.extent(i, j)));
                    }
                    None => unmatched.push(name.to_string()),
                }
            }
            ids.sort();
            ids.dedup();
            // Stable: each label's extents stay in the order reported.
            located.sort_by_key(|(id, _)| *id);
            let mut extents: Vec<LabelExtents> = vec![];
            for group in located.chunk_by(|a, b| a.0 == b.0) {
                let found: Vec<Extent> = group.iter().filter_map(|(_, e)| *e).collect();
                if !found.is_empty() {
                    extents.push(LabelExtents {
                        label: group[0].0,
                        complete: found.len() == group.len(),
                        extents: found,
                    });
                }
            }
            out.labels.push(ids);
            out.unmatched.push(unmatched);
            out.excluded.push(excl);
            out.extents.push(extents);
        }
        Ok(out)
    }

    pub fn total_unmatched(&self) -> usize {
        self.unmatched.iter().map(Vec::len).sum()
    }

    /// Whether any camera reported an extent for a usable label.
    pub fn has_extents(&self) -> bool {
        self.extents.iter().any(|c| !c.is_empty())
    }

    /// The same without extents (the paper's observation).
    pub fn without_extents(&self) -> ResolvedDetections {
        ResolvedDetections {
            extents: self.labels.iter().map(|_| vec![]).collect(),
            ..self.clone()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detection_names_are_resolved_and_unmatched_kept() {
        let map = crate::map::FootprintMap::new(vec![crate::map::Footprint::new(
            "a",
            "snack",
            crate::map::Polygon::rectangle([0.0, 0.0], [1.0, 1.0]),
        )]);
        let t = map.label_table();
        let d = Detections::new(vec![
            vec!["snack".into(), " snack ".into(), "cup noodle".into()],
            vec![],
        ]);
        let r = ResolvedDetections::resolve(&d, &t, &[], 2).unwrap();
        assert_eq!(r.labels, vec![vec![LabelId(0)], vec![]]);
        assert_eq!(r.unmatched[0], vec!["cup noodle"]);
        assert!(!r.has_extents());
        let e = ResolvedDetections::resolve(&d, &t, &[], 3).unwrap_err();
        assert!(e.to_string().contains("rig has 3"), "{e}");
    }

    #[test]
    fn cameras_that_see_nothing_after_an_extent_read_back() {
        // What the simulator writes when the last cameras report nothing.
        let text = r#"{"cameras": [[{"label": "drink", "extent": [0.1, 0.3]}], [], []]}"#;
        let d = Detections::from_json_str(text, "detections.json").unwrap();
        assert_eq!(d.cameras.len(), 3);
        assert_eq!(d.extents.len(), 3);
        assert!(d.validate().is_ok());
        let back = serde_json::to_string(&d).unwrap();
        assert_eq!(Detections::from_json_str(&back, "again").unwrap(), d);
    }

    #[test]
    fn plain_and_located_entries_mix() {
        let text = r#"{"cameras": [["drink", {"label": "snack", "extent": [0.1, 0.3]}],
            [{"label": "snack"}, {"label": "drink", "extent": null}], []], "unmatched": [[], [], []]}"#;
        let d = Detections::from_json_str(text, "d.json").unwrap();
        assert_eq!(d.cameras[0], vec!["drink", "snack"]);
        assert_eq!(d.extent(0, 1), Some(Extent { u0: 0.1, u1: 0.3 }));
        assert_eq!(d.extent(0, 0), None);
        assert_eq!(d.cameras[1], vec!["snack", "drink"]);
        assert!(d.has_extents());
        // Written back: plain strings stay plain, located ones are objects.
        let back = serde_json::to_string(&d).unwrap();
        assert_eq!(
            back,
            r#"{"cameras":[["drink",{"label":"snack","extent":[0.1,0.3]}],["snack","drink"],[]]}"#
        );
        assert_eq!(Detections::from_json_str(&back, "back").unwrap(), d);
        // Without extents the file is exactly the old one.
        let plain = Detections::new(vec![vec!["a".into()], vec![]]);
        assert_eq!(
            serde_json::to_string(&plain).unwrap(),
            r#"{"cameras":[["a"],[]]}"#
        );
        assert_eq!(
            Detections::from_json_str(r#"{"cameras":[["a"],[]]}"#, "x").unwrap(),
            plain
        );
    }

    #[test]
    fn invalid_extents_name_the_camera_and_label() {
        for (text, why) in [
            (
                r#"{"cameras": [[], [{"label": "snack", "extent": [0.7, 0.2]}]]}"#,
                "u0 must not exceed u1",
            ),
            (
                r#"{"cameras": [[], [{"label": "snack", "extent": [0.2, 1.2]}]]}"#,
                "[0, 1]",
            ),
            (
                r#"{"cameras": [[], [{"label": "snack", "extent": [0.2]}]]}"#,
                "[u0, u1]",
            ),
            (
                r#"{"cameras": [[], [{"label": "snack", "extent": ["a", 0.3]}]]}"#,
                "numbers",
            ),
            (
                r#"{"cameras": [[], [{"label": "snack", "extents": [0.1, 0.3]}]]}"#,
                "unknown member",
            ),
            (r#"{"cameras": [[], [{"extent": [0.1, 0.3]}]]}"#, "`label`"),
            (r#"{"cameras": [[], [3]]}"#, "expected a label"),
        ] {
            let e = Detections::from_json_str(text, "d.json")
                .unwrap_err()
                .to_string();
            assert!(e.contains("d.json") && e.contains("camera 1"), "{e}");
            assert!(e.contains(why), "{why}: {e}");
            if !why.contains("label") && why != "unknown member" {
                assert!(e.contains("snack"), "{e}");
            }
        }
        // Built in code: NaN is named with its camera and label.
        let mut d = Detections::default();
        d.push(0, "snack".into(), None);
        d.push(
            1,
            "drink".into(),
            Some(Extent {
                u0: f64::NAN,
                u1: 0.2,
            }),
        );
        let e = d.validate().unwrap_err().to_string();
        assert!(
            e.contains("camera 1") && e.contains("drink") && e.contains("finite"),
            "{e}"
        );
    }

    #[test]
    fn extents_resolve_per_label_and_know_when_complete() {
        let map = crate::map::FootprintMap::new(vec![
            crate::map::Footprint::new(
                "a",
                "snack",
                crate::map::Polygon::rectangle([0.0, 0.0], [1.0, 1.0]),
            ),
            crate::map::Footprint::new(
                "b",
                "drink",
                crate::map::Polygon::rectangle([2.0, 0.0], [3.0, 1.0]),
            ),
        ]);
        let t = map.label_table();
        let (snack, drink) = (t.id("snack").unwrap(), t.id("drink").unwrap());
        let e = |u0, u1| Some(Extent { u0, u1 });
        let mut d = Detections::default();
        d.push(0, "snack".into(), e(0.1, 0.2));
        d.push(0, "drink".into(), e(0.5, 0.6));
        d.push(0, "snack".into(), e(0.8, 0.9));
        d.push(0, "drink".into(), None);
        d.push(0, "pillar".into(), e(0.0, 0.1));
        let r = ResolvedDetections::resolve(&d, &t, &[], 1).unwrap();
        let mut want = vec![
            LabelExtents {
                label: snack,
                extents: vec![e(0.1, 0.2).unwrap(), e(0.8, 0.9).unwrap()],
                complete: true,
            },
            LabelExtents {
                label: drink,
                extents: vec![e(0.5, 0.6).unwrap()],
                complete: false,
            },
        ];
        want.sort_by_key(|l| l.label);
        assert_eq!(r.extents[0], want);
        assert_eq!(r.unmatched[0], vec!["pillar"]);
        // Excluded labels take their extents with them.
        let r = ResolvedDetections::resolve(&d, &t, &[snack], 1).unwrap();
        assert_eq!(r.extents[0].len(), 1);
        assert!(!r.without_extents().has_extents());
    }
}
