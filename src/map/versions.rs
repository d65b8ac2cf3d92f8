//! Versioned storage of a map's footprints: every save is validated, recorded in
//! `<map>/.history/`, and written atomically; a save names the version it was based on, and a
//! stale one is refused, so no edit is ever silently overwritten.
//!
//! A version is the first 16 hex digits of the SHA-256 of the `footprints.geojson` bytes, so
//! it is also a content check: the same content always has the same version.

use super::{FOOTPRINTS_FILE, FootprintMap, geojson};
use crate::files::write_atomic;
use crate::{Error, Result};
use serde::Serialize;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

pub const HISTORY_DIR: &str = ".history";

/// The version of a footprints file's content.
pub fn version_of(bytes: &[u8]) -> String {
    let digest = Sha256::digest(bytes);
    digest[..8].iter().map(|b| format!("{b:02x}")).collect()
}

/// The bytes and version currently on disk (an absent file is the empty collection).
pub fn current(map_dir: &Path) -> Result<(Vec<u8>, String)> {
    let path = map_dir.join(FOOTPRINTS_FILE);
    let bytes = match std::fs::read(&path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            serialise(&FootprintMap::default()).into_bytes()
        }
        Err(e) => return Err(Error::io(path, e)),
    };
    let v = version_of(&bytes);
    Ok((bytes, v))
}

fn serialise(map: &FootprintMap) -> String {
    let mut text = serde_json::to_string_pretty(&geojson::footprints_to_geojson(map))
        .expect("GeoJSON serialises");
    text.push('\n');
    text
}

#[derive(Debug)]
pub enum SaveOutcome {
    Saved {
        version: String,
    },
    /// The save was based on `expected` but the file is at `current`.
    Conflict {
        current: String,
    },
}

/// Save `map` if the file is still at version `based_on`. The caller serialises concurrent
/// saves of one map (the check and the write are not atomic across processes).
pub fn save(map_dir: &Path, map: &FootprintMap, based_on: &str) -> Result<SaveOutcome> {
    let (old_bytes, current_version) = current(map_dir)?;
    if current_version != based_on {
        return Ok(SaveOutcome::Conflict {
            current: current_version,
        });
    }
    let text = serialise(map);
    // Refuse anything the loader would refuse, before touching the disk.
    geojson::parse_footprints(&text, FOOTPRINTS_FILE)?;
    let version = version_of(text.as_bytes());
    let history = map_dir.join(HISTORY_DIR);
    std::fs::create_dir_all(&history).map_err(|e| Error::io(&history, e))?;
    // The version being replaced is kept too (the first save of a bundled map has no history).
    if !list(map_dir)?.iter().any(|h| h.version == current_version)
        && map_dir.join(FOOTPRINTS_FILE).exists()
    {
        write_atomic(
            &history_path(map_dir, &current_version, now_ms().saturating_sub(1)),
            &old_bytes,
        )?;
    }
    write_atomic(&history_path(map_dir, &version, now_ms()), text.as_bytes())?;
    write_atomic(&map_dir.join(FOOTPRINTS_FILE), text.as_bytes())?;
    Ok(SaveOutcome::Saved { version })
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
pub fn load_version(map_dir: &Path, version: &str) -> Result<Option<FootprintMap>> {
    match list(map_dir)?
        .into_iter()
        .rev()
        .find(|h| h.version == version)
    {
        Some(h) => Ok(Some(geojson::load_footprints(&h.path)?)),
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
    fn save_detects_conflicts_and_keeps_history() {
        let dir = tempfile::tempdir().unwrap();
        let (_, v0) = current(dir.path()).unwrap();
        let mut map = FootprintMap::new(vec![Footprint::new(
            "a",
            "snack",
            Polygon::rectangle([0.0, 0.0], [1.0, 1.0]),
        )]);
        let SaveOutcome::Saved { version: v1 } = save(dir.path(), &map, &v0).unwrap() else {
            panic!("first save")
        };
        map.footprints[0].label = "gum".into();
        // A save based on the old version is refused and changes nothing.
        assert!(
            matches!(save(dir.path(), &map, &v0).unwrap(), SaveOutcome::Conflict { current } if current == v1)
        );
        let SaveOutcome::Saved { version: v2 } = save(dir.path(), &map, &v1).unwrap() else {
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
            load_version(dir.path(), &v1).unwrap().unwrap().footprints[0].label,
            "snack"
        );
        assert_eq!(current(dir.path()).unwrap().1, v2);
    }
}
