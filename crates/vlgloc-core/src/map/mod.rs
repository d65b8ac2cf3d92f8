//! Maps: the labeled footprint map, the occupancy grid, and the on-disk map directory
//! `maps/<name>/` (`map.yaml` + image, `footprints.geojson`, optional `rig.json`, optional
//! floor-plan backdrop).
//!
//! - [`grid`]: queries on the occupancy grid (distance transform, rays, lines);
//! - [`raster`]: solids rasterised into an occupancy grid (every generated map);
//! - [`backdrop`]: a floor-plan image under the footprints and its alignment;
//! - [`plan`]: a store plan (CSV, one row per fixture) imported as footprints.

pub mod backdrop;
pub mod check;
pub mod dir;
pub mod footprints;
pub mod geojson;
pub mod grid;
pub mod occupancy;
pub mod plan;
pub mod raster;
pub mod ring;
pub mod ros;
pub mod versions;

pub use footprints::{Footprint, FootprintIndex, FootprintMap, LabelId, LabelTable, Polygon};
pub use occupancy::OccupancyGrid;

pub use dir::{FOOTPRINTS_FILE, MAP_YAML, MapDir, RIG_FILE};
