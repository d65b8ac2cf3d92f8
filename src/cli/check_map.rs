//! `vlgloc check-map`: validate and summarise a map directory, and optionally measure the
//! fast visibility table against exact casting.

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use vlgloc::localizer::{self, Agreement, PrepareOptions, PreparedMap};
use vlgloc::map::MapDir;
use vlgloc::observation::SampleFrame;

#[derive(Args)]
pub struct CheckMapArgs {
    /// The map directory (map.yaml, footprints.geojson, optional rig.json).
    dir: PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
    /// Also measure how often the fast visibility table gives the same S as exact ray
    /// casting, on this many random hypotheses (for the frames' detections under
    /// `DIR/frames/*/detections.json`, and with every label reported by every camera).
    #[arg(long, value_name = "POSES")]
    agreement: Option<usize>,
}

pub fn run(args: CheckMapArgs) -> Result<()> {
    let map = MapDir::load(&args.dir)?;
    let report = vlgloc::map::check::check_map(&map);
    let agreement = args
        .agreement
        .map(|n| measure_agreement(&map, n))
        .transpose()?;
    if args.json {
        let mut v = serde_json::to_value(&report)?;
        if let Some((a, frames)) = &agreement {
            v["agreement"] = serde_json::json!({"result": a, "frames": frames});
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    print!("{report}");
    if let Some((a, frames)) = &agreement {
        println!(
            "visibility table vs exact casting on {} random hypotheses:",
            a.poses
        );
        for (f, share) in frames.iter().zip(&a.identical_score) {
            println!("  identical S for {f}'s detections: {:.2}%", 100.0 * share);
        }
        println!(
            "  identical S with every label reported by every camera: {:.2}%",
            100.0 * a.identical_score_all_labels
        );
        println!(
            "  identical label sets: {:.2}%, identical rays: {:.3}%",
            100.0 * a.identical_label_sets,
            100.0 * a.identical_rays
        );
    }
    Ok(())
}

/// Table-vs-exact agreement, with the detections of the map's sample frames when it has some.
fn measure_agreement(map: &MapDir, poses: usize) -> Result<(Agreement, Vec<String>)> {
    let prepared = PreparedMap::new(map, &PrepareOptions::default())?;
    let mut names = vec![];
    let mut detections = vec![];
    for id in SampleFrame::ids(&map.dir) {
        let frame = SampleFrame::load(&SampleFrame::dir_of(&map.dir, &id))?;
        if let Some(d) = frame.detections {
            names.push(id);
            detections.push(d);
        }
    }
    Ok((
        localizer::table_agreement(&map.footprints, &prepared, &detections, poses, 1)?,
        names,
    ))
}
