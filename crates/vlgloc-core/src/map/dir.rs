//! A map directory `maps/<name>/` loaded into memory, and the names of its files.

use super::{FootprintMap, OccupancyGrid, geojson, ros, versions};
use crate::error::{Error, Result};
use crate::limits::Limits;
use crate::rig::Rig;
use std::path::{Path, PathBuf};

pub const MAP_YAML: &str = "map.yaml";
pub const FOOTPRINTS_FILE: &str = "footprints.geojson";
pub const RIG_FILE: &str = "rig.json";

/// A map directory loaded into memory.
#[derive(Clone, Debug)]
pub struct MapDir {
    pub dir: PathBuf,
    /// The occupancy grid, when the directory has a `map.yaml`.
    pub occupancy: Option<OccupancyGrid>,
    pub footprints: FootprintMap,
    /// `rig.json` when present, else the paper's default rig.
    pub rig: Rig,
    /// Whether `rig` came from a `rig.json` file.
    pub rig_from_file: bool,
}

impl MapDir {
    /// Load `dir`. A missing `footprints.geojson` is an empty footprint map (valid for scan-only
    /// localization); a missing `map.yaml` means no occupancy grid; having neither is an error.
    pub fn load(dir: &Path) -> Result<MapDir> {
        Ok(MapDir::load_versioned(dir, &Limits::default())?.0)
    }

    /// [`MapDir::load`] within `limits`, with the version of the footprints: the version
    /// is the hash of exactly the bytes that were parsed (one read), so a save landing
    /// meanwhile can never pair one version's content with another's version.
    pub fn load_versioned(dir: &Path, limits: &Limits) -> Result<(MapDir, String)> {
        if !dir.is_dir() {
            return Err(Error::invalid(format!(
                "{}: not a map directory",
                dir.display()
            )));
        }
        let yaml = dir.join(MAP_YAML);
        let occupancy = if yaml.exists() {
            Some(ros::load_ros_map_within(&yaml, limits)?.0)
        } else {
            None
        };
        // One read: an absent file reads as the empty collection, whose version it gets.
        let fp_path = dir.join(FOOTPRINTS_FILE);
        let (bytes, version) = versions::current_within(dir, limits)?;
        let location = fp_path.display().to_string();
        let text = String::from_utf8(bytes).map_err(|e| {
            Error::format(
                &location,
                format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
            )
        })?;
        let footprints: FootprintMap = geojson::parse_footprints_with(&text, &location, limits)?;
        if occupancy.is_none() && footprints.is_empty() {
            return Err(Error::invalid(format!(
                "{}: empty map: neither {MAP_YAML} nor any footprint in {FOOTPRINTS_FILE}",
                dir.display()
            )));
        }
        let rig_path = dir.join(RIG_FILE);
        let (rig, rig_from_file) = if rig_path.exists() {
            (Rig::load_within(&rig_path, limits)?, true)
        } else {
            (Rig::default(), false)
        };
        let map = MapDir {
            dir: dir.to_path_buf(),
            occupancy,
            footprints,
            rig,
            rig_from_file,
        };
        Ok((map, version))
    }

    pub fn name(&self) -> String {
        self.dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| self.dir.display().to_string())
    }
}
