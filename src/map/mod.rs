//! Maps: the labeled footprint map, the occupancy grid, and the on-disk map directory
//! `maps/<name>/` (`map.yaml` + image, `footprints.geojson`, optional `rig.json`).

pub mod check;
pub mod dir;
pub mod footprints;
pub mod geojson;
pub mod occupancy;
pub mod ring;
pub mod ros;
pub mod versions;

pub use footprints::{Footprint, FootprintIndex, FootprintMap, LabelId, LabelTable, Polygon};
pub use occupancy::OccupancyGrid;

pub use dir::{FOOTPRINTS_FILE, MAP_YAML, MapDir, RIG_FILE};
