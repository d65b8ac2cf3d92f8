//! `vlgloc import`: recorded data as an evaluation dataset.

use clap::Args;
use std::path::PathBuf;

/// `vlgloc import FORMAT …`.
#[derive(clap::Subcommand, Debug, Clone)]
pub enum ImportCommand {
    /// A corrected CARMEN log (`FLASER` lines; `.gz` is gunzipped) as a scan-only dataset:
    /// the map by mapping with the corrected poses, frames with those poses as ground truth.
    Carmen(CarmenArgs),
}

#[derive(Args, Debug, Clone)]
pub struct CarmenArgs {
    /// The log (`*.log` or `*.log.gz`).
    pub log: PathBuf,
    /// Output dataset directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Laser field of view, degrees, centred straight ahead.
    #[arg(long, default_value_t = 180.0)]
    pub fov_deg: f64,
    /// Readings at or beyond this are no return, metres.
    #[arg(long, default_value_t = 40.0)]
    pub range_max: f64,
    /// Occupancy grid cell size, metres.
    #[arg(long, default_value_t = 0.05)]
    pub resolution: f64,
    /// Keep every N-th scan as a frame (all scans build the map).
    #[arg(long, default_value_t = 1)]
    pub stride: usize,
}

pub fn run(cmd: &ImportCommand) -> anyhow::Result<()> {
    match cmd {
        ImportCommand::Carmen(a) => {
            let p = vlgloc::dataset::carmen::ImportParams {
                fov_deg: a.fov_deg,
                range_max_m: a.range_max,
                resolution_m: a.resolution,
                stride: a.stride,
                ..Default::default()
            };
            let s = vlgloc::dataset::carmen::import(&a.log, &a.out, &p)?;
            super::sim::write_overview(&a.out)?;
            println!(
                "{}: {} scans of {} beams → {} frames; map {} × {} cells ({:.0} m² free); wrote {}",
                a.log.display(),
                s.messages,
                s.beams,
                s.frames,
                s.width,
                s.height,
                s.free_area_m2,
                a.out.display()
            );
            Ok(())
        }
    }
}
