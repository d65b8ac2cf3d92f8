//! `vlgloc eval`: MCL, CBGL, VLG-Loc VO and VS (and VO-ext, VS-ext with the detections'
//! extents) on a dataset; writes the paper's table and plots.

use super::choice::choice;
use super::progress::progress_bar;
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug, Clone)]
pub struct EvalArgs {
    /// The dataset directory (from `vlgloc sim`, `vlgloc import carmen` or `import rosbag`).
    #[arg(long)]
    pub dataset: PathBuf,
    /// Methods, comma-separated.
    #[arg(
        long,
        value_parser = choice::<vlgloc::eval::run::Method>(),
        value_delimiter = ',',
        default_value = "mcl,cbgl,vo,vs"
    )]
    pub methods: Vec<vlgloc::eval::run::Method>,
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
    /// What excluding a label does to its footprints: unlabel (they still block the
    /// cameras) or remove (rays pass through them).
    #[arg(long, value_parser = choice::<vlgloc::localizer::ExcludeMode>(), default_value = "unlabel")]
    pub exclude_mode: vlgloc::localizer::ExcludeMode,
    /// Log every frame's vision localization (recognized, predicted at the estimate and at
    /// the ground truth) to this JSON-lines file, for `vlgloc advise --log`.
    #[arg(long, value_name = "FILE")]
    pub log: Option<PathBuf>,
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
    pub rerun: Option<vlgloc::viz::RerunTarget>,
    /// The extent likelihood of vo-ext and vs-ext (the other methods ignore extents).
    #[command(flatten)]
    pub extent: super::model::ExtentArgs,
    /// The tracking methods (track-vo, track-vs, track-mcl, …) start around the first
    /// frame's ground truth with nav2's initial covariance, not from the global hypotheses.
    #[arg(long)]
    pub track_from_truth: bool,
    #[command(flatten)]
    pub search: super::model::SearchArgs,
}

impl EvalArgs {
    pub fn settings(&self) -> vlgloc::eval::run::EvalSettings {
        vlgloc::eval::run::EvalSettings {
            hypotheses: self.hypotheses,
            seed: self.seed,
            frames: self.frames,
            cbgl: vlgloc::baselines::cbgl::CbglParams {
                dl: self.cbgl_dl,
                da: self.cbgl_da,
                k: self.cbgl_k,
                ..Default::default()
            },
            table_cell_m: self.table_cell,
            extent: self.extent.params(),
            tracking_from_truth: self.track_from_truth,
            search: self.search.search,
            ..Default::default()
        }
    }
}

pub fn run(args: &EvalArgs) -> anyhow::Result<()> {
    let ds = vlgloc::dataset::format::Dataset::load(&args.dataset)?;
    let settings = args.settings();
    let evaluator = vlgloc::eval::run::Evaluator::new(&ds, settings.clone(), &args.methods)?;
    let n = vlgloc::eval::run::select_frames(ds.frames.len(), settings.frames).len();
    let bar = progress_bar(n as u64, ds.name());
    let log = args.log.as_ref().map(|p| {
        vlgloc::advisor::LocalizationLog::new(p, vlgloc::advisor::log::DEFAULT_MAX_LOG_BYTES)
    });
    let options = vlgloc::eval::run::RunOptions {
        exclude_labels: args.exclude_labels.clone(),
        exclude_mode: args.exclude_mode,
        log: log.as_ref(),
    };
    let report = evaluator.run_with(&args.methods, &options, &|done, _| {
        bar.set_position(done as u64)
    })?;
    bar.finish_and_clear();
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.dataset.join("eval"));
    vlgloc::eval::report::write_report(&report, &out)?;
    if let Some(target) = &args.rerun {
        let id = vlgloc::viz::new_recording_id("eval");
        vlgloc::viz::record_eval(target, &id, &evaluator.map, &report)
            .map_err(|e| vlgloc::Error::invalid(e.to_string()))?;
        eprintln!("recorded {id}");
    }
    print!("{}", vlgloc::eval::report::report_markdown(&report));
    println!(
        "\nprepared in {:.1} s, evaluated in {:.1} s; wrote {}",
        report.prepare_ms / 1e3,
        report.elapsed_ms / 1e3,
        out.display()
    );
    Ok(())
}
