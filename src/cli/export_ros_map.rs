//! `vlgloc export-ros-map`: a map's occupancy grid for nav2's map_server.

use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug, Clone)]
pub struct ExportRosMapArgs {
    /// The vlgloc map directory.
    #[arg(long)]
    pub map: PathBuf,
    /// Where to write map.yaml and its image (created).
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(args: &ExportRosMapArgs) -> anyhow::Result<()> {
    let e = vlgloc::map::ros::export_for_map_server(&args.map, &args.out)?;
    println!(
        "{}: {} × {} cells at {} m{}; wrote {} and {} (ros2 run nav2_map_server map_server --ros-args -p yaml_filename:={})",
        args.map.display(),
        e.width,
        e.height,
        e.resolution_m,
        if e.yaml_verbatim {
            ", copied unchanged"
        } else {
            ", image copied beside the yaml (its `image:` rewritten)"
        },
        e.yaml.display(),
        e.image.display(),
        e.yaml.display()
    );
    Ok(())
}
