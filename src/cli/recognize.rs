//! `vlgloc recognize`: ask a recognizer which map labels each camera image shows; prints
//! the detections JSON.

use super::recognizer::{RecognizerArgs, run_recognizer};
use anyhow::{Result, bail};
use clap::Args;
use std::path::PathBuf;
use vlgloc::map::MapDir;
use vlgloc::vlm::BackendKind;

#[derive(Args)]
pub struct RecognizeArgs {
    /// The map directory (its labels are the candidates; its rig gives the camera order).
    #[arg(long)]
    map: PathBuf,
    /// Camera images in rig order (e.g. front left right). Not needed for --backend replay.
    #[arg(long, num_args = 1.., value_name = "IMAGE")]
    images: Vec<PathBuf>,
    /// Recorded detections to replay (implies --backend replay).
    #[arg(long, conflicts_with = "frame")]
    detections: Option<PathBuf>,
    /// A frame directory whose detections.json to replay (implies --backend replay).
    #[arg(long)]
    frame: Option<PathBuf>,
    /// Labels not to ask about (the "without snack" ablation). Repeatable.
    #[arg(long = "exclude-label", value_name = "LABEL")]
    exclude_labels: Vec<String>,
    #[command(flatten)]
    recognizer: RecognizerArgs,
}

pub fn run(args: RecognizeArgs) -> Result<()> {
    let map = MapDir::load(&args.map)?;
    let replay = args.detections.clone().or(args.frame.clone());
    let config = args.recognizer.config(replay)?;
    if config.backend != BackendKind::Replay && args.images.is_empty() {
        bail!(
            "--images FRONT LEFT RIGHT is required for the {} backend (one image per camera: {})",
            config.backend.as_str(),
            map.rig
                .cameras
                .iter()
                .map(|c| c.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let r = run_recognizer(&config, &map, &args.images, &args.exclude_labels)?;
    for c in &r.cameras {
        if !c.unmatched.is_empty() {
            eprintln!(
                "warning: {} reported names that are not map labels: {}",
                c.camera,
                c.unmatched.join(", ")
            );
        }
    }
    println!("{}", serde_json::to_string_pretty(&r.to_json())?);
    Ok(())
}
