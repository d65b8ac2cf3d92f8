//! A large synthetic supermarket (default 100 m × 100 m) for scaling benchmarks: rows of
//! two-faced gondolas with cycling product labels inside an outer wall, as exact footprints
//! on a grid of its own. It stays as it is for the benches (`benches/engine.rs`,
//! `benches/advisor.rs`, whose numbers docs/benchmarks.md records); the evaluation's
//! supermarket, a true world with annotations, sensors and drives, is
//! [`crate::sim::world::supermarket`] (`Env::Supermarket`).

use std::path::PathBuf;
use vlgloc_core::map::occupancy::FREE;
use vlgloc_core::map::raster::{self, Coverage};
use vlgloc_core::map::{Footprint, FootprintMap, MapDir, OccupancyGrid, Polygon};
use vlgloc_core::rig::Rig;

#[derive(Clone, Debug)]
pub struct SupermarketParams {
    pub size_m: f64,
    pub resolution_m: f64,
    pub gondola_length_m: f64,
    pub gondola_depth_m: f64,
    pub aisle_m: f64,
    pub labels: usize,
}

impl Default for SupermarketParams {
    fn default() -> Self {
        SupermarketParams {
            size_m: 100.0,
            resolution_m: 0.05,
            gondola_length_m: 6.0,
            gondola_depth_m: 1.0,
            aisle_m: 2.0,
            labels: 60,
        }
    }
}

pub fn generate(p: &SupermarketParams) -> MapDir {
    let n = (p.size_m / p.resolution_m).round() as usize;
    let mut grid = OccupancyGrid::new_filled(n, n, p.resolution_m, [0.0, 0.0, 0.0], FREE);
    let mut fill = |min: [f64; 2], max: [f64; 2]| {
        raster::fill(
            &mut grid,
            &Polygon::rectangle(min, max).exterior,
            Coverage::BoxSpan,
        )
    };
    let wall = 0.2;
    fill([0.0, 0.0], [p.size_m, wall]);
    fill([0.0, p.size_m - wall], [p.size_m, p.size_m]);
    fill([0.0, 0.0], [wall, p.size_m]);
    fill([p.size_m - wall, 0.0], [p.size_m, p.size_m]);
    let mut footprints = vec![];
    let margin = 3.0;
    let (mut y, mut row) = (margin, 0);
    while y + p.gondola_depth_m < p.size_m - margin {
        let mut x = margin;
        let mut col = 0;
        while x + p.gondola_length_m < p.size_m - margin {
            let mid = y + p.gondola_depth_m / 2.0;
            fill([x, y], [x + p.gondola_length_m, y + p.gondola_depth_m]);
            for (face, (y0, y1)) in [("south", (y, mid)), ("north", (mid, y + p.gondola_depth_m))] {
                let k = footprints.len();
                footprints.push(Footprint::new(
                    format!("gondola-{row}-{col}-{face}"),
                    format!("product-{}", k % p.labels),
                    Polygon::rectangle([x, y0], [x + p.gondola_length_m, y1]),
                ));
            }
            x += p.gondola_length_m + p.aisle_m;
            col += 1;
        }
        y += p.gondola_depth_m + p.aisle_m;
        row += 1;
    }
    MapDir {
        dir: PathBuf::from("supermarket"),
        occupancy: Some(grid),
        footprints: FootprintMap::new(footprints),
        rig: Rig::default(),
        rig_from_file: false,
    }
}
