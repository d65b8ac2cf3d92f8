//! Queries on the occupancy grid shared by the scan likelihood, CBGL, the simulator and the
//! log importer: the distance transform, rays marched through the grid, and Bresenham
//! lines.

pub mod distance;
pub mod line;
pub mod ray_march;

pub use distance::{INF_CELLS2, squared_distance_transform};
pub use line::bresenham;
pub use ray_march::{DistanceField, cast_grid_ray};
