//! A map directory `maps/<name>/` loaded into memory, and the names of its files.

use super::{FootprintMap, OccupancyGrid, geojson, ros};
use crate::error::{Error, Result};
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
        if !dir.is_dir() {
            return Err(Error::invalid(format!(
                "{}: not a map directory",
                dir.display()
            )));
        }
        let yaml = dir.join(MAP_YAML);
        let occupancy = if yaml.exists() {
            Some(ros::load_ros_map(&yaml)?.0)
        } else {
            None
        };
        let fp_path = dir.join(FOOTPRINTS_FILE);
        let footprints = if fp_path.exists() {
            geojson::load_footprints(&fp_path)?
        } else {
            FootprintMap::default()
        };
        if occupancy.is_none() && footprints.is_empty() {
            return Err(Error::invalid(format!(
                "{}: empty map: neither {MAP_YAML} nor any footprint in {FOOTPRINTS_FILE}",
                dir.display()
            )));
        }
        let rig_path = dir.join(RIG_FILE);
        let (rig, rig_from_file) = if rig_path.exists() {
            (Rig::load(&rig_path)?, true)
        } else {
            (Rig::default(), false)
        };
        Ok(MapDir {
            dir: dir.to_path_buf(),
            occupancy,
            footprints,
            rig,
            rig_from_file,
        })
    }

    pub fn name(&self) -> String {
        self.dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| self.dir.display().to_string())
    }
}
