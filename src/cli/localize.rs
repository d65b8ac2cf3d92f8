//! `vlgloc localize`: find the robot's global pose from detections and/or a scan, printed as
//! text or as the [`LocalizationAnswer`] JSON the server also returns.

use super::choice::choice;
use super::model::{ExtentArgs, ModelArgs, SearchArgs};
use super::recognizer::{RecognizerArgs, run_recognizer};
use anyhow::{Result, bail};
use clap::Args;
use std::path::PathBuf;
use vlgloc::answer::{LocalizationAnswer, localize_and_explain};
use vlgloc::likelihood::Objective;
use vlgloc::localizer::{self, Query, VisibilityBackend};
use vlgloc::map::MapDir;
use vlgloc::mcl::estimate::Estimator;
use vlgloc::observation::{Detections, SampleFrame, Scan};
use vlgloc::vlm::{self, BackendKind};

#[derive(Args)]
pub struct LocalizeArgs {
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    extent: ExtentArgs,
    /// Detections JSON: {"cameras": [[labels of camera 0], ...]} in rig order; an entry may
    /// be {"label": L, "extent": [u0, u1]} (where in the image, 0 = left edge).
    #[arg(long)]
    detections: Option<PathBuf>,
    /// Laser scan JSON (sensor_msgs/LaserScan fields).
    #[arg(long)]
    scan: Option<PathBuf>,
    /// A sample frame directory holding detections.json and/or scan.json (and pose.json,
    /// whose ground truth is then reported alongside the error).
    #[arg(long, conflicts_with_all = ["detections", "scan"])]
    frame: Option<PathBuf>,
    /// Default: fused with detections and a scan, scan with a scan only, else vision.
    #[arg(long, value_parser = choice::<Objective>())]
    mode: Option<Objective>,
    /// Pose hypotheses, uniform over the free space (the global step).
    #[arg(long, default_value_t = localizer::DEFAULT_HYPOTHESES)]
    hypotheses: usize,
    /// Seed of the hypotheses.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Default: rescore for vision (ties, the paper's average of tied maxima, when the
    /// detections carry extents), argmax for scan and fused.
    #[arg(long, value_parser = choice::<Estimator>())]
    estimator: Option<Estimator>,
    /// Write the likelihood heatmap (max over θ) as PNG.
    #[arg(long, value_name = "OUT.png")]
    heatmap: Option<PathBuf>,
    /// Heatmap cell size in metres.
    #[arg(long, default_value_t = localizer::DEFAULT_HEATMAP_CELL_M)]
    heatmap_cell: f64,
    /// Print one JSON object instead of text: the answer the server's localize route
    /// returns (every field documented in src/answer.rs).
    #[arg(long)]
    json: bool,
    /// Keep the global step's sampled answer (the paper's): no refinement on the
    /// continuous pose in scan and fused modes.
    #[arg(long)]
    no_refine: bool,
    /// Fused mode: compute the scan likelihood of every hypothesis instead of only where it
    /// can change the answer (same estimate; for checking and timing).
    #[arg(long)]
    exhaustive: bool,
    #[command(flatten)]
    search: SearchArgs,
    /// Camera images in rig order (e.g. front left right): recognize them, then localize.
    /// With --frame, they replace the frame's detections.
    #[arg(long, num_args = 1.., value_name = "IMAGE", conflicts_with = "detections")]
    images: Vec<PathBuf>,
    #[command(flatten)]
    recognizer: RecognizerArgs,
    /// Record the localization for the Rerun viewer: save:FILE.rrd, or connect[:URL] to a
    /// running viewer (default rerun+http://127.0.0.1:9876/proxy).
    #[arg(long, value_name = "TARGET")]
    rerun: Option<vlgloc::viz::RerunTarget>,
}

pub fn run(args: LocalizeArgs) -> Result<()> {
    let frame = args.frame.as_deref().map(SampleFrame::load).transpose()?;
    let (mut detections, scan, ground_truth) = match &frame {
        Some(f) => (f.detections.clone(), f.scan.clone(), f.ground_truth),
        None => (
            args.detections
                .as_deref()
                .map(Detections::load)
                .transpose()?,
            args.scan.as_deref().map(Scan::load).transpose()?,
            None,
        ),
    };
    let recognition = if args.images.is_empty() {
        None
    } else {
        let map = MapDir::load(&args.model.map)?;
        let config = args.recognizer.config(None)?;
        if config.backend == BackendKind::Replay {
            bail!(
                "--backend replay with --images: give the recorded detections with --detections instead"
            );
        }
        let r = run_recognizer(&config, &map, &args.images, &args.model.exclude_labels)?;
        detections = Some(r.detections());
        Some(r)
    };
    let (map, prepared, visibility) = args.model.prepare(VisibilityBackend::Fast)?;
    let query = Query {
        detections,
        scan,
        objective: args.mode,
        hypotheses: args.hypotheses,
        seed: args.seed,
        exclude_labels: args.model.exclude_labels.clone(),
        exclude_mode: args.model.exclude_mode,
        estimator: args.estimator,
        alpha: args.model.alpha,
        lambda: args.model.lambda,
        extent: args.extent.params(),
        visibility,
        heatmap_cell_m: args.heatmap.as_ref().map(|_| args.heatmap_cell),
        layers: args.rerun.is_some(),
        refine: !args.no_refine,
        exhaustive: args.exhaustive,
        search: args.search.search,
        ..Default::default()
    };
    let answered =
        localize_and_explain(&map, &prepared, &query, ground_truth, recognition.as_ref())?;
    if let Some(target) = &args.rerun {
        let t = std::time::Instant::now();
        // The camera images: the ones recognized, else the frame's.
        let images = match &frame {
            Some(f) if args.images.is_empty() => f.camera_images(&map.rig),
            _ => args.images.iter().map(|p| std::fs::read(p).ok()).collect(),
        };
        let recognizer = recognition
            .as_ref()
            .map_or_else(|| "detections file".to_string(), |r| r.describe());
        let id = vlgloc::viz::new_recording_id("localize");
        let record =
            vlgloc::viz::LocalizationRecord::of(&answered, &map, &query, images, recognizer);
        vlgloc::viz::record_localization(target, &id, &record)?;
        let timings = &answered.result.timings;
        eprintln!(
            "recorded {id} in {:.0} ms (localization {:.0} ms, of which layers {:.1} ms)",
            t.elapsed().as_secs_f64() * 1e3,
            timings.total_ms,
            timings.layers_ms
        );
    }
    for (cam, names) in answered.result.unmatched.iter().enumerate() {
        if !names.is_empty() {
            eprintln!(
                "warning: camera {cam} reported names that are not map labels: {}",
                names.join(", ")
            );
        }
    }
    if args.json {
        for w in &answered.answer.warnings {
            eprintln!("warning: {w}");
        }
    }
    if let (Some(path), Some(h)) = (&args.heatmap, &answered.result.heatmap) {
        h.write_png(path)?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&answered.answer)?);
    } else {
        if let Some(r) = &recognition {
            print_recognition(r);
        }
        print_answer(&answered.answer);
    }
    Ok(())
}

pub fn print_recognition(r: &vlm::Recognition) {
    let usage = r
        .total_usage()
        .map(|u| format!(", {} tokens", u.total_tokens))
        .unwrap_or_default();
    println!(
        "recognizer {} ({}) · {:.0} ms{usage}",
        r.backend,
        r.model.as_deref().unwrap_or("-"),
        r.latency_ms
    );
}

/// The answer as text: one line per part, in the order a reader checks them.
fn print_answer(a: &LocalizationAnswer) {
    print_pose(a);
    print_confidence(a);
    print_modes(a);
    if let (Some(gt), Some(em), Some(er)) = (a.ground_truth, a.error_m, a.error_rad) {
        println!(
            "ground truth: x {:.3}, y {:.3}, θ {:.3} → error {em:.3} m, {er:.3} rad",
            gt.x, gt.y, gt.theta
        );
    }
    print_cameras(a);
    print_extents(a);
    print_cost(a);
    for w in &a.warnings {
        println!("warning: {w}");
    }
}

/// The run's settings, the estimate and, when refined, the global step it started from.
fn print_pose(a: &LocalizationAnswer) {
    println!(
        "map {} · mode {} · {} hypotheses · seed {} · estimator {} · search {}",
        a.map, a.objective, a.hypotheses, a.seed, a.estimate.estimator, a.search
    );
    println!(
        "estimate: x {:.3} m, y {:.3} m, θ {:.3} rad ({:.1}°){}",
        a.x,
        a.y,
        a.theta,
        a.theta.to_degrees(),
        if a.refined { " (refined)" } else { "" }
    );
    if a.refined {
        println!(
            "global step: x {:.3} m, y {:.3} m, θ {:.3} rad (moved {:.3} m, {:.3} rad by refinement)",
            a.global.x,
            a.global.y,
            a.global.theta,
            (a.x - a.global.x).hypot(a.y - a.global.y),
            vlgloc::geometry::wrap_angle(a.theta - a.global.theta).abs()
        );
    }
}

/// How far to trust the estimate: its uncertainty, the best score and the ties at it.
fn print_confidence(a: &LocalizationAnswer) {
    let e = &a.estimate;
    let sd = a.covariance.std_devs();
    println!(
        "uncertainty: σ x {:.3} m, y {:.3} m, θ {:.3} rad; 3-σ ellipse {:.3} × {:.3} m at {:.0}°{}",
        sd[0],
        sd[1],
        sd[2],
        a.ellipse.semi_major_m,
        a.ellipse.semi_minor_m,
        a.ellipse.angle_rad.to_degrees(),
        if a.ambiguous {
            " · AMBIGUOUS: another mode carries a sizeable share"
        } else {
            ""
        }
    );
    match (a.max_score, a.mean_score) {
        (Some(s), Some(m)) => println!(
            "score: S_max {s} (mean S {m:.3}), max log-likelihood {:.4}",
            e.max_log_likelihood
        ),
        _ => println!("score: max log-likelihood {:.4}", e.max_log_likelihood),
    }
    println!(
        "ties: {} hypotheses at the maximum, spread {:.3} m / {:.3} rad",
        e.ties, e.tie_spread_m, e.tie_spread_rad
    );
}

/// The modes among the best hypotheses, the chosen one marked; nothing when there is one.
fn print_modes(a: &LocalizationAnswer) {
    if a.modes.len() <= 1 {
        return;
    }
    let modes: Vec<String> = a
        .modes
        .iter()
        .map(|m| {
            format!(
                "({:.2}, {:.2}, {:.2}) {:.0}%{}",
                m.x,
                m.y,
                m.theta,
                100.0 * m.share,
                if m.chosen { " ←" } else { "" }
            )
        })
        .collect();
    println!(
        "modes among the best hypotheses ({} in all): {}",
        a.mode_count,
        modes.join("; ")
    );
}

/// Per camera what it recognized beside what the map predicts at the estimate.
fn print_cameras(a: &LocalizationAnswer) {
    let list = |v: &[String]| {
        if v.is_empty() {
            "—".to_string()
        } else {
            v.join(", ")
        }
    };
    for (i, cam) in a.cameras.iter().enumerate() {
        println!(
            "camera {i} {:<6} recognized: {} | unmatched: {} | map predicts at estimate: {}",
            cam.name,
            list(&cam.recognized),
            list(&cam.unmatched),
            list(&cam.predicted_at_estimate)
        );
    }
}

/// The extent score and its parameters, when the detections carried extents.
fn print_extents(a: &LocalizationAnswer) {
    let Some(x) = &a.extents else {
        return;
    };
    println!(
        "extents: S + E/D max {:.2} (mean {:.2}), E at estimate {}{} · τ {}°, {} rays per camera, D {}",
        x.outcome.max_score,
        x.outcome.mean_score,
        x.outcome.extent_score_at_estimate,
        x.rays
            .extent_score_at_ground_truth
            .map_or(String::new(), |e| format!(", at ground truth {e}")),
        x.outcome.params.tolerance_deg,
        x.outcome.rays_per_camera.first().copied().unwrap_or(0),
        x.outcome.params.rays_per_label
    );
}

/// What the answer cost: the time per step and how much of the scan likelihood the bound
/// spared.
fn print_cost(a: &LocalizationAnswer) {
    let t = &a.timings;
    println!(
        "time: {:.0} ms (sampling {:.0}, vision {:.0}, scan {:.0}, estimate {:.0}, refine {:.0}, heatmap {:.0})",
        t.total_ms, t.sample_ms, t.vision_ms, t.scan_ms, t.estimate_ms, t.refine_ms, t.heatmap_ms
    );
    if let Some(b) = &a.bounded {
        println!(
            "scan likelihood computed for {} of {} hypotheses ({} score levels){}",
            b.computed,
            a.hypotheses,
            b.levels,
            if b.computed_for_display > 0 {
                format!(", {} more for the heatmap", b.computed_for_display)
            } else {
                String::new()
            }
        );
    }
}
