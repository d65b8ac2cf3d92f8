//! `vlgloc ablate`: remove each label in turn, rerun VO, and rank the labels.

use super::choice::choice;
use super::progress::progress_bar;
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug, Clone)]
pub struct AblateArgs {
    /// The dataset directory.
    #[arg(long)]
    pub dataset: PathBuf,
    /// The method rerun without each label (vo in the paper's experiment, or vs).
    #[arg(long, value_parser = choice::<vlgloc::eval::run::Method>(), default_value = "vo")]
    pub method: vlgloc::eval::run::Method,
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

pub fn run(args: &AblateArgs) -> anyhow::Result<()> {
    let ds = vlgloc::dataset::format::Dataset::load(&args.dataset)?;
    let settings = vlgloc::eval::run::EvalSettings {
        hypotheses: args.hypotheses,
        seed: args.seed,
        frames: args.frames,
        ..Default::default()
    };
    let bar = progress_bar(0, ds.name());
    let report = vlgloc::eval::ablate::ablate(&ds, &settings, args.method, &|done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64)
    })?;
    bar.finish_and_clear();
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.dataset.join("ablation"));
    std::fs::create_dir_all(&out).map_err(|e| vlgloc::Error::io(&out, e))?;
    let md = vlgloc::eval::ablate::ablation_markdown(&report);
    vlgloc::files::write_atomic(&out.join("ablation.md"), md.as_bytes())?;
    vlgloc::files::write_atomic(
        &out.join("ablation.csv"),
        vlgloc::eval::ablate::ablation_csv(&report).as_bytes(),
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
