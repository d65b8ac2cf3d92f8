//! Where in the image a recognizer saw each label: the extents a backend read
//! (`[u0, u1]`, fractions of the image width, 0 at the left edge) matched to map labels
//! like the names they belong to. An extent a model got wrong (NaN, outside [0, 1],
//! reversed) is dropped with a note naming the camera and the label, never an error: the
//! label itself still counts.

use super::matching::LabelMatcher;
use vlgloc_core::observation::Extent;
pub use vlgloc_core::observation::recognition::LocatedLabel;

/// The extents of one camera's answer, matched to labels.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Located {
    /// In the order given; a label seen twice (two shelves) has two.
    pub extents: Vec<LocatedLabel>,
    /// Labels of `extents` that were also given without an extent: they may be elsewhere
    /// in the image too.
    pub unlocated: Vec<String>,
    pub notes: Vec<String>,
}

/// Match `names[j]` with its raw extent `extents[j]` (`None`: given without one) to the
/// labels of `matcher`; excluded labels and names that are not labels are left out.
pub fn locate(
    camera: &str,
    names: &[String],
    extents: &[Option<[f64; 2]>],
    matcher: &LabelMatcher,
) -> Located {
    let mut out = Located::default();
    let mut plain: Vec<String> = vec![];
    for (name, raw) in names
        .iter()
        .zip(extents.iter().chain(std::iter::repeat(&None)))
    {
        let Some((i, _)) = matcher.match_name(name) else {
            continue;
        };
        if matcher.is_excluded(i) {
            continue;
        }
        let label = matcher.label(i).to_string();
        match raw {
            None => plain.push(label),
            Some([u0, u1]) => match Extent::new(*u0, *u1) {
                Ok(extent) => out.extents.push(LocatedLabel { label, extent }),
                Err(why) => {
                    out.notes.push(format!(
                        "{camera}: the extent of {label:?} was ignored: {why}"
                    ));
                    plain.push(label);
                }
            },
        }
    }
    for l in plain {
        if out.extents.iter().any(|e| e.label == l) && !out.unlocated.contains(&l) {
            out.unlocated.push(l);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extents_follow_their_names_and_bad_ones_become_notes() {
        let labels: Vec<String> = ["snack", "drink"].map(String::from).to_vec();
        let m = LabelMatcher::new(&labels, &["gum".to_string()]);
        let names: Vec<String> = ["Snacks", "drink", "drink", "gum", "pillar", "snack"]
            .map(String::from)
            .to_vec();
        let l = locate(
            "front",
            &names,
            &[
                Some([0.1, 0.2]),
                Some([0.7, 0.3]),
                Some([0.5, 0.6]),
                Some([0.0, 0.1]),
                Some([0.2, 0.3]),
                None,
            ],
            &m,
        );
        assert_eq!(
            l.extents,
            vec![
                LocatedLabel {
                    label: "snack".into(),
                    extent: Extent { u0: 0.1, u1: 0.2 }
                },
                LocatedLabel {
                    label: "drink".into(),
                    extent: Extent { u0: 0.5, u1: 0.6 }
                },
            ]
        );
        // `drink`'s reversed extent was dropped, so drink may be elsewhere too; so may snack.
        assert_eq!(l.unlocated, vec!["drink", "snack"]);
        assert_eq!(l.notes.len(), 1);
        assert!(
            l.notes[0].contains("front") && l.notes[0].contains("drink"),
            "{:?}",
            l.notes
        );
    }
}
