//! `vlgloc sim`: an evaluation world and a dataset along a trajectory through it.

use super::choice::choice;
use clap::Args;
use std::path::PathBuf;
use vlgloc::dataset::from_sim::{SimParams, simulate};
use vlgloc::sim::world::Env;

#[derive(Args, Debug, Clone)]
pub struct SimArgs {
    /// The environment.
    #[arg(long, value_parser = choice::<Env>())]
    pub env: Env,
    /// Output dataset directory (created; existing files are replaced).
    #[arg(long)]
    pub out: PathBuf,
    /// Frames along the trajectory (one every 1–2 s).
    #[arg(long, default_value_t = 200)]
    pub frames: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Layout seed of the irregular worlds and the supermarket (default: the environment's
    /// fixed layout).
    #[arg(long)]
    pub layout_seed: Option<u64>,
    /// Occupancy grid cell size, metres.
    #[arg(long, default_value_t = 0.05)]
    pub resolution: f64,
    /// LiDAR beams over the field of view.
    #[arg(long, default_value_t = 360)]
    pub beams: usize,
    /// LiDAR field of view, degrees (centred ahead).
    #[arg(long, default_value_t = 360.0)]
    pub fov_deg: f64,
    /// LiDAR maximum range, metres.
    #[arg(long, default_value_t = 12.0)]
    pub range_max: f64,
    /// LiDAR range noise σ, metres.
    #[arg(long, default_value_t = 0.02)]
    pub range_noise: f64,
    /// Probability that a beam returns nothing.
    #[arg(long, default_value_t = 0.02)]
    pub dropout: f64,
    /// A recognizer without errors (no confusions, no false positives; misses remain).
    #[arg(long)]
    pub perfect_recognizer: bool,
    /// Set the rate at which the recognizer reports SEEN as REPORTED: `SEEN=REPORTED:P`,
    /// e.g. `gum=snack:0.9` (replaces the environment's rate for that pair). Repeatable.
    #[arg(
        long = "confusion",
        value_name = "SEEN=REPORTED:P",
        conflicts_with = "perfect_recognizer"
    )]
    pub confusions: Vec<String>,
    /// Exact footprint annotations (no offset, inflation, simplification or missing labels).
    #[arg(long)]
    pub exact_annotations: bool,
    /// Unmapped people around the robot per frame (default: 2 in the stores, 4 in the
    /// supermarket, else 0).
    #[arg(long)]
    pub people: Option<usize>,
    /// σ of each end of a reported extent, as a fraction of the image width (default 0.05,
    /// 0 with --perfect-recognizer).
    #[arg(long, value_name = "SIGMA")]
    pub extent_noise: Option<f64>,
    /// Probability that a reported label comes without its extent (default 0.1, 0 with
    /// --perfect-recognizer).
    #[arg(long, value_name = "P")]
    pub extent_miss: Option<f64>,
    /// Report labels only, without extents (the paper's observation).
    #[arg(long, conflicts_with_all = ["extent_noise", "extent_miss"])]
    pub no_extents: bool,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

impl SimArgs {
    pub fn params(&self) -> anyhow::Result<SimParams> {
        let mut p = SimParams::new(self.env, self.seed, self.frames);
        p.layout_seed = self.layout_seed;
        p.resolution_m = self.resolution;
        p.lidar.beams = self.beams;
        p.lidar.fov_deg = self.fov_deg;
        p.lidar.range_max_m = self.range_max;
        p.lidar.noise_sigma_m = self.range_noise;
        p.lidar.dropout_prob = self.dropout;
        p.people = self.people;
        if self.perfect_recognizer {
            p.perception = Some(vlgloc::sim::sensors::recognizer::PerceptionModel::perfect());
        }
        if !self.confusions.is_empty() {
            use vlgloc::sim::sensors::recognizer::PerceptionModel;
            let mut m = PerceptionModel::for_env(self.env);
            for c in &self.confusions {
                let (seen, reported, rate) = PerceptionModel::parse_confusion(c)?;
                m = m.with_confusion(&seen, &reported, rate);
            }
            p.perception = Some(m);
        }
        if self.exact_annotations {
            p.annotation = vlgloc::sim::world::AnnotationNoise::none();
        }
        if self.no_extents || self.extent_noise.is_some() || self.extent_miss.is_some() {
            use vlgloc::sim::sensors::recognizer::{ExtentNoise, PerceptionModel};
            let mut m = p
                .perception
                .clone()
                .unwrap_or_else(|| PerceptionModel::for_env(self.env));
            let base = m.extents.unwrap_or(ExtentNoise::REALISTIC);
            m.extents = (!self.no_extents).then(|| ExtentNoise {
                sigma: self.extent_noise.unwrap_or(base.sigma),
                p_missing: self.extent_miss.unwrap_or(base.p_missing),
            });
            p.perception = Some(m);
        }
        Ok(p)
    }
}

pub fn run(args: &SimArgs) -> anyhow::Result<()> {
    let s = simulate(&args.params()?, &args.out, None)?;
    write_overview(&args.out)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&s).expect("summary serialises")
        );
    } else {
        println!(
            "{} ({}): {} frames over {:.0} s ({:.0} m driven), {} true objects, {} footprints with {} labels, {:.0} m² free; wrote {} in {:.1} s",
            s.env.title(),
            s.env,
            s.frames,
            s.duration_s,
            s.trajectory_length_m,
            s.true_objects,
            s.footprints,
            s.labels,
            s.free_area_m2,
            args.out.display(),
            s.elapsed_ms / 1e3
        );
    }
    Ok(())
}

/// `DIR/overview.{svg,png}`: the dataset's map, footprints and trajectory.
pub fn write_overview(dataset_dir: &std::path::Path) -> anyhow::Result<()> {
    let ds = vlgloc::dataset::format::Dataset::load(dataset_dir)?;
    vlgloc::eval::plot::dataset_overview(&ds)?.write(&dataset_dir.join("overview"))?;
    Ok(())
}
