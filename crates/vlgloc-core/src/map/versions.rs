//! Versioned storage of a map's footprints: every save is validated, recorded in
//! `<map>/.history/`, and written atomically; a save names the version it was based on, and a
//! stale one is refused, so no edit is ever silently overwritten.
//!
//! A version is the first 16 hex digits of the SHA-256 of the `footprints.geojson` bytes, so
//! it is also a content check: the same content always has the same version.

use super::{FOOTPRINTS_FILE, FootprintMap, geojson};
use crate::files::{remove_stale_temp_files, write_atomic};
use crate::limits::Limits;
use crate::{Error, Result};
use serde::Serialize;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

pub const HISTORY_DIR: &str = ".history";

/// The version of a footprints file's content.
pub fn version_of(bytes: &[u8]) -> String {
    let digest = Sha256::digest(bytes);
    digest[..8].iter().map(|b| format!("{b:02x}")).collect()
}

/// The bytes and version currently on disk (an absent file is the empty collection).
pub fn current(map_dir: &Path) -> Result<(Vec<u8>, String)> {
    current_within(map_dir, &Limits::default())
}

/// [`current`], refusing a file larger than `limits.max_map_bytes`.
pub fn current_within(map_dir: &Path, limits: &Limits) -> Result<(Vec<u8>, String)> {
    let path = map_dir.join(FOOTPRINTS_FILE);
    let bytes = match crate::files::read_within(&path, limits.max_map_bytes, "--max-map-bytes") {
        Ok(b) => b,
        Err(Error::Io { source, .. }) if source.kind() == std::io::ErrorKind::NotFound => {
            serialise(&FootprintMap::default()).into_bytes()
        }
        Err(e) => return Err(e),
    };
    let v = version_of(&bytes);
    Ok((bytes, v))
}

fn serialise(map: &FootprintMap) -> String {
    geojson::footprints_to_text(map)
}

/// Which versions a save may replace (an HTTP `If-Match`: `*`, or a list of tags).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum BasedOn {
    /// Whatever is current.
    Any,
    /// One of these versions.
    OneOf(Vec<String>),
}

impl BasedOn {
    pub fn version(v: impl Into<String>) -> BasedOn {
        BasedOn::OneOf(vec![v.into()])
    }

    pub fn matches(&self, current: &str) -> bool {
        match self {
            BasedOn::Any => true,
            BasedOn::OneOf(v) => v.iter().any(|v| v == current),
        }
    }
}

impl std::fmt::Display for BasedOn {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BasedOn::Any => f.write_str("*"),
            BasedOn::OneOf(v) if v.is_empty() => f.write_str("(none: weak tags never match)"),
            BasedOn::OneOf(v) => f.write_str(&v.join(", ")),
        }
    }
}

#[derive(Debug, PartialEq, Eq)]
pub enum SaveOutcome {
    /// `version` is current; `unchanged` when the content was already that (nothing
    /// written, no version added).
    Saved { version: String, unchanged: bool },
    /// The save was based on another version than `current`.
    Conflict { current: String },
    /// A [`SavePolicy::LabelsOnly`] save that changes more than labels: nothing written;
    /// `changes` says what (see [`crate::map::footprints::changes_beyond_labels`]).
    Refused {
        current: String,
        changes: Vec<String>,
    },
}

/// What a save may change: everything (the edit token), or only labels (the label-only
/// token), checked against the version on disk under the same lock as the version check.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SavePolicy {
    Any,
    LabelsOnly,
}

/// Save `map` if the file is at a version `based_on` accepts. The caller serialises
/// concurrent saves of one map (the check and the write are not atomic across processes).
///
/// The order keeps the history true after a crash at any point: the version being
/// replaced is recorded first (if it is not yet), then the new content becomes current,
/// then it is recorded; a crash before the last step leaves a current version that the
/// next save records. Then the history is pruned ([`prune`]).
pub fn save(
    map_dir: &Path,
    map: &FootprintMap,
    based_on: &BasedOn,
    limits: &Limits,
) -> Result<SaveOutcome> {
    save_with_policy(map_dir, map, based_on, limits, SavePolicy::Any)
}

/// [`save`], refusing ([`SaveOutcome::Refused`]) a [`SavePolicy::LabelsOnly`] save that
/// changes anything but labels. A map whose current file does not parse accepts no
/// label-only save (there is nothing to compare with).
pub fn save_with_policy(
    map_dir: &Path,
    map: &FootprintMap,
    based_on: &BasedOn,
    limits: &Limits,
    policy: SavePolicy,
) -> Result<SaveOutcome> {
    let (old_bytes, current_version) = current_within(map_dir, limits)?;
    if !based_on.matches(&current_version) {
        return Ok(SaveOutcome::Conflict {
            current: current_version,
        });
    }
    let text = serialise(map);
    // Refuse anything the loader would refuse, before touching the disk.
    geojson::parse_footprints_with(&text, FOOTPRINTS_FILE, limits)?;
    let old = std::str::from_utf8(&old_bytes)
        .ok()
        .and_then(|old| geojson::parse_footprints_with(old, FOOTPRINTS_FILE, limits).ok());
    if policy == SavePolicy::LabelsOnly {
        let changes = match &old {
            Some(old) => crate::map::footprints::changes_beyond_labels(old, map),
            None => vec!["replaces a footprints file that does not load".to_string()],
        };
        if !changes.is_empty() {
            return Ok(SaveOutcome::Refused {
                current: current_version,
                changes,
            });
        }
    }
    // The same footprints as now (however the file is formatted): nothing to save.
    let unchanged = old.is_some_and(|old| old == *map);
    if unchanged {
        return Ok(SaveOutcome::Saved {
            version: current_version,
            unchanged: true,
        });
    }
    let version = version_of(text.as_bytes());
    let history = map_dir.join(HISTORY_DIR);
    std::fs::create_dir_all(&history).map_err(|e| Error::io(&history, e))?;
    let listed = list(map_dir)?;
    // History is ordered by its millisecond stamps: two saves within one millisecond must
    // still sort in the order they were made, so a stamp is always past the newest one.
    let stamp = now_ms().max(listed.last().map_or(0, |h| h.saved_at_ms + 2));
    // The version being replaced is kept too (the first save of a bundled map has no history).
    if !listed.iter().any(|h| h.version == current_version)
        && map_dir.join(FOOTPRINTS_FILE).exists()
    {
        write_atomic(
            &history_path(map_dir, &current_version, stamp - 1),
            &old_bytes,
        )?;
    }
    write_atomic(&map_dir.join(FOOTPRINTS_FILE), text.as_bytes())?;
    write_atomic(&history_path(map_dir, &version, stamp), text.as_bytes())?;
    prune(
        map_dir,
        &version,
        limits.history_keep,
        limits.history_max_age,
    )?;
    Ok(SaveOutcome::Saved {
        version,
        unchanged: false,
    })
}

/// Remove saved versions beyond the newest `keep`, and those older than `max_age`, never
/// the newest record of the `current` version. The number removed.
pub fn prune(map_dir: &Path, current: &str, keep: usize, max_age: Duration) -> Result<usize> {
    let entries = list(map_dir)?;
    let now = now_ms();
    let max_age_ms = max_age.as_millis();
    let newest_current = entries.iter().rposition(|h| h.version == current);
    let n = entries.len();
    let mut removed = 0;
    for (i, h) in entries.iter().enumerate() {
        let beyond_count = n - i > keep;
        let too_old = now.saturating_sub(h.saved_at_ms) > max_age_ms;
        if Some(i) == newest_current || !(beyond_count || too_old) {
            continue;
        }
        std::fs::remove_file(&h.path).map_err(|e| Error::io(&h.path, e))?;
        removed += 1;
    }
    Ok(removed)
}

/// Remove what interrupted writes left in the map directory and its history.
pub fn remove_temp_files(map_dir: &Path) -> Result<Vec<PathBuf>> {
    let mut removed = remove_stale_temp_files(map_dir)?;
    removed.extend(remove_stale_temp_files(&map_dir.join(HISTORY_DIR))?);
    Ok(removed)
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HistoryEntry {
    pub version: String,
    /// Milliseconds since the Unix epoch.
    pub saved_at_ms: u128,
    #[serde(skip)]
    pub path: PathBuf,
}

/// Saved versions, oldest first.
pub fn list(map_dir: &Path) -> Result<Vec<HistoryEntry>> {
    let dir = map_dir.join(HISTORY_DIR);
    let entries = match std::fs::read_dir(&dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(vec![]),
        Err(e) => return Err(Error::io(&dir, e)),
    };
    let mut out: Vec<HistoryEntry> = entries
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let stem = name.strip_suffix(".geojson")?;
            let (ms, version) = stem.split_once('-')?;
            Some(HistoryEntry {
                version: version.to_string(),
                saved_at_ms: ms.parse().ok()?,
                path: e.path(),
            })
        })
        .collect();
    out.sort_by_key(|h| (h.saved_at_ms, h.version.clone()));
    Ok(out)
}

/// The footprints of a saved version.
pub fn load_version(
    map_dir: &Path,
    version: &str,
    limits: &Limits,
) -> Result<Option<FootprintMap>> {
    match list(map_dir)?
        .into_iter()
        .rev()
        .find(|h| h.version == version)
    {
        Some(h) => Ok(Some(geojson::load_footprints_with(&h.path, limits)?)),
        None => Ok(None),
    }
}

fn history_path(map_dir: &Path, version: &str, ms: u128) -> PathBuf {
    map_dir
        .join(HISTORY_DIR)
        .join(format!("{ms:013}-{version}.geojson"))
}

fn now_ms() -> u128 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_millis())
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::{Footprint, Polygon};

    #[test]
    fn saves_within_one_millisecond_keep_their_order() {
        let dir = tempfile::tempdir().unwrap();
        let l = Limits::default();
        let mut map = FootprintMap::new(vec![Footprint::new(
            "a",
            "snack",
            Polygon::rectangle([0.0, 0.0], [1.0, 1.0]),
        )]);
        let mut versions = vec![];
        for i in 0..20 {
            map.footprints[0].label = format!("label-{i}");
            let SaveOutcome::Saved { version, .. } =
                save(dir.path(), &map, &BasedOn::Any, &l).unwrap()
            else {
                panic!()
            };
            versions.push(version);
        }
        let listed: Vec<String> = list(dir.path())
            .unwrap()
            .into_iter()
            .map(|h| h.version)
            .collect();
        assert_eq!(listed, versions);
    }

    #[test]
    fn save_detects_conflicts_and_keeps_history() {
        let dir = tempfile::tempdir().unwrap();
        let (_, v0) = current(dir.path()).unwrap();
        let mut map = FootprintMap::new(vec![Footprint::new(
            "a",
            "snack",
            Polygon::rectangle([0.0, 0.0], [1.0, 1.0]),
        )]);
        let l = Limits::default();
        let SaveOutcome::Saved { version: v1, .. } =
            save(dir.path(), &map, &BasedOn::version(&v0), &l).unwrap()
        else {
            panic!("first save")
        };
        map.footprints[0].label = "gum".into();
        // A save based on the old version is refused and changes nothing.
        assert!(
            matches!(save(dir.path(), &map, &BasedOn::version(&v0), &l).unwrap(), SaveOutcome::Conflict { current } if current == v1)
        );
        let SaveOutcome::Saved { version: v2, .. } =
            save(dir.path(), &map, &BasedOn::version(&v1), &l).unwrap()
        else {
            panic!("second save")
        };
        assert_ne!(v1, v2);
        let versions: Vec<String> = list(dir.path())
            .unwrap()
            .into_iter()
            .map(|h| h.version)
            .collect();
        assert_eq!(versions, vec![v1.clone(), v2.clone()]);
        assert_eq!(
            load_version(dir.path(), &v1, &l)
                .unwrap()
                .unwrap()
                .footprints[0]
                .label,
            "snack"
        );
        assert_eq!(current(dir.path()).unwrap().1, v2);
    }

    #[test]
    fn no_op_saves_add_nothing_and_history_is_pruned() {
        let dir = tempfile::tempdir().unwrap();
        let l = Limits {
            history_keep: 3,
            ..Limits::default()
        };
        let mut map = FootprintMap::new(vec![Footprint::new(
            "a",
            "snack",
            Polygon::rectangle([0.0, 0.0], [1.0, 1.0]),
        )]);
        let mut versions = vec![];
        for i in 0..6 {
            map.footprints[0].label = format!("label-{i}");
            let SaveOutcome::Saved { version, unchanged } =
                save(dir.path(), &map, &BasedOn::Any, &l).unwrap()
            else {
                panic!()
            };
            assert!(!unchanged);
            versions.push(version);
            // Distinct timestamps.
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
        let kept: Vec<String> = list(dir.path())
            .unwrap()
            .into_iter()
            .map(|h| h.version)
            .collect();
        assert_eq!(kept, versions[3..].to_vec());
        // Saving the same content again is a no-op.
        let again = save(dir.path(), &map, &BasedOn::Any, &l).unwrap();
        assert_eq!(
            again,
            SaveOutcome::Saved {
                version: versions[5].clone(),
                unchanged: true
            }
        );
        assert_eq!(list(dir.path()).unwrap().len(), 3);
        // Age: everything but the current version goes.
        let removed = prune(dir.path(), &versions[5], 10, Duration::from_millis(1)).unwrap();
        assert_eq!(removed, 2);
        let kept: Vec<String> = list(dir.path())
            .unwrap()
            .into_iter()
            .map(|h| h.version)
            .collect();
        assert_eq!(kept, vec![versions[5].clone()]);
    }
}
