//! The bundled demo map: a generated convenience store of about 70 m², laid out like the
//! retail environment of the paper (gondola shelves, drink refrigerators, register,
//! microwave oven, staff-only door, entrance).
//!
//! Everything is built by code from [`DemoStoreParams`] and is deterministic: the same
//! parameters give the same grid cells, footprints and frames (the seed only drives the
//! LiDAR noise of the sample frames).
//!
//! # Layout
//!
//! The store of [`crate::sim::world::store`] (drawing and table there), the layout the
//! retail worlds of the evaluation share: the interior [0, 10] × [0, 7] with walls of
//! `wall_thickness_m` outside it, the entrance door in the front wall. Each fixture is one
//! footprint with its layout id (`rice-ball-case`, `register`, …), each gondola two, one per
//! labeled face (`gondola-1-south`, `gondola-1-north`, …), split at the layout's `split_y`.
//! Unlike the retail worlds the demo store has no clutter.
//!
//! The occupancy grid covers the walls plus `margin_m` around them: walls and furniture are
//! occupied, the rest of the interior free, everything outside the walls unknown. A cell is
//! occupied when it overlaps a wall or footprint, so at any resolution no free cell centre
//! lies inside a footprint. Footprints are the exact object rectangles.

use crate::sim::sensors::lidar::LidarConfig;
use crate::sim::sensors::on_map::{simulate_detections, simulate_scan};
use crate::sim::world::store;
use rand::SeedableRng;
use std::f64::consts::{FRAC_PI_2, PI};
use std::path::Path;
use vlgloc_core::error::{Error, Result};
use vlgloc_core::files::write_atomic;
use vlgloc_core::geometry::{Aabb, Pose2};
use vlgloc_core::map::occupancy::UNKNOWN;
use vlgloc_core::map::raster::{self, Coverage, GridCover, mark_free};
use vlgloc_core::map::{
    FOOTPRINTS_FILE, Footprint, FootprintMap, OccupancyGrid, Polygon, RIG_FILE, geojson, ros,
};
use vlgloc_core::observation::{Detections, SampleFrame, Scan};
use vlgloc_core::rig::Rig;
use vlgloc_core::visibility::RigRays;
use vlgloc_core::visibility::exact::ExactVisibility;
use vlgloc_core::visibility::scene::Scene;

pub use crate::sim::world::store::{ENTRANCE_X_M, INTERIOR_DEPTH_M, INTERIOR_WIDTH_M};
/// Stem of the map image (`map.pgm`).
pub const MAP_STEM: &str = "map";
/// The sample frame whose detections carry a deliberate recognition error (see [`generate`]).
pub const MISRECOGNIZED_FRAME: &str = "frame-01";

#[derive(Clone, Debug, PartialEq)]
pub struct DemoStoreParams {
    /// Occupancy grid cell size, metres.
    pub resolution_m: f64,
    /// Seed of the LiDAR noise in the sample frames (each frame derives its own stream).
    pub seed: u64,
    /// Thickness of the outer walls, built outside the interior rectangle.
    pub wall_thickness_m: f64,
    /// Unknown border around the walls in the grid.
    pub margin_m: f64,
    /// The scanner of the sample frames.
    pub lidar: LidarConfig,
}

impl Default for DemoStoreParams {
    fn default() -> Self {
        DemoStoreParams {
            resolution_m: 0.05,
            seed: 42,
            wall_thickness_m: store::WALL_THICKNESS_M,
            margin_m: 0.5,
            lidar: LidarConfig::default(),
        }
    }
}

impl DemoStoreParams {
    pub fn validate(&self) -> Result<()> {
        let bad = |what: String| Err(Error::invalid(format!("demo store: {what}")));
        if !(self.resolution_m.is_finite() && (0.01..=0.5).contains(&self.resolution_m)) {
            return bad(format!(
                "resolution_m must be in [0.01, 0.5] m, got {}",
                self.resolution_m
            ));
        }
        if !(self.wall_thickness_m.is_finite() && (0.05..=0.5).contains(&self.wall_thickness_m)) {
            return bad(format!(
                "wall_thickness_m must be in [0.05, 0.5] m, got {}",
                self.wall_thickness_m
            ));
        }
        if !(self.margin_m.is_finite() && (0.0..=5.0).contains(&self.margin_m)) {
            return bad(format!(
                "margin_m must be in [0, 5] m, got {}",
                self.margin_m
            ));
        }
        let l = &self.lidar;
        if l.beams == 0 || l.beams > 100_000 {
            return bad(format!("lidar.beams must be 1..=100000, got {}", l.beams));
        }
        if !(l.fov_rad.is_finite() && l.fov_rad > 0.0 && l.fov_rad <= std::f64::consts::TAU) {
            return bad(format!(
                "lidar.fov_rad must be in (0, 2π], got {}",
                l.fov_rad
            ));
        }
        if !(l.range_min_m.is_finite()
            && l.range_min_m >= 0.0
            && l.range_max_m.is_finite()
            && l.range_max_m > l.range_min_m)
        {
            return bad(format!(
                "lidar ranges must satisfy 0 ≤ range_min < range_max, got [{}, {}]",
                l.range_min_m, l.range_max_m
            ));
        }
        if !(l.noise_sigma_m.is_finite() && l.noise_sigma_m >= 0.0) {
            return bad(format!(
                "lidar.noise_sigma_m must be ≥ 0, got {}",
                l.noise_sigma_m
            ));
        }
        if !(0.0..=1.0).contains(&l.dropout_prob) {
            return bad(format!(
                "lidar.dropout_prob must be in [0, 1], got {}",
                l.dropout_prob
            ));
        }
        Ok(())
    }
}

/// One sample observation: the true pose and what the sensors reported there.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub id: String,
    /// Ground truth.
    pub pose: Pose2,
    pub detections: Detections,
    pub scan: Scan,
}

#[derive(Clone, Debug, PartialEq)]
pub struct DemoStore {
    pub occupancy: OccupancyGrid,
    pub footprints: FootprintMap,
    pub rig: Rig,
    pub frames: Vec<Frame>,
}

impl DemoStore {
    pub fn frame(&self, id: &str) -> Option<&Frame> {
        self.frames.iter().find(|f| f.id == id)
    }

    /// Free interior area, m² (free cells × cell area).
    pub fn free_area_m2(&self) -> f64 {
        let g = &self.occupancy;
        g.count(OccupancyGrid::is_free_value) as f64 * g.resolution_m * g.resolution_m
    }
}

/// A sample frame: id, true pose, and an optional recognition error.
struct FrameSpec {
    id: &'static str,
    pose: Pose2,
    /// `(camera, seen, reported)`: camera `camera` reports `reported` instead of `seen`
    /// (or in addition to what it saw, if `seen` is not among its labels).
    misrecognition: Option<(usize, &'static str, &'static str)>,
}

const FRAMES: [FrameSpec; 6] = [
    // In front of gondola 1 by the entrance, facing north. Deliberate recognition error:
    // the front camera sees the `gum` face but the recognizer reports `snack` (confusing
    // two kinds of packaged confectionery) — and `snack` is a real label of two other faces.
    FrameSpec {
        id: "frame-01",
        pose: Pose2::new(5.0, 0.8, FRAC_PI_2),
        misrecognition: Some((0, "gum", "snack")),
    },
    // Aisle 1 (chocolate | snack), heading east towards the drinks.
    FrameSpec {
        id: "frame-02",
        pose: Pose2::new(5.5, 2.75, 0.0),
        misrecognition: None,
    },
    // Aisle 2 (cup noodle | snack), heading west towards the register side.
    FrameSpec {
        id: "frame-03",
        pose: Pose2::new(4.0, 4.45, PI),
        misrecognition: None,
    },
    // Side aisle, facing the register counter.
    FrameSpec {
        id: "frame-04",
        pose: Pose2::new(2.1, 2.2, PI),
        misrecognition: None,
    },
    // In front of the drink refrigerators, facing north-east.
    FrameSpec {
        id: "frame-05",
        pose: Pose2::new(8.65, 3.0, 0.5),
        misrecognition: None,
    },
    // Back aisle (bread | rice ball), facing north-west.
    FrameSpec {
        id: "frame-06",
        pose: Pose2::new(6.0, 6.1, 2.5),
        misrecognition: None,
    },
];

/// The labeled footprint map of the store: each gondola face, then each fixture, then the
/// entrance.
fn footprint_map(params: &DemoStoreParams) -> FootprintMap {
    let faces = store::GONDOLAS.iter().flat_map(|g| {
        [
            Footprint::new(
                format!("{}-south", g.id),
                g.south,
                Polygon::rectangle(g.min, [g.max[0], g.split_y]),
            ),
            Footprint::new(
                format!("{}-north", g.id),
                g.north,
                Polygon::rectangle([g.min[0], g.split_y], g.max),
            ),
        ]
    });
    let fixtures = store::FIXTURES
        .iter()
        .copied()
        .chain([store::entrance(params.wall_thickness_m)])
        .map(|f| Footprint::new(f.id, f.label, Polygon::rectangle(f.min, f.max)));
    let mut map = FootprintMap::new(faces.chain(fixtures).collect());
    map.extra.insert("name".into(), "demo-store".into());
    map
}

fn rasterize(params: &DemoStoreParams, footprints: &FootprintMap) -> OccupancyGrid {
    let interior = Aabb {
        min: [0.0, 0.0],
        max: [INTERIOR_WIDTH_M, INTERIOR_DEPTH_M],
    };
    let border = params.wall_thickness_m + params.margin_m;
    // A hair below the exact quotient, so a rounding error never adds a row of cells.
    let mut grid = GridCover::around(&interior, border, params.resolution_m, 1e-6).filled(UNKNOWN);
    mark_free(&mut grid, |c| {
        c[0] > 0.0 && c[0] < INTERIOR_WIDTH_M && c[1] > 0.0 && c[1] < INTERIOR_DEPTH_M
    });
    // Overlap with a tolerance, so rectangles that merely touch a cell edge do not claim it.
    let coverage = Coverage::BoxOverlap { tolerance_m: 1e-9 };
    for (min, max) in store::walls(params.wall_thickness_m) {
        raster::fill(&mut grid, &Polygon::rectangle(min, max).exterior, coverage);
    }
    for f in &footprints.footprints {
        let bb = f.aabb();
        raster::fill(
            &mut grid,
            &Polygon::rectangle(bb.min, bb.max).exterior,
            coverage,
        );
    }
    grid
}

/// Build the store. Panics if `params` fail [`DemoStoreParams::validate`] (use
/// [`regenerate`] for an error instead).
///
/// The sample frames `frame-01` … `frame-06` stand at hand-picked free poses (aisles, the
/// register, the drinks). Their detections come from a perfect recognizer (the exact
/// footprint visibility at the true pose) except in [`MISRECOGNIZED_FRAME`] (`frame-01`),
/// whose front camera reports `snack` for the `gum` face it sees. Their scans are simulated
/// on the occupancy grid with `params.lidar`, noise seeded by `params.seed` and the frame.
pub fn generate(params: &DemoStoreParams) -> DemoStore {
    if let Err(e) = params.validate() {
        panic!("{e}");
    }
    let footprints = footprint_map(params);
    let occupancy = rasterize(params, &footprints);
    let rig = Rig::default();

    let scene = Scene::from_footprints(&footprints).expect("the demo store has few footprints");
    let vis = ExactVisibility::new(&scene);
    let rays = RigRays::from(&rig);
    let labels = footprints.label_table();

    let frames = FRAMES
        .iter()
        .enumerate()
        .map(|(i, spec)| {
            let mut detections = simulate_detections(&vis, &rays, &labels, spec.pose);
            if let Some((camera, seen, reported)) = spec.misrecognition {
                let cam = &mut detections.cameras[camera];
                cam.retain(|l| l != seen);
                cam.push(reported.to_string());
                cam.sort();
                cam.dedup();
            }
            let mut rng =
                rand_chacha::ChaCha8Rng::seed_from_u64(params.seed.wrapping_add(i as u64));
            let scan = simulate_scan(&occupancy, spec.pose, &params.lidar, &mut rng);
            Frame {
                id: spec.id.to_string(),
                pose: spec.pose,
                detections,
                scan,
            }
        })
        .collect();

    DemoStore {
        occupancy,
        footprints,
        rig,
        frames,
    }
}

/// JPEG quality of the frames' rendered camera images.
pub const FRAME_JPEG_QUALITY: u8 = 80;

/// Write the store as a map directory: `map.yaml` + `map.pgm`, `footprints.geojson`,
/// `rig.json`, and `frames/<id>/{detections,scan,pose}.json` (pretty JSON; the pose as
/// `{"x", "y", "theta"}`) with each camera's rendered image `frames/<id>/<camera>.jpg`
/// (640×480, [`crate::sim::render`]). Every file is written atomically; existing files are
/// replaced, other files in `dir` are left alone.
pub fn write(store: &DemoStore, dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    ros::save_ros_map(&store.occupancy, dir, MAP_STEM)?;
    geojson::save_footprints(&store.footprints, &dir.join(FOOTPRINTS_FILE))?;
    let mut rig = store.rig.to_json_pretty();
    rig.push('\n');
    write_atomic(&dir.join(RIG_FILE), rig.as_bytes())?;
    let world = crate::sim::render::World::new(&store.footprints, Some(&store.occupancy))?;
    let render_cfg = crate::sim::render::RenderConfig::default();
    for frame in &store.frames {
        let sample = SampleFrame {
            id: frame.id.clone(),
            dir: SampleFrame::dir_of(dir, &frame.id),
            detections: Some(frame.detections.clone()),
            scan: Some(frame.scan.clone()),
            ground_truth: Some(frame.pose),
        };
        sample.write()?;
        let images = world.render_rig(frame.pose, &store.rig, &render_cfg)?;
        for (img, cam) in images.iter().zip(&store.rig.cameras) {
            let jpeg = vlgloc_core::files::image::encode_jpeg(img, FRAME_JPEG_QUALITY)?;
            write_atomic(&sample.image_path(&cam.name), &jpeg)?;
        }
    }
    Ok(())
}

/// Generate the store with `params` and write it to `dir` (the `vlgloc demo-store` command).
pub fn regenerate(dir: &Path, params: &DemoStoreParams) -> Result<()> {
    params.validate()?;
    write(&generate(params), dir)
}
