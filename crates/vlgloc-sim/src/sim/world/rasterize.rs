//! The occupancy grid of a true world, as a SLAM map made with the robot's LiDAR would
//! hold it (`map::raster` with 4 × 4 samples per cell).

use super::model::TrueWorld;
use vlgloc_core::geometry::Aabb;
use vlgloc_core::map::OccupancyGrid;
use vlgloc_core::map::occupancy::UNKNOWN;
use vlgloc_core::map::raster::{self, Coverage, GridCover, mark_free};

/// The occupancy grid of the true geometry at `resolution_m`, as a SLAM map would give it:
/// a cell is occupied when any of 4 × 4 sample points in it, or a vertex of a solid, lies in
/// a solid; free when its centre is on the floor and it is not occupied; unknown elsewhere.
/// The grid covers the floor and walls plus a 0.5 m margin.
pub fn rasterize(world: &TrueWorld, resolution_m: f64) -> OccupancyGrid {
    rasterize_rings(world, &world.lidar_solids(), resolution_m)
}

/// The grid of the full geometry (legged furniture whole), for planning the robot's path.
pub fn rasterize_full(world: &TrueWorld, resolution_m: f64) -> OccupancyGrid {
    let rings: Vec<Vec<[f64; 2]>> = world.solids().into_iter().map(|s| s.ring).collect();
    rasterize_rings(world, &rings, resolution_m)
}

fn rasterize_rings(
    world: &TrueWorld,
    solids: &[Vec<[f64; 2]>],
    resolution_m: f64,
) -> OccupancyGrid {
    let mut bb = world.floor;
    for s in solids {
        bb = bb.union(&Aabb::of_points(s));
    }
    let mut grid = GridCover::around(&bb, 0.5, resolution_m, 0.0).filled(UNKNOWN);
    mark_free(&mut grid, |c| world.floor.contains(c));
    for s in solids {
        raster::fill(&mut grid, s, Coverage::Samples { per_axis: 4 });
    }
    grid
}
