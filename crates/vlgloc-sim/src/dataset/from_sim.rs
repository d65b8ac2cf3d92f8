//! `vlgloc sim`: a world, its map as the localizer gets it, and a dataset of frames along a
//! trajectory (see [`crate::dataset::format`] for the files).
//!
//! Randomness: one seed drives everything except the world layout (fixed per environment,
//! [`Env::default_layout_seed`]). The annotation noise, the trajectory and each frame's
//! sensors draw from their own ChaCha8 streams, so changing the number of frames never
//! changes the earlier frames, and frames are simulated in parallel deterministically. The
//! extents of the detections have a stream of their own, so their noise never changes
//! which labels are reported.

use crate::dataset::format::{
    self, DatasetInfo, FORMAT, FrameRecord, LidarSettings, MAP_DIR, Source, TRUTH_DIR,
};
use crate::sim::sensors::lidar::LidarConfig;
use crate::sim::sensors::recognizer::PerceptionModel;
use crate::sim::sensors::true_geometry::{RecognitionModel, TrueSensors, labels_of, place_people};
use crate::sim::trajectory::{self, TrajectoryFrame, TrajectoryParams};
use crate::sim::world::{self, AnnotationNoise, Env, TrueWorld};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;
use vlgloc_core::files::write_atomic;
use vlgloc_core::geometry::Pose2;
use vlgloc_core::map::{FOOTPRINTS_FILE, FootprintMap, OccupancyGrid, RIG_FILE, geojson, ros};
use vlgloc_core::rig::Rig;
use vlgloc_core::{Error, Result};

/// Optional camera image rendering (see `sim::render`, written separately): given the true
/// world and a pose, write one image per camera under `dataset_dir` and return their paths
/// relative to it, in rig order.
pub trait FrameRenderer: Sync {
    fn render(
        &self,
        world: &TrueWorld,
        rig: &Rig,
        pose: Pose2,
        frame_id: &str,
        dataset_dir: &Path,
    ) -> Result<Vec<String>>;
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimParams {
    pub env: Env,
    pub seed: u64,
    pub frames: usize,
    /// `None`: the environment's fixed layout.
    pub layout_seed: Option<u64>,
    /// Occupancy grid cell size, metres.
    pub resolution_m: f64,
    pub lidar: LidarSettings,
    pub recognition: RecognitionModel,
    /// `None`: the environment's failure modes ([`PerceptionModel::for_env`]).
    pub perception: Option<PerceptionModel>,
    pub annotation: AnnotationNoise,
    pub trajectory: TrajectoryParams,
    pub rig: Rig,
    /// People around the robot in each frame (unmapped; they block the LiDAR and the
    /// cameras), within `people_radius_m`. `None`: the environment's default (2 in the
    /// stores, 4 in the supermarket, 0 elsewhere).
    pub people: Option<usize>,
    pub people_radius_m: f64,
}

impl SimParams {
    pub fn new(env: Env, seed: u64, frames: usize) -> SimParams {
        SimParams {
            env,
            seed,
            frames,
            layout_seed: None,
            resolution_m: 0.05,
            lidar: LidarSettings::from(&LidarConfig {
                noise_sigma_m: 0.02,
                dropout_prob: 0.02,
                ..LidarConfig::default()
            }),
            recognition: RecognitionModel::default(),
            perception: None,
            annotation: AnnotationNoise::default(),
            trajectory: TrajectoryParams::default(),
            rig: Rig::default(),
            people: None,
            people_radius_m: 5.0,
        }
    }

    pub fn validate(&self) -> Result<()> {
        if self.frames == 0 || self.frames > 1_000_000 {
            return Err(Error::invalid(format!(
                "sim: frames must be 1..=1000000, got {}",
                self.frames
            )));
        }
        if !(self.resolution_m.is_finite() && (0.01..=0.5).contains(&self.resolution_m)) {
            return Err(Error::invalid(format!(
                "sim: resolution must be in [0.01, 0.5] m, got {}",
                self.resolution_m
            )));
        }
        self.lidar.validate()?;
        self.recognition.validate()?;
        if let Some(p) = &self.perception {
            p.validate()?;
        }
        self.annotation.validate()?;
        self.trajectory.validate()?;
        self.rig.validate("sim rig")
    }
}

/// What `simulate` produced.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SimSummary {
    pub env: Env,
    pub frames: usize,
    pub footprints: usize,
    pub true_objects: usize,
    pub labels: usize,
    pub free_area_m2: f64,
    pub trajectory_length_m: f64,
    pub duration_s: f64,
    pub elapsed_ms: f64,
}

/// Generate the world, map and frames of `params` into `out`.
pub fn simulate(
    params: &SimParams,
    out: &Path,
    renderer: Option<&dyn FrameRenderer>,
) -> Result<SimSummary> {
    let t0 = std::time::Instant::now();
    params.validate()?;
    let run = Run::prepare(params)?;
    let frames: Vec<FrameRecord> = run
        .traj
        .par_iter()
        .enumerate()
        .map(|(i, tf)| run.frame(i, tf, renderer, out))
        .collect::<Result<_>>()?;
    write_map(out, &run.grid, &run.footprints, &params.rig)?;
    write_truth(out, &run.world)?;
    let free_area_m2 = format::free_area_m2(&run.grid);
    format::write(out, &run.info(free_area_m2, frames.len()), &frames)?;
    let length = run
        .traj
        .windows(2)
        .map(|w| w[0].pose.distance_m(&w[1].pose))
        .sum();
    Ok(SimSummary {
        env: params.env,
        frames: frames.len(),
        footprints: run.footprints.footprints.len(),
        true_objects: run.world.objects.len(),
        labels: run.map_labels.len(),
        free_area_m2,
        trajectory_length_m: length,
        duration_s: run.traj.last().map_or(0.0, |f| f.t_s),
        elapsed_ms: t0.elapsed().as_secs_f64() * 1e3,
    })
}

/// One run of [`simulate`] before its frames: the world, the map as the localizer gets it,
/// the trajectory, and what every frame's sensors draw on.
struct Run<'p> {
    params: &'p SimParams,
    layout_seed: u64,
    world: TrueWorld,
    /// The occupancy grid the localizer gets ([`world::rasterize`]).
    grid: OccupancyGrid,
    /// The grid of the full geometry ([`world::rasterize_full`]): where the robot drives and
    /// people stand.
    full: OccupancyGrid,
    /// The footprint annotations the localizer gets, and their labels.
    footprints: FootprintMap,
    map_labels: Vec<String>,
    perception: PerceptionModel,
    lidar: LidarConfig,
    traj: Vec<TrajectoryFrame>,
    sensors: TrueSensors,
    /// People around the robot per frame.
    people: usize,
}

impl<'p> Run<'p> {
    fn prepare(params: &'p SimParams) -> Result<Run<'p>> {
        let layout_seed = params
            .layout_seed
            .unwrap_or(params.env.default_layout_seed());
        let world = world::generate_with_layout(params.env, layout_seed);
        let grid = world::rasterize(&world, params.resolution_m);
        let footprints = world::annotate(&world, &params.annotation, params.seed);
        let perception = params
            .perception
            .clone()
            .unwrap_or_else(|| PerceptionModel::for_env(params.env));
        let lidar = LidarConfig::from(&params.lidar);

        let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
        rng.set_stream(1);
        let full = world::rasterize_full(&world, params.resolution_m);
        let traj = trajectory::generate(
            &full,
            &footprints,
            &params.trajectory,
            params.frames,
            &mut rng,
        )?;

        let sensors = TrueSensors::new(&world)?;
        let people = params.people.unwrap_or(match params.env {
            Env::Retail | Env::RetailSubst => 2,
            // A busier shop.
            Env::Supermarket => 4,
            _ => 0,
        });
        let map_labels = footprints.labels();
        Ok(Run {
            params,
            layout_seed,
            world,
            grid,
            full,
            footprints,
            map_labels,
            perception,
            lidar,
            traj,
            sensors,
            people,
        })
    }

    /// Frame `i` at trajectory point `tf`: its sensors, each from its own random streams,
    /// and its images when there is a renderer.
    fn frame(
        &self,
        i: usize,
        tf: &TrajectoryFrame,
        renderer: Option<&dyn FrameRenderer>,
        out: &Path,
    ) -> Result<FrameRecord> {
        let params = self.params;
        let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
        rng.set_stream(1000 + i as u64);
        let mut people_rng = ChaCha8Rng::seed_from_u64(params.seed);
        people_rng.set_stream(1_000_000 + i as u64);
        let crowd = place_people(
            &self.full,
            tf.pose,
            self.people,
            params.people_radius_m,
            &mut people_rng,
        );
        let scan = self
            .sensors
            .scan_among(tf.pose, &self.lidar, &crowd, &mut rng);
        let detected =
            self.sensors
                .detected(&params.rig, tf.pose, &params.recognition, &crowd, &mut rng);
        let visible = labels_of(&detected);
        // Extents draw from their own stream: the labels are the same with or without.
        let mut extent_rng = ChaCha8Rng::seed_from_u64(params.seed);
        extent_rng.set_stream(2_000_000 + i as u64);
        let detections = self.perception.apply_with_extents(
            &detected,
            &self.map_labels,
            &mut rng,
            &mut extent_rng,
        );
        let id = format!("{i:06}");
        let images = match renderer {
            Some(r) => Some(r.render(&self.world, &params.rig, tf.pose, &id, out)?),
            None => None,
        };
        Ok(FrameRecord {
            id,
            t: tf.t_s,
            ground_truth: Some(round_pose(tf.pose)),
            odometry: Some(round_pose(tf.odom)),
            scan: Some(scan),
            detections: Some(detections),
            visible: Some(visible),
            images,
        })
    }

    /// The dataset's description, for `frames` frames.
    fn info(&self, free_area_m2: f64, frames: usize) -> DatasetInfo {
        let params = self.params;
        DatasetInfo {
            format: FORMAT.into(),
            name: params.env.name().into(),
            source: Source::Sim {
                env: params.env,
                layout_seed: self.layout_seed,
            },
            seed: Some(params.seed),
            map: MAP_DIR.into(),
            rig: Some(params.rig.clone()),
            lidar: params.lidar.clone(),
            recognition: Some(params.recognition.clone()),
            perception: Some(self.perception.clone()),
            annotation: Some(params.annotation),
            trajectory: Some(params.trajectory.clone()),
            odometry_noise: Some(params.trajectory.odometry_noise()),
            truth: Some(format!("{TRUTH_DIR}/world.json")),
            frames,
            has_detections: true,
            free_area_m2,
            notes: vec![format!(
                "simulated {} ({}): occupancy rasterised from the true geometry at {} m; footprints annotated with noise; scans cast on the true geometry; {} unmapped people within {} m of the robot per frame",
                params.env.title(),
                params.env,
                params.resolution_m,
                self.people,
                params.people_radius_m
            )],
        }
    }
}

/// The map as the localizer gets it: the grid, the footprints and the rig under `MAP_DIR`.
fn write_map(out: &Path, grid: &OccupancyGrid, footprints: &FootprintMap, rig: &Rig) -> Result<()> {
    let map_dir = out.join(MAP_DIR);
    std::fs::create_dir_all(&map_dir).map_err(|e| Error::io(&map_dir, e))?;
    ros::save_ros_map(grid, &map_dir, "map")?;
    geojson::save_footprints(footprints, &map_dir.join(FOOTPRINTS_FILE))?;
    let mut rig = rig.to_json_pretty();
    rig.push('\n');
    write_atomic(&map_dir.join(RIG_FILE), rig.as_bytes())
}

/// The truth, apart from the map: the world and its true footprints under `TRUTH_DIR`.
fn write_truth(out: &Path, world: &TrueWorld) -> Result<()> {
    let truth_dir = out.join(TRUTH_DIR);
    std::fs::create_dir_all(&truth_dir).map_err(|e| Error::io(&truth_dir, e))?;
    let mut w = serde_json::to_string_pretty(world).expect("world serialises");
    w.push('\n');
    write_atomic(&truth_dir.join("world.json"), w.as_bytes())?;
    geojson::save_footprints(&world.true_footprints(), &truth_dir.join(FOOTPRINTS_FILE))
}

fn round_pose(p: Pose2) -> Pose2 {
    let r = |v: f64, k: f64| (v * k).round() / k;
    Pose2::new(r(p.x, 1e4), r(p.y, 1e4), r(p.theta, 1e5))
}
