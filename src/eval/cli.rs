//! Arguments and drivers of the evaluation subcommands (`sim`, `eval`, `import`, `ablate`,
//! `eval-all`). They live in the library so the binary only dispatches; they print progress
//! and summaries, and return [`crate::Error`]s that name the file, line or field.

use crate::Result;
use crate::sim::simulate::{SimParams, simulate};
use crate::sim::worlds::Env;
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug, Clone)]
pub struct SimArgs {
    /// The environment.
    #[arg(long, value_enum)]
    pub env: Env,
    /// Output dataset directory (created; existing files are replaced).
    #[arg(long)]
    pub out: PathBuf,
    /// Frames along the trajectory (one every 1–2 s).
    #[arg(long, default_value_t = 200)]
    pub frames: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Layout seed of the irregular worlds (default: the environment's fixed layout).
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
    /// Exact footprint annotations (no offset, inflation, simplification or missing labels).
    #[arg(long)]
    pub exact_annotations: bool,
    /// Unmapped people around the robot per frame (default: 2 in the stores, else 0).
    #[arg(long)]
    pub people: Option<usize>,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

impl SimArgs {
    pub fn params(&self) -> SimParams {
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
            p.perception = Some(crate::sim::perception::PerceptionModel::perfect());
        }
        if self.exact_annotations {
            p.annotation = crate::sim::worlds::AnnotationNoise::none();
        }
        p
    }
}

pub fn run_sim(args: &SimArgs) -> Result<()> {
    let s = simulate(&args.params(), &args.out, None)?;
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

/// A progress bar over frames on stderr (hidden when stderr is not a terminal).
pub fn progress_bar(total: u64, what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(total);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{prefix:>14} [{bar:30}] {pos}/{len} frames, {elapsed} (eta {eta})",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    bar.set_prefix(what.to_string());
    bar
}

#[derive(Args, Debug, Clone)]
pub struct EvalArgs {
    /// The dataset directory (from `vlgloc sim` or `vlgloc import carmen`).
    #[arg(long)]
    pub dataset: PathBuf,
    /// Methods, comma-separated.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "mcl,cbgl,vo,vs"
    )]
    pub methods: Vec<crate::eval::run::Method>,
    /// Hypotheses per frame (shared by MCL, VO and VS).
    #[arg(long, default_value_t = 200_000)]
    pub hypotheses: usize,
    /// Seed; frame i uses seed + i.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Evaluate this many frames, evenly spaced (default: all).
    #[arg(long)]
    pub frames: Option<usize>,
    /// Labels removed from the detections (the "without snack" ablation). Repeatable.
    #[arg(long = "exclude-label", value_name = "LABEL")]
    pub exclude_labels: Vec<String>,
    /// Output directory (default: DATASET/eval).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// CBGL positions per m² of free space.
    #[arg(long, default_value_t = 15.0)]
    pub cbgl_dl: f64,
    /// CBGL orientations per position.
    #[arg(long, default_value_t = 32)]
    pub cbgl_da: usize,
    /// CBGL hypotheses refined by ICP.
    #[arg(long, default_value_t = 10)]
    pub cbgl_k: usize,
    /// Visibility table cell size in metres (default: from the free area).
    #[arg(long)]
    pub table_cell: Option<f64>,
    /// Record the run for the Rerun viewer (timeline `frame`: estimates and errors per
    /// method): save:FILE.rrd or connect[:URL].
    #[arg(long, value_name = "TARGET")]
    pub rerun: Option<crate::viz::RerunTarget>,
}

impl EvalArgs {
    pub fn settings(&self) -> crate::eval::run::EvalSettings {
        crate::eval::run::EvalSettings {
            hypotheses: self.hypotheses,
            seed: self.seed,
            frames: self.frames,
            cbgl: crate::mcl::cbgl::CbglParams {
                dl: self.cbgl_dl,
                da: self.cbgl_da,
                k: self.cbgl_k,
                ..Default::default()
            },
            table_cell_m: self.table_cell,
            ..Default::default()
        }
    }
}

pub fn run_eval(args: &EvalArgs) -> Result<()> {
    let ds = crate::eval::dataset::Dataset::load(&args.dataset)?;
    let settings = args.settings();
    let evaluator = crate::eval::run::Evaluator::new(&ds, settings.clone(), &args.methods)?;
    let n = crate::eval::run::select_frames(ds.frames.len(), settings.frames).len();
    let bar = progress_bar(n as u64, ds.name());
    let report = evaluator.run(&args.methods, &args.exclude_labels, &|done, _| {
        bar.set_position(done as u64)
    })?;
    bar.finish_and_clear();
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.dataset.join("eval"));
    crate::eval::report::write_report(&report, &out)?;
    if let Some(target) = &args.rerun {
        let id = crate::viz::new_recording_id("eval");
        crate::viz::record_eval(target, &id, &evaluator.map, &report)
            .map_err(|e| crate::Error::invalid(e.to_string()))?;
        eprintln!("recorded {id}");
    }
    print!("{}", crate::eval::report::report_markdown(&report));
    println!(
        "\nprepared in {:.1} s, evaluated in {:.1} s; wrote {}",
        report.prepare_ms / 1e3,
        report.elapsed_ms / 1e3,
        out.display()
    );
    Ok(())
}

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

pub fn run_import(cmd: &ImportCommand) -> Result<()> {
    match cmd {
        ImportCommand::Carmen(a) => {
            let p = crate::map::carmen::ImportParams {
                fov_deg: a.fov_deg,
                range_max_m: a.range_max,
                resolution_m: a.resolution,
                stride: a.stride,
                ..Default::default()
            };
            let s = crate::map::carmen::import(&a.log, &a.out, &p)?;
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

#[derive(Args, Debug, Clone)]
pub struct AblateArgs {
    /// The dataset directory.
    #[arg(long)]
    pub dataset: PathBuf,
    /// The method rerun without each label (vo in the paper's experiment, or vs).
    #[arg(long, value_enum, default_value = "vo")]
    pub method: crate::eval::run::Method,
    #[arg(long, default_value_t = 200_000)]
    pub hypotheses: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Evaluate this many frames, evenly spaced (default: all).
    #[arg(long)]
    pub frames: Option<usize>,
    /// Output directory (default: DATASET/ablation).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn run_ablate(args: &AblateArgs) -> Result<()> {
    let ds = crate::eval::dataset::Dataset::load(&args.dataset)?;
    let settings = crate::eval::run::EvalSettings {
        hypotheses: args.hypotheses,
        seed: args.seed,
        frames: args.frames,
        ..Default::default()
    };
    let bar = progress_bar(0, ds.name());
    let report = crate::eval::ablate::ablate(&ds, &settings, args.method, &|done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64)
    })?;
    bar.finish_and_clear();
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.dataset.join("ablation"));
    std::fs::create_dir_all(&out).map_err(|e| crate::Error::io(&out, e))?;
    let md = crate::eval::ablate::ablation_markdown(&report);
    crate::map::write_atomic(&out.join("ablation.md"), md.as_bytes())?;
    crate::map::write_atomic(
        &out.join("ablation.csv"),
        crate::eval::ablate::ablation_csv(&report).as_bytes(),
    )?;
    println!(
        "{}: {} without each label in turn, {} frames, {} hypotheses (most helpful removal first):\n",
        report.title,
        report.method.title(),
        report.frames_used,
        settings.hypotheses
    );
    print!("{md}");
    println!(
        "\n{:.1} s; wrote {}",
        report.elapsed_ms / 1e3,
        out.display()
    );
    Ok(())
}

#[derive(Args, Debug, Clone)]
pub struct EvalAllArgs {
    /// The results file; figures go to a folder of the same name beside it.
    #[arg(long, default_value = "docs/results.md")]
    pub out: PathBuf,
    /// Working directory for the datasets and per-dataset outputs.
    #[arg(long, default_value = "target/eval-all")]
    pub work: PathBuf,
    /// Frames simulated per world.
    #[arg(long, default_value_t = 200)]
    pub sim_frames: usize,
    /// Frames evaluated per dataset (evenly spaced).
    #[arg(long, default_value_t = 30)]
    pub frames: usize,
    #[arg(long, default_value_t = 1_000_000)]
    pub hypotheses: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Directory with intel.log.gz and csail.log.gz (default: ../shared/data/radish of the
    /// source tree); skipped when absent.
    #[arg(long)]
    pub carmen_dir: Option<PathBuf>,
}

pub fn run_eval_all(args: &EvalAllArgs) -> Result<()> {
    let carmen_dir = args.carmen_dir.clone().or_else(|| {
        Some(PathBuf::from(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../shared/data/radish"
        )))
    });
    let mut command = format!(
        "vlgloc eval-all --frames {} --hypotheses {} --seed {}",
        args.frames, args.hypotheses, args.seed
    );
    if args.sim_frames != 200 {
        command.push_str(&format!(" --sim-frames {}", args.sim_frames));
    }
    let opts = crate::eval::all::EvalAllOptions {
        out: args.out.clone(),
        work: args.work.clone(),
        sim_frames: args.sim_frames,
        frames: args.frames,
        hypotheses: args.hypotheses,
        seed: args.seed,
        carmen_dir,
        sweep: vec![0.0, 0.3, 0.6, 0.9],
        command,
    };
    let bar = progress_bar(0, "");
    let t0 = std::time::Instant::now();
    let current = std::sync::Mutex::new((String::new(), std::time::Instant::now()));
    // Without a terminal the bar is hidden: say when each step ends instead.
    let finish_step = |name: &str, since: std::time::Instant| {
        let line = format!("{name}: {:.0} s", since.elapsed().as_secs_f64());
        if bar.is_hidden() {
            eprintln!("{line}");
        } else {
            bar.println(line);
        }
    };
    crate::eval::all::eval_all(&opts, &|step, done, total| {
        let mut c = current.lock().expect("lock");
        if c.0 != step {
            if !c.0.is_empty() {
                finish_step(&c.0, c.1);
            }
            *c = (step.to_string(), std::time::Instant::now());
            bar.reset();
            bar.set_prefix(step.to_string());
        }
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })?;
    let c = current.lock().expect("lock");
    if !c.0.is_empty() {
        finish_step(&c.0, c.1);
    }
    bar.finish_and_clear();
    println!(
        "wrote {} in {:.1} min",
        args.out.display(),
        t0.elapsed().as_secs_f64() / 60.0
    );
    Ok(())
}
