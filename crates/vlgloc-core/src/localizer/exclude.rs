//! What excluding a label means ([`ExcludeMode`]). Either way the label leaves the
//! detections and the recognizer's prompt; `unlabel` (the default, and the behaviour before
//! there was a choice) keeps its footprints as unlabeled solids that still block the rays,
//! `remove` takes them out of the visibility geometry, so rays pass to what lies behind
//! ("excluded from the map"). Hypotheses stay where they were either way (the robot still
//! cannot stand inside a shelf), so both modes score the same hypotheses.

use crate::Result;
use crate::map::{FootprintIndex, FootprintMap};
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ExcludeMode {
    /// The footprints stay and block the rays, unlabeled.
    #[default]
    Unlabel,
    /// The footprints leave the geometry: rays pass through.
    Remove,
}

impl ExcludeMode {
    pub fn is_unlabel(&self) -> bool {
        *self == ExcludeMode::Unlabel
    }

    pub fn name(self) -> &'static str {
        match self {
            ExcludeMode::Unlabel => "unlabel",
            ExcludeMode::Remove => "remove",
        }
    }
}

impl std::fmt::Display for ExcludeMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The footprints an exclusion takes out of the geometry, ascending: none in `unlabel`
/// mode, every footprint of an excluded label in `remove` mode (unknown labels are an
/// error, as for the detections).
pub fn removed_footprints(
    footprints: &FootprintMap,
    exclude_labels: &[String],
    mode: ExcludeMode,
) -> Result<Vec<FootprintIndex>> {
    let table = footprints.label_table();
    let excluded = table.ids_to_exclude(exclude_labels)?;
    if mode == ExcludeMode::Unlabel || excluded.is_empty() {
        return Ok(vec![]);
    }
    Ok(table
        .footprint_label
        .iter()
        .enumerate()
        .filter(|(_, l)| excluded.contains(l))
        .map(|(i, _)| FootprintIndex(i as u16))
        .collect())
}
