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
    #[command(flatten)]
    prepared_cache: super::prepared_cache::PreparedCacheArgs,
}

pub fn run(args: CheckMapArgs) -> Result<()> {
    let map = MapDir::load(&args.dir)?;
    let report = vlgloc::map::check::check_map(&map);
    // A map that cannot be prepared is reported, not an error: the check says why.
    let prepared = args
        .prepared_cache
        .prepare(&map, &PrepareOptions::default(), &[]);
    let agreement = match (&prepared, args.agreement) {
        (Ok((p, _)), Some(n)) => Some(measure_agreement(&map, p, n)?),
        _ => None,
    };
    let summary = prepared_summary(&prepared);
    if args.json {
        let mut v = serde_json::to_value(&report)?;
        v["prepared"] = summary;
        if let Some((a, frames)) = &agreement {
            v["agreement"] = serde_json::json!({"result": a, "frames": frames});
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    print!("{report}");
    print_prepared(&summary);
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
fn measure_agreement(
    map: &MapDir,
    prepared: &PreparedMap,
    poses: usize,
) -> Result<(Agreement, Vec<String>)> {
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
        localizer::table_agreement(&map.footprints, prepared, &detections, poses, 1)?,
        names,
    ))
}

/// The prepared geometry's sizes, time and origin (the disk cache or a build), as JSON.
fn prepared_summary(
    prepared: &Result<(PreparedMap, Option<localizer::StoreReport>)>,
) -> serde_json::Value {
    let (p, report) = match prepared {
        Ok(v) => v,
        Err(e) => return serde_json::json!({ "error": format!("{e:#}") }),
    };
    serde_json::json!({
        "memory_bytes": p.memory_bytes(),
        "prepare_ms": p.prepare_ms,
        "timings": p.timings,
        "cache": report.as_ref().map(|r| serde_json::json!({
            "path": r.path,
            "hit": r.hit,
            "file_bytes": r.file_bytes,
        })),
    })
}

fn print_prepared(s: &serde_json::Value) {
    if let Some(e) = s["error"].as_str() {
        println!("prepared geometry: cannot be prepared: {e}");
        return;
    }
    let mb = |v: &serde_json::Value| v.as_f64().unwrap_or(0.0) / 1e6;
    let how = match s["cache"]["hit"].as_bool() {
        Some(true) => "read from the cache",
        Some(false) => "built",
        None => "built (no cache)",
    };
    println!(
        "prepared geometry: {:.1} MB in memory, {how} in {:.2} s",
        mb(&s["memory_bytes"]),
        s["prepare_ms"].as_f64().unwrap_or(0.0) / 1e3
    );
    if let Some(path) = s["cache"]["path"].as_str() {
        match s["cache"]["file_bytes"].as_f64() {
            Some(_) => println!("  on disk: {:.1} MB, {path}", mb(&s["cache"]["file_bytes"])),
            None => println!("  on disk: not written, {path}"),
        }
    }
}
