//! `vlgloc`: the command line over the library. Argument parsing and printing only; the
//! method lives in the library.

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use std::path::{Path, PathBuf};
use vlgloc::localizer::{
    self, DEFAULT_HYPOTHESES, Localization, PrepareOptions, PreparedMap, Query, VisibilityBackend,
};
use vlgloc::map::MapDir;
use vlgloc::mcl::estimate::Estimator;
use vlgloc::mcl::scoring::Mode;
use vlgloc::observation::{Detections, Scan};
use vlgloc::visibility::scene::WallOcclusion;
use vlgloc::vlm::{self, BackendKind, CameraImage, RecognitionRequest, RecognizerConfig};

#[derive(Parser)]
#[command(
    name = "vlgloc",
    version,
    about = "VLG-Loc: global localization from camera label detections (and a 2-D scan) on a labeled footprint map"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Find the robot's global pose from detections and/or a scan.
    Localize(LocalizeArgs),
    /// Print the likelihood terms at given poses as CSV (why does this pose score as it does?).
    Score(ScoreArgs),
    /// Ask a recognizer which map labels each camera image shows; prints the detections JSON.
    Recognize(RecognizeArgs),
    /// Validate and summarise a map directory.
    CheckMap {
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
    },
    /// Serve the browser editor and its JSON API.
    Serve(ServeArgs),
    /// Regenerate the bundled demo store (map, footprints, rig, sample frames).
    DemoStore {
        #[arg(long, default_value = "maps/demo-store")]
        out: PathBuf,
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Generate an evaluation world and a dataset along a trajectory through it.
    Sim(vlgloc::eval::cli::SimArgs),
    /// Run MCL, CBGL, VLG-Loc VO and VS on a dataset and write the paper's table and plots.
    Eval(vlgloc::eval::cli::EvalArgs),
    /// Turn recorded data into an evaluation dataset.
    #[command(subcommand)]
    Import(vlgloc::eval::cli::ImportCommand),
    /// Remove each label in turn, rerun VO, and rank labels by how their removal changes the error.
    Ablate(vlgloc::eval::cli::AblateArgs),
    /// The whole evaluation (six worlds, real logs, ablation) written to docs/results.md.
    EvalAll(vlgloc::eval::cli::EvalAllArgs),
}

#[derive(Args)]
struct ServeArgs {
    /// Directory of map directories (default: ./maps, else the bundled maps).
    #[arg(long)]
    maps: Option<PathBuf>,
    #[arg(long, default_value = "127.0.0.1:8080")]
    addr: std::net::SocketAddr,
    /// The built editor (default: web/dist next to the maps' parent, else the bundled one).
    #[arg(long)]
    web: Option<PathBuf>,
    /// Token required for map changes; required when --addr is not a loopback address.
    #[arg(long, env = "VLGLOC_EDIT_TOKEN", hide_env_values = true)]
    edit_token: Option<String>,
    /// Localizations running or waiting before the server answers 503.
    #[arg(long, default_value_t = 4)]
    max_queue: usize,
    /// Record every localization for Rerun, each as its own recording: `web` (host the
    /// Rerun web viewer; the editor links each run to it), `save:FILE.rrd` (one
    /// FILE-<recording id>.rrd per localization) or `connect[:URL]` (a running viewer).
    #[arg(long, value_name = "TARGET")]
    rerun: Option<vlgloc::viz::RerunTarget>,
    /// gRPC port of `--rerun web`.
    #[arg(long, default_value_t = 9876)]
    rerun_grpc_port: u16,
    /// Web viewer port of `--rerun web`.
    #[arg(long, default_value_t = 9090)]
    rerun_web_port: u16,
    /// Origin allowed to read the `--rerun web` stream besides localhost (e.g.
    /// http://192.168.1.5:8080 when the editor is opened from another machine). Repeatable.
    #[arg(long = "rerun-cors", value_name = "ORIGIN")]
    rerun_cors: Vec<String>,
}

/// Options shared by every command that evaluates the likelihood.
#[derive(Args)]
struct ModelArgs {
    /// The map directory.
    #[arg(long)]
    map: PathBuf,
    /// Labels to drop from the observation (the "without snack" ablation). Repeatable.
    #[arg(long = "exclude-label", value_name = "LABEL")]
    exclude_labels: Vec<String>,
    /// α, slope of the vision likelihood σ(α(S − μ_S)).
    #[arg(long, default_value_t = vlgloc::likelihood::vision::DEFAULT_ALPHA)]
    alpha: f64,
    /// λ of the fusion log p = log p_vision + (1/λ) log p_scan.
    #[arg(long, default_value_t = vlgloc::likelihood::fusion::DEFAULT_LAMBDA)]
    lambda: f64,
    /// Visibility implementation for the simulated labels.
    #[arg(long, value_enum)]
    visibility: Option<VisibilityBackend>,
    /// Let walls (occupied cells farther than the margin from every footprint) occlude the cameras.
    #[arg(long, value_name = "MARGIN_M", num_args = 0..=1, default_missing_value = "0.3")]
    walls: Option<f64>,
}

#[derive(Args)]
struct LocalizeArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Detections JSON: {"cameras": [[labels of camera 0], ...]} in rig order.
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
    #[arg(long, value_enum)]
    mode: Option<Mode>,
    #[arg(long, default_value_t = DEFAULT_HYPOTHESES)]
    hypotheses: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Default: ties for vision (the paper's average of tied maxima), argmax for scan and fused.
    #[arg(long, value_enum)]
    estimator: Option<Estimator>,
    /// Write the likelihood heatmap (max over θ) as PNG.
    #[arg(long, value_name = "OUT.png")]
    heatmap: Option<PathBuf>,
    /// Heatmap cell size in metres.
    #[arg(long, default_value_t = localizer::DEFAULT_HEATMAP_CELL_M)]
    heatmap_cell: f64,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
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

/// Which recognizer, and its settings (flags override the environment).
#[derive(Args)]
struct RecognizerArgs {
    /// Recognizer backend. Default: openai when OPENAI_API_KEY (or --vlm-key-env's variable)
    /// or a --vlm-url is set, else ocr.
    #[arg(long, value_enum, env = "VLGLOC_RECOGNIZER")]
    backend: Option<BackendKind>,
    /// Base URL of an OpenAI-compatible endpoint (default OpenAI's; Ollama:
    /// http://localhost:11434/v1, vLLM: http://localhost:8000/v1).
    #[arg(long, env = "VLGLOC_VLM_URL")]
    vlm_url: Option<String>,
    /// Vision-language model.
    #[arg(long, env = "VLGLOC_VLM_MODEL", default_value = vlm::DEFAULT_MODEL)]
    vlm_model: String,
    /// Environment variable holding the API key (never pass the key itself on the command line).
    #[arg(long, env = "VLGLOC_VLM_KEY_ENV", default_value = vlm::DEFAULT_KEY_ENV)]
    vlm_key_env: String,
    /// Timeout per request attempt, seconds.
    #[arg(long, default_value_t = 60.0)]
    vlm_timeout: f64,
    /// Retries on 429, 5xx, timeouts and connection errors (exponential backoff, Retry-After honoured).
    #[arg(long, default_value_t = 3)]
    vlm_retries: u32,
    /// Requests in flight at once.
    #[arg(long, default_value_t = 3)]
    vlm_concurrency: usize,
    /// `detail` of the image parts.
    #[arg(long, value_enum)]
    vlm_detail: Option<vlm::Detail>,
    /// Downscale images whose longer side exceeds this many pixels (re-encoded as JPEG).
    #[arg(long, value_name = "PIXELS")]
    vlm_max_side: Option<u32>,
    /// JPEG quality of re-encoded images.
    #[arg(long, default_value_t = 85)]
    vlm_jpeg_quality: u8,
    /// Ask for structured output (a JSON schema of the labels): auto falls back when the server rejects it.
    #[arg(long, value_enum, default_value = "auto")]
    vlm_structured: vlm::Structured,
    /// Don't read or write the answer cache (also VLGLOC_NO_CACHE=1).
    #[arg(long, env = "VLGLOC_NO_CACHE", action = clap::ArgAction::SetTrue, value_parser = clap::builder::FalseyValueParser::new())]
    no_cache: bool,
    /// Answer cache directory (default $XDG_CACHE_HOME/vlgloc/vlm or ~/.cache/vlgloc/vlm).
    #[arg(long, env = "VLGLOC_CACHE_DIR")]
    cache_dir: Option<PathBuf>,
    /// Largest accepted image file, MiB.
    #[arg(long, default_value_t = 20.0)]
    max_image_mb: f64,
    /// The tesseract executable of the ocr backend.
    #[arg(long, env = "VLGLOC_TESSERACT", default_value = "tesseract")]
    tesseract: PathBuf,
}

impl RecognizerArgs {
    fn config(&self, replay: Option<PathBuf>) -> Result<RecognizerConfig> {
        let mut c = RecognizerConfig::default();
        let mut openai = vlm::OpenAiConfig {
            model: self.vlm_model.clone(),
            timeout: std::time::Duration::try_from_secs_f64(self.vlm_timeout)
                .ok()
                .filter(|d| !d.is_zero())
                .context("--vlm-timeout must be a positive number of seconds")?,
            retries: self.vlm_retries,
            max_concurrency: self.vlm_concurrency,
            detail: self.vlm_detail,
            max_side: self.vlm_max_side,
            jpeg_quality: self.vlm_jpeg_quality,
            structured: self.vlm_structured,
            ..Default::default()
        }
        .with_key_from_env(&self.vlm_key_env);
        if let Some(u) = &self.vlm_url {
            openai.base_url = u.clone();
        }
        c.backend = match self.backend {
            Some(b) => b,
            None if replay.is_some() => BackendKind::Replay,
            None if self.vlm_url.is_some() || openai.api_key.is_some() => BackendKind::Openai,
            None => BackendKind::Ocr,
        };
        c.openai = openai;
        c.ocr.tesseract = self.tesseract.clone();
        c.replay = replay;
        if !(self.max_image_mb.is_finite() && self.max_image_mb > 0.0) {
            bail!("--max-image-mb must be positive");
        }
        c.max_image_bytes = (self.max_image_mb * (1 << 20) as f64) as usize;
        c.cache_dir = if self.no_cache {
            None
        } else {
            self.cache_dir.clone().or(c.cache_dir)
        };
        Ok(c)
    }
}

#[derive(Args)]
struct RecognizeArgs {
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

#[derive(Args)]
struct ScoreArgs {
    #[command(flatten)]
    model: ModelArgs,
    #[arg(long)]
    detections: PathBuf,
    #[arg(long)]
    scan: Option<PathBuf>,
    /// CSV with header x,y,theta.
    #[arg(long)]
    poses: PathBuf,
}

fn main() {
    if let Err(e) = run(Cli::parse()) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Localize(args) => localize(args),
        Command::Score(args) => score(args),
        Command::Recognize(args) => recognize(args),
        Command::CheckMap {
            dir,
            json,
            agreement,
        } => {
            let map = MapDir::load(&dir)?;
            let report = vlgloc::map::check::check_map(&map);
            let agreement = match agreement {
                Some(n) => Some(measure_agreement(&map, n)?),
                None => None,
            };
            if json {
                let mut v = serde_json::to_value(&report)?;
                if let Some((a, frames)) = &agreement {
                    v["agreement"] = serde_json::json!({"result": a, "frames": frames});
                }
                println!("{}", serde_json::to_string_pretty(&v)?);
            } else {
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
            }
            Ok(())
        }
        Command::Serve(args) => serve(args),
        Command::DemoStore { out, seed } => {
            let params = vlgloc::sim::demo_store::DemoStoreParams {
                seed,
                ..Default::default()
            };
            vlgloc::sim::demo_store::regenerate(&out, &params)?;
            println!("wrote the demo store to {}", out.display());
            Ok(())
        }
        Command::Sim(args) => Ok(vlgloc::eval::cli::run_sim(&args)?),
        Command::Eval(args) => Ok(vlgloc::eval::cli::run_eval(&args)?),
        Command::Import(cmd) => Ok(vlgloc::eval::cli::run_import(&cmd)?),
        Command::Ablate(args) => Ok(vlgloc::eval::cli::run_ablate(&args)?),
        Command::EvalAll(args) => Ok(vlgloc::eval::cli::run_eval_all(&args)?),
    }
}

/// Table-vs-exact agreement, with the detections of the map's sample frames when it has some.
fn measure_agreement(map: &MapDir, poses: usize) -> Result<(localizer::Agreement, Vec<String>)> {
    let prepared = PreparedMap::new(map, &PrepareOptions::default())?;
    let mut frames: Vec<PathBuf> = std::fs::read_dir(map.dir.join("frames"))
        .map(|d| {
            d.filter_map(|e| e.ok())
                .map(|e| e.path())
                .filter(|p| p.join("detections.json").exists())
                .collect()
        })
        .unwrap_or_default();
    frames.sort();
    let detections = frames
        .iter()
        .map(|f| Detections::load(&f.join("detections.json")))
        .collect::<vlgloc::Result<Vec<_>>>()?;
    let names = frames
        .iter()
        .map(|f| {
            f.file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    Ok((
        localizer::table_agreement(&map.footprints, &prepared, &detections, poses, 1)?,
        names,
    ))
}

fn prepare(
    model: &ModelArgs,
    default_visibility: VisibilityBackend,
) -> Result<(MapDir, PreparedMap, VisibilityBackend)> {
    let map = MapDir::load(&model.map)?;
    let visibility = model.visibility.unwrap_or(default_visibility);
    let options = PrepareOptions {
        walls: model.walls.map(|margin_m| WallOcclusion { margin_m }),
        build_table: visibility == VisibilityBackend::Fast,
        ..Default::default()
    };
    let prepared = PreparedMap::new(&map, &options)
        .with_context(|| format!("preparing map {}", model.map.display()))?;
    Ok((map, prepared, visibility))
}

fn read_optional<T>(
    path: Option<&Path>,
    load: impl Fn(&Path) -> vlgloc::Result<T>,
) -> Result<Option<T>> {
    Ok(match path {
        Some(p) => Some(load(p)?),
        None => None,
    })
}

fn localize(args: LocalizeArgs) -> Result<()> {
    let (detections_path, scan_path, pose_path) = match &args.frame {
        Some(dir) => {
            if !dir.is_dir() {
                bail!("{}: not a frame directory", dir.display());
            }
            let existing = |f: &str| Some(dir.join(f)).filter(|p| p.exists());
            (
                existing("detections.json"),
                existing("scan.json"),
                existing("pose.json"),
            )
        }
        None => (args.detections.clone(), args.scan.clone(), None),
    };
    let mut detections = read_optional(detections_path.as_deref(), Detections::load)?;
    let scan = read_optional(scan_path.as_deref(), Scan::load)?;
    let ground_truth = read_optional(pose_path.as_deref(), load_pose_json)?;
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
    let (map, prepared, visibility) = prepare(&args.model, VisibilityBackend::Fast)?;
    let query = Query {
        detections,
        scan,
        mode: args.mode,
        hypotheses: args.hypotheses,
        seed: args.seed,
        exclude_labels: args.model.exclude_labels.clone(),
        estimator: args.estimator,
        alpha: args.model.alpha,
        lambda: args.model.lambda,
        visibility,
        heatmap_cell_m: args.heatmap.as_ref().map(|_| args.heatmap_cell),
        layers: args.rerun.is_some(),
        ..Default::default()
    };
    let result = localizer::localize(&map.footprints, &prepared, &query)?;
    if let Some(target) = &args.rerun {
        let t = std::time::Instant::now();
        let explanation = localizer::explain(&map.footprints, &prepared, &result, ground_truth);
        // The camera images: the ones recognized, else the frame's `<camera>.jpg`.
        let images = if args.images.is_empty() {
            map.rig
                .cameras
                .iter()
                .map(|c| {
                    let p = args.frame.as_ref()?.join(format!("{}.jpg", c.name));
                    std::fs::read(p).ok()
                })
                .collect()
        } else {
            args.images.iter().map(|p| std::fs::read(p).ok()).collect()
        };
        let recognizer = match &recognition {
            Some(r) => r.describe(),
            None => "detections file".to_string(),
        };
        let id = vlgloc::viz::new_recording_id("localize");
        let record = vlgloc::viz::LocalizationRecord {
            map: &map,
            query: &query,
            result: &result,
            explanation: &explanation,
            images,
            recognizer,
        };
        vlgloc::viz::record_localization(target, &id, &record)?;
        eprintln!(
            "recorded {id} in {:.0} ms (localization {:.0} ms, of which layers {:.1} ms)",
            t.elapsed().as_secs_f64() * 1e3,
            result.timings.total_ms,
            result.timings.layers_ms
        );
    }
    for (cam, names) in result.unmatched.iter().enumerate() {
        if !names.is_empty() {
            eprintln!(
                "warning: camera {cam} reported names that are not map labels: {}",
                names.join(", ")
            );
        }
    }
    if let (Some(path), Some(h)) = (&args.heatmap, &result.heatmap) {
        h.write_png(path)?;
    }
    if args.json {
        let mut v = localization_json(&result, &map, ground_truth, prepared.prepare_ms);
        if let Some(r) = &recognition {
            v["recognition"] = r.to_json();
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        if let Some(r) = &recognition {
            print_recognition(r);
        }
        print_localization(&result, &map, ground_truth);
    }
    Ok(())
}

/// Recognize the images of `paths` (rig order) against the map's labels.
fn run_recognizer(
    config: &RecognizerConfig,
    map: &MapDir,
    paths: &[PathBuf],
    exclude: &[String],
) -> Result<vlm::Recognition> {
    let images = paths
        .iter()
        .map(|p| CameraImage::load(p))
        .collect::<Result<Vec<_>, _>>()?;
    let request = RecognitionRequest::for_map(&map.footprints, &map.rig, images, exclude)?;
    if config.backend != BackendKind::Replay {
        request.check_image_count()?;
    }
    let recognizer = config.build()?;
    let r = vlm::recognize_blocking(recognizer.as_ref(), &request)?;
    for c in &r.cameras {
        for n in &c.notes {
            eprintln!("note: {}: {n}", c.camera);
        }
        for m in &c.corrections {
            eprintln!(
                "note: {}: read {:?} as label {:?} ({:?}, distance {})",
                c.camera, m.given, m.label, m.how, m.distance
            );
        }
    }
    Ok(r)
}

fn print_recognition(r: &vlm::Recognition) {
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

fn recognize(args: RecognizeArgs) -> Result<()> {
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

fn serve(args: ServeArgs) -> Result<()> {
    let bundled = Path::new(env!("CARGO_MANIFEST_DIR"));
    let maps = args.maps.unwrap_or_else(|| {
        let here = PathBuf::from("maps");
        if here.is_dir() {
            here
        } else {
            bundled.join("maps")
        }
    });
    if !maps.is_dir() {
        bail!("{}: no such maps directory", maps.display());
    }
    let web = args.web.or_else(|| {
        [PathBuf::from("web/dist"), bundled.join("web/dist")]
            .into_iter()
            .find(|p| p.join("index.html").exists())
    });
    let mut config = vlgloc::server::ServerConfig::new(maps, args.addr);
    config.web_dir = web;
    config.edit_token = args.edit_token.filter(|t| !t.is_empty());
    config.max_queue = args.max_queue;
    config.rerun = args.rerun;
    config.rerun_web.grpc_port = args.rerun_grpc_port;
    config.rerun_web.web_port = args.rerun_web_port;
    config.rerun_web.cors_origins = args.rerun_cors;
    let runtime = tokio::runtime::Runtime::new()?;
    runtime.block_on(vlgloc::server::serve(config))
}

fn load_pose_json(path: &Path) -> vlgloc::Result<vlgloc::Pose2> {
    let text = std::fs::read_to_string(path).map_err(|e| vlgloc::Error::io(path, e))?;
    serde_json::from_str(&text)
        .map_err(|e| vlgloc::Error::format(path.display().to_string(), e.to_string()))
}

/// The objective's maximum: S_max for vision (its estimator ties on S), else the maximum
/// log-likelihood.
fn headline_score(r: &Localization) -> f64 {
    match (r.mode, r.max_score) {
        (Mode::Vision, Some(s)) => s as f64,
        _ => r.estimate.max_log_likelihood,
    }
}

fn localization_json(
    r: &Localization,
    map: &MapDir,
    gt: Option<vlgloc::Pose2>,
    prepare_ms: f64,
) -> serde_json::Value {
    let p = r.pose();
    let mut v = serde_json::json!({
        "x": p.x, "y": p.y, "theta": p.theta,
        "score": headline_score(r),
        "ties": r.estimate.ties,
        "mode": r.mode,
        "map": map.name(),
        "prepare_ms": prepare_ms,
    });
    let details = serde_json::to_value(r).expect("serialisable");
    v.as_object_mut()
        .unwrap()
        .extend(details.as_object().unwrap().clone());
    if let Some(gt) = gt {
        v["ground_truth"] = serde_json::json!(gt);
        v["error_m"] = serde_json::json!(p.distance_m(&gt));
        v["error_rad"] = serde_json::json!(vlgloc::geometry::wrap_angle(p.theta - gt.theta).abs());
    }
    v
}

fn print_localization(r: &Localization, map: &MapDir, gt: Option<vlgloc::Pose2>) {
    let p = r.pose();
    let e = &r.estimate;
    println!(
        "map {} · mode {} · {} hypotheses · seed {} · estimator {}",
        map.name(),
        r.mode,
        r.hypotheses,
        r.seed,
        e.estimator
    );
    println!(
        "estimate: x {:.3} m, y {:.3} m, θ {:.3} rad ({:.1}°)",
        p.x,
        p.y,
        p.theta,
        p.theta.to_degrees()
    );
    match (r.max_score, r.mean_score) {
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
    if e.modes.len() > 1 {
        let modes: Vec<String> = e
            .modes
            .iter()
            .map(|m| {
                format!(
                    "({:.2}, {:.2}, {:.2}) {:.0}%",
                    m.pose.x,
                    m.pose.y,
                    m.pose.theta,
                    100.0 * m.weight
                )
            })
            .collect();
        println!("modes among the best hypotheses: {}", modes.join("; "));
    }
    if let Some(gt) = gt {
        println!(
            "ground truth: x {:.3}, y {:.3}, θ {:.3} → error {:.3} m, {:.3} rad",
            gt.x,
            gt.y,
            gt.theta,
            p.distance_m(&gt),
            vlgloc::geometry::wrap_angle(p.theta - gt.theta).abs()
        );
    }
    for (i, cam) in map.rig.cameras.iter().enumerate() {
        let list = |v: Option<&Vec<String>>| {
            v.filter(|v| !v.is_empty())
                .map(|v| v.join(", "))
                .unwrap_or_else(|| "—".into())
        };
        println!(
            "camera {i} {:<6} recognized: {} | unmatched: {} | map predicts at estimate: {}",
            cam.name,
            list(r.recognized.get(i)),
            list(r.unmatched.get(i)),
            list(r.simulated_at_estimate.get(i))
        );
    }
    println!(
        "time: {:.0} ms (sampling {:.0}, vision {:.0}, scan {:.0}, estimate {:.0}, heatmap {:.0})",
        r.timings.total_ms,
        r.timings.sample_ms,
        r.timings.vision_ms,
        r.timings.scan_ms,
        r.timings.estimate_ms,
        r.timings.heatmap_ms
    );
}

fn score(args: ScoreArgs) -> Result<()> {
    let detections = Detections::load(&args.detections)?;
    let scan = read_optional(args.scan.as_deref(), Scan::load)?;
    let poses = vlgloc::poses_csv::load_poses_csv(&args.poses)?;
    // The reference implementation by default: this command is the check that scores are right.
    let (map, prepared, visibility) = prepare(&args.model, VisibilityBackend::Exact)?;
    let query = Query {
        exclude_labels: args.model.exclude_labels.clone(),
        alpha: args.model.alpha,
        lambda: args.model.lambda,
        visibility,
        ..Default::default()
    };
    let rows = localizer::score_poses(
        &map.footprints,
        &prepared,
        &detections,
        scan.as_ref(),
        &poses,
        &query,
    )?;
    let cams: Vec<String> = (0..prepared.rays.cameras.len())
        .map(|i| format!("cam{i}"))
        .collect();
    println!(
        "x,y,theta,S,vision_log_likelihood,scan_log_likelihood,{}",
        cams.join(",")
    );
    for r in rows {
        let scan_ll = r
            .scan_log_likelihood
            .map(|v| format!("{v:.6}"))
            .unwrap_or_default();
        let sims: Vec<String> = r
            .simulated
            .iter()
            .map(|l| csv_field(&l.join("|")))
            .collect();
        println!(
            "{},{},{},{},{:.6},{},{}",
            r.pose.x,
            r.pose.y,
            r.pose.theta,
            r.score,
            r.vision_log_likelihood,
            scan_ll,
            sims.join(",")
        );
    }
    Ok(())
}

/// Quote a CSV field when it needs it (labels may contain commas or quotes).
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}
