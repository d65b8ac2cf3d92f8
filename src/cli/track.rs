//! `vlgloc track`: follow the robot through a dataset's frames in order with the particle
//! filter (their odometry between frames), printing one JSON object per frame or a
//! progress bar and a summary.

use super::progress::progress_bar;
use super::recognizer::{RecognizerArgs, run_recognizer};
use clap::Args;
use std::path::PathBuf;
use vlgloc::eval::drives::{TrackReport, TrackedFrame, kidnapped, tracking_prepare_options};
use vlgloc::localizer::{SessionRequest, SessionStart};
use vlgloc::mcl::particle_filter::MotionNoise;

#[derive(Args, Debug, Clone)]
pub struct TrackArgs {
    /// The dataset directory (from `vlgloc sim`, `vlgloc import carmen` or `import rosbag`).
    #[arg(long)]
    pub dataset: PathBuf,
    /// Track the first N frames (default: all).
    #[arg(long)]
    pub frames: Option<usize>,
    /// The tracking session: its likelihood, particles, filter and recovery.
    #[command(flatten)]
    pub session: super::session::SessionArgs,
    /// Start around a pose instead of over the whole map (nav2's initial pose): `X,Y,THETA`
    /// in the map frame (metres, radians), or `truth`, the first frame's ground truth.
    /// Default: the global hypotheses, uniform over the free space. stderr says where the run
    /// started; a start none of whose particles lies in the free space is an error.
    #[arg(long, value_name = "X,Y,THETA|truth", value_parser = parse_start)]
    pub start: Option<Start>,
    /// σ of the start's x, y (metres) and θ (radians), uncorrelated. Default: nav2's initial
    /// covariance, 0.5, 0.5, π/12.
    #[arg(long, value_name = "SX,SY,STHETA", requires = "start", value_parser = parse_sigma)]
    pub start_sigma: Option<[f64; 3]>,
    /// Teleport the robot after this frame index (a kidnapped-robot test): the frames
    /// resume --kidnap-skip frames later with odometry that reports no motion across the jump.
    /// The summary says how many frames the filter took to recover.
    #[arg(long)]
    pub kidnap: Option<usize>,
    /// Frames of the drive the kidnap skips.
    #[arg(long, default_value_t = 20)]
    pub kidnap_skip: usize,
    /// Recognize the camera images of frames that have images but no detections (a bag
    /// imported by `import rosbag`) with the recognizer below, before tracking.
    #[arg(long)]
    pub recognize: bool,
    #[command(flatten)]
    pub recognizer: RecognizerArgs,
    #[command(flatten)]
    pub prepared_cache: super::prepared_cache::PreparedCacheArgs,
    /// One JSON object per frame on stdout (the summary goes to stderr).
    #[arg(long)]
    pub json: bool,
    /// Record the run for the Rerun viewer on the `frame` timeline: save:FILE.rrd or
    /// connect[:URL].
    #[arg(long, value_name = "TARGET")]
    pub rerun: Option<vlgloc::viz::RerunTarget>,
}

/// Where `--start` puts the filter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Start {
    Pose(vlgloc::geometry::Pose2),
    /// The first tracked frame's ground truth.
    Truth,
}

fn three_numbers(s: &str, what: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("{what}: {e}"))?;
    let v: [f64; 3] = v
        .try_into()
        .map_err(|v: Vec<f64>| format!("{what}: {} numbers, expected 3", v.len()))?;
    match v.iter().find(|x| !x.is_finite()) {
        Some(x) => Err(format!("{what}: {x} is not a finite number")),
        None => Ok(v),
    }
}

fn parse_start(s: &str) -> Result<Start, String> {
    if s.trim() == "truth" {
        return Ok(Start::Truth);
    }
    let [x, y, theta] = three_numbers(s, "expected X,Y,THETA or `truth`")?;
    Ok(Start::Pose(vlgloc::geometry::Pose2::new(x, y, theta)))
}

fn parse_sigma(s: &str) -> Result<[f64; 3], String> {
    let v = three_numbers(s, "expected SX,SY,STHETA")?;
    match v.iter().find(|x| **x < 0.0) {
        Some(x) => Err(format!("σ {x} is negative")),
        None => Ok(v),
    }
}

/// Where the filter starts (`None`: global): `--start`'s pose, or the first frame's ground
/// truth, with the covariance of `--start-sigma` (default: nav2's initial one).
fn start_of(
    args: &TrackArgs,
    frames: &[vlgloc::dataset::format::FrameRecord],
) -> anyhow::Result<Option<SessionStart>> {
    let Some(start) = args.start else {
        return Ok(None);
    };
    let pose = match start {
        Start::Pose(p) => p,
        Start::Truth => {
            let first = frames
                .first()
                .ok_or_else(|| anyhow::anyhow!("--start truth: the dataset has no frames"))?;
            first.ground_truth.ok_or_else(|| {
                anyhow::anyhow!(
                    "--start truth: frame {} has no ground truth; give the pose as X,Y,THETA",
                    first.id
                )
            })?
        }
    };
    let covariance = args
        .start_sigma
        .map(vlgloc::localizer::tracker::start_covariance);
    Ok(Some(SessionStart::new(pose, covariance)))
}

/// The tracking session these flags ask for: the request a client of the server would send
/// for the same run, with the motion noise and the start resolved from the dataset.
fn session_request(
    args: &TrackArgs,
    motion_noise: MotionNoise,
    start: Option<SessionStart>,
) -> SessionRequest {
    args.session.request(motion_noise, start)
}

fn json_line(f: &TrackedFrame) -> serde_json::Value {
    let s = &f.step;
    let mut v = serde_json::json!({
        "id": s.id,
        "t": s.t,
        "x": s.pose.x,
        "y": s.pose.y,
        "theta": s.pose.theta,
        "covariance": s.covariance,
        "converged": s.converged,
        "steady_frames": s.steady_frames,
        "split": s.split,
        "particles": s.particles,
        "refined": s.refined,
        "extents": s.extents,
        "vision_likelihood": s.vision_likelihood,
        "mode_count": s.mode_count,
        "effective_size": s.effective_size,
        "injected": s.injected,
        "proposals": s.proposals,
        "warnings": s.warnings,
        "time_ms": s.time_ms,
    });
    if let (Some(e), Some(r)) = (f.e_trans, f.e_rot) {
        v["error_m"] = e.into();
        v["error_rad"] = r.into();
    }
    v
}

/// Errors at a few frames along the run, frames to convergence and the final error.
pub fn summary(r: &TrackReport, kidnap: Option<usize>) -> String {
    let n = r.frames.len();
    let mut s = String::from(
        "| frame | error [m] | error [rad] | particles | converged |\n|---|---|---|---|---|\n",
    );
    let mut marks: Vec<usize> = [1usize, 2, 3, 5, 10, 20, 50, 100, 200, 500, 1000]
        .into_iter()
        .filter(|&k| k <= n)
        .collect();
    if let Some(k) = kidnap {
        marks.extend(
            [k + 1, k + 2, k + 5, k + 10]
                .into_iter()
                .filter(|&i| i <= n),
        );
    }
    marks.push(n);
    marks.sort_unstable();
    marks.dedup();
    let cell = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v:.3}"));
    for k in marks.into_iter().filter(|&k| k > 0) {
        let f = &r.frames[k - 1];
        s.push_str(&format!(
            "| {k} ({}) | {} | {} | {} | {} |\n",
            f.step.id,
            cell(f.e_trans),
            cell(f.e_rot),
            f.step.particles,
            if f.step.converged { "yes" } else { "no" }
        ));
    }
    let total_ms: f64 = r.frames.iter().map(|f| f.step.time_ms).sum();
    let with_extents = r.frames.iter().filter(|f| f.step.extents).count();
    s.push_str(&format!(
        "\n{} frames ({}{}), {:.1} ms per frame; frames to converge (error ≤ 0.5 m for good): {}; final error {}; median after convergence {}\n",
        n,
        r.objective,
        if with_extents > 0 {
            format!("; {with_extents} with the labels' extents")
        } else {
            String::new()
        },
        total_ms / n.max(1) as f64,
        r.frames_to_converge
            .map_or("not converged".into(), |k| k.to_string()),
        cell(r.final_e_trans),
        r.after_convergence
            .map_or("—".into(), |a| format!("{:.3} m", a.median)),
    ));
    if let Some(k) = kidnap {
        let e: Vec<f64> = r.frames[k + 1..].iter().filter_map(|f| f.e_trans).collect();
        s.push_str(&format!(
            "kidnapped after frame {k}: recovered in {}\n",
            vlgloc::eval::drives::frames_to_converge(&e, vlgloc::eval::drives::CONVERGED_M)
                .map_or("— (not within the run)".into(), |k| format!("{k} frames"))
        ));
    }
    s
}

/// Detections for the frames with images and none (the images' paths are relative to the
/// dataset directory).
fn recognize_frames(
    args: &TrackArgs,
    ds: &vlgloc::dataset::format::Dataset,
    map: &vlgloc::map::MapDir,
    frames: &mut [vlgloc::dataset::format::FrameRecord],
) -> anyhow::Result<()> {
    let config = args.recognizer.config(None)?;
    let todo: Vec<usize> = (0..frames.len())
        .filter(|&i| frames[i].detections.is_none() && frames[i].images.is_some())
        .collect();
    if todo.is_empty() {
        eprintln!("--recognize: every frame has detections or no images; nothing to recognize");
        return Ok(());
    }
    let bar = (!args.json).then(|| progress_bar(todo.len() as u64, "recognize"));
    for (k, &i) in todo.iter().enumerate() {
        let paths: Vec<PathBuf> = frames[i]
            .images
            .iter()
            .flatten()
            .map(|p| ds.dir.join(p))
            .collect();
        let r = run_recognizer(&config, map, &paths, &args.session.exclude_labels)
            .map_err(|e| anyhow::anyhow!("frame {}: {e:#}", frames[i].id))?;
        frames[i].detections = Some(r.detections());
        if let Some(bar) = &bar {
            bar.set_position(k as u64 + 1);
        }
    }
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    eprintln!("recognized {} frames with {:?}", todo.len(), config.backend);
    Ok(())
}

pub fn run(args: &TrackArgs) -> anyhow::Result<()> {
    let mut ds = vlgloc::dataset::format::Dataset::load(&args.dataset)?;
    let objective = args.session.method;
    let n = args.frames.unwrap_or(ds.frames.len()).min(ds.frames.len());
    ds.frames.truncate(n);
    if args.recognize {
        let map = vlgloc::map::MapDir::load(&ds.require_map()?)?;
        let mut frames = std::mem::take(&mut ds.frames);
        recognize_frames(args, &ds, &map, &mut frames)?;
        ds.info.has_detections |= frames.iter().any(|f| f.detections.is_some());
        ds.frames = frames;
    }
    let (map, options) = tracking_prepare_options(&ds, objective)?;
    let prepared = std::sync::Arc::new(args.prepared_cache.prepare(&map, &options, &[])?.0);
    let mut frames = std::mem::take(&mut ds.frames);
    if let Some(k) = args.kidnap {
        frames = kidnapped(&frames, k, args.kidnap_skip)?;
    }
    let (noise, source) = vlgloc::eval::drives::motion_noise_for(args.session.odom_alpha, &ds);
    let options = session_request(args, noise, start_of(args, &frames)?)
        .tracking_options(map.occupancy.is_some())?;
    eprintln!("motion noise: {noise} ({source})");
    eprintln!(
        "start: {}",
        vlgloc::eval::drives::describe_start(options.start)
    );
    let bar = (!args.json).then(|| progress_bar(frames.len() as u64, ds.name()));
    let report = vlgloc::eval::drives::track_frames(
        &args.dataset.display().to_string(),
        &map.footprints,
        prepared,
        options,
        &frames,
        &mut |f, _| {
            if args.json {
                println!("{}", json_line(f));
            }
            if let Some(bar) = &bar {
                for w in &f.step.warnings {
                    bar.println(format!("warning: {w}"));
                }
                bar.set_position(f.index as u64 + 1);
            } else {
                for w in &f.step.warnings {
                    eprintln!("warning: {w}");
                }
            }
        },
    )?;
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    if let Some(target) = &args.rerun {
        let id = vlgloc::viz::new_recording_id("track");
        vlgloc::viz::record_tracking(target, &id, &map, &report)
            .map_err(|e| vlgloc::Error::invalid(e.to_string()))?;
        eprintln!("recorded {id}");
    }
    let text = summary(&report, args.kidnap);
    if args.json {
        eprint!("{text}");
    } else {
        print!("{text}");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;
    use serde_json::{Value, json};
    use vlgloc::geometry::Pose2;
    use vlgloc::likelihood::Objective;
    use vlgloc::localizer::TrackingOptions;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        track: TrackArgs,
    }

    /// `vlgloc track` with these flags: the options it tracks with.
    fn cli(flags: &str, motion_noise: MotionNoise) -> TrackingOptions {
        let line = ["track", "--dataset", "d"]
            .into_iter()
            .chain(flags.split_whitespace());
        let args = Cli::try_parse_from(line).unwrap().track;
        let start = start_of(&args, &[]).unwrap();
        session_request(&args, motion_noise, start)
            .tracking_options(true)
            .unwrap()
    }

    /// `POST …/sessions` with this body, on a map with a grid: the options the session
    /// tracks with.
    fn server(body: &Value) -> TrackingOptions {
        use vlgloc::server::sessions::{session_request, within_caps};
        let mut req = session_request(body.to_string().as_bytes()).unwrap();
        within_caps(&mut req, &vlgloc::limits::Limits::default()).unwrap();
        req.tracking_options(true).unwrap()
    }

    #[test]
    fn the_cli_and_the_server_give_equal_options_for_equal_inputs() {
        // Every flag.
        let noise = MotionNoise::from_alphas([0.5, 0.25, 0.125, 0.0625]);
        let flags = "--method vo --particles 5000 --min-particles 300 --seed 7 --alpha 2.5 \
            --lambda 12 --mode-switch-ratio 3 --recovery-proposals 1000 \
            --vision-likelihood score --detection-temperature 4 --ignore-extents \
            --extent-tolerance 3 --extent-rays 64 --extent-rays-per-label 4 \
            --exclude-label milk --exclude-label tea --start 1,2,0.5 --start-sigma 0.5,0.25,0.125";
        let body = json!({
            "method": "vo", "particles": 5000, "min_particles": 300, "seed": 7, "alpha": 2.5,
            "lambda": 12, "mode_switch_ratio": 3, "recovery_proposals": 1000,
            "vision_likelihood": "score", "detection_temperature": 4,
            "extent": {"enabled": false, "tolerance_deg": 3, "rays_per_camera": 64, "rays_per_label": 4},
            "exclude_labels": ["milk", "tea"],
            "motion_noise": {"alpha1": 0.5, "alpha2": 0.25, "alpha3": 0.125, "alpha4": 0.0625},
            "start": {"pose": {"x": 1, "y": 2, "theta": 0.5}, "covariance": [0.25, 0, 0, 0, 0.0625, 0, 0, 0, 0.015625]},
        });
        let options = cli(flags, noise);
        assert_eq!(options, server(&body));
        // The flags were read.
        assert_eq!(options.objective, Objective::Vision);
        assert_eq!((options.seed, options.filter.min_particles), (7, 300));
        assert_eq!(options.start.unwrap().0, Pose2::new(1.0, 2.0, 0.5));
        // No flags: the CLI's own defaults (a million particles, vs), sent as a body; every
        // other default is the server's. A start without --start-sigma is nav2's.
        let options = cli("--start 1,2,0.5", MotionNoise::default());
        let body = json!({"method": "vs", "particles": 1_000_000, "start": {"pose": [1, 2, 0.5]}});
        assert_eq!(options, server(&body));
        assert_eq!(options.filter.min_particles, 2_000);
    }
}
