//! `vlgloc advise`: where on a map VLG-Loc will be lost, and which label edits fix it.

use super::choice::choice;
use super::progress::progress_bar;
use anyhow::{Context, Result, bail};
use clap::Args;
use std::path::PathBuf;
use vlgloc::advisor::{self, AdviseOptions, ConfusionModel, FootprintSignatures, GridOptions};
use vlgloc::geometry::Pose2f;
use vlgloc::localizer::{PrepareOptions, PreparedMap, VisibilityBackend};
use vlgloc::map::MapDir;
use vlgloc::visibility::scene::WallOcclusion;

#[derive(Args)]
pub struct AdviseArgs {
    #[command(flatten)]
    prepared_cache: super::prepared_cache::PreparedCacheArgs,
    /// The map directory (default with --dataset: the dataset's map).
    #[arg(long, required_unless_present = "dataset")]
    map: Option<PathBuf>,
    /// A confusion file (JSON; see src/advisor/confusion.rs).
    #[arg(long, conflicts_with_all = ["log", "dataset"])]
    confusion: Option<PathBuf>,
    /// A localization log (JSON lines, from `vlgloc serve --log-localizations` or
    /// `vlgloc eval --log`): the confusion model is measured from it.
    #[arg(long, conflicts_with = "dataset")]
    log: Option<PathBuf>,
    /// A simulated dataset: its perception settings are the confusion model, its frames'
    /// ground truths are also predicted (see --frames).
    #[arg(long)]
    dataset: Option<PathBuf>,
    /// With --dataset: predict at this many of its frames, evenly spaced as `vlgloc eval
    /// --frames` picks them (default: all).
    #[arg(long, requires = "dataset")]
    frames: Option<usize>,
    /// Labels dropped from recognition (their footprints stay, unlabeled). Repeatable.
    #[arg(long = "exclude-label", value_name = "LABEL")]
    exclude_labels: Vec<String>,
    /// Grid spacing in metres (default 0.25, coarser on maps of more than 200 m²).
    #[arg(long)]
    grid_step: Option<f64>,
    /// Headings per grid position (default 16, 8 on maps of more than 200 m²).
    #[arg(long)]
    headings: Option<usize>,
    /// Hypotheses standing for the localizer's (default 4,000 per m², 100,000–1,000,000).
    #[arg(long)]
    population: Option<usize>,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Draws of the confusion model per pose.
    #[arg(long, default_value_t = advisor::advise::DEFAULT_SAMPLES)]
    samples: usize,
    /// Suggestions listed (0: none).
    #[arg(long, default_value_t = advisor::advise::DEFAULT_SUGGESTIONS)]
    suggestions: usize,
    /// Print the advice as one JSON object.
    #[arg(long)]
    json: bool,
    /// Write the localizability layer (expected error per position) as PNG.
    #[arg(long, value_name = "OUT.png")]
    heatmap: Option<PathBuf>,
    /// Write the confusion model used as JSON (a confusion file).
    #[arg(long, value_name = "FILE")]
    model_out: Option<PathBuf>,
    /// Perform suggestion RANK's relabels on a copy of the map in --out.
    #[arg(long, value_name = "RANK", requires = "out")]
    apply: Option<usize>,
    /// The map directory --apply writes (copied from the map when it does not exist).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Visibility implementation.
    #[arg(long, value_parser = choice::<VisibilityBackend>(), default_value = "fast")]
    visibility: VisibilityBackend,
    /// Let walls (occupied cells farther than the margin from every footprint) occlude the cameras.
    #[arg(long, value_name = "MARGIN_M", num_args = 0..=1, default_missing_value = "0.3")]
    walls: Option<f64>,
    /// Record the advice for the Rerun viewer (the map, the localizability layer, the
    /// suggestions): save:FILE.rrd, or connect[:URL] to a running viewer.
    #[arg(long, value_name = "TARGET")]
    rerun: Option<vlgloc::viz::RerunTarget>,
}

pub fn run(args: &AdviseArgs) -> Result<()> {
    let ds = args
        .dataset
        .as_deref()
        .map(vlgloc::dataset::format::Dataset::load)
        .transpose()?;
    let map_dir = match (&args.map, &ds) {
        (Some(m), _) => m.clone(),
        (None, Some(d)) => d.require_map()?,
        (None, None) => bail!("give --map (or --dataset)"),
    };
    let map = MapDir::load(&map_dir)?;
    let labels = map.footprints.labels();
    let model: Option<ConfusionModel> = match (&args.confusion, &args.log, &ds) {
        (Some(path), _, _) => Some(ConfusionModel::load(path)?),
        (None, Some(path), _) => {
            let log = advisor::log::read_log(path)?;
            if log.skipped > 0 {
                eprintln!(
                    "warning: {}: {} line(s) skipped (not a localization record)",
                    path.display(),
                    log.skipped
                );
            }
            Some(advisor::evidence::from_records(&log.records, &labels))
        }
        (None, None, Some(d)) => Some(ConfusionModel::from_dataset(&d.info, &labels)?),
        (None, None, None) => None,
    };
    let probes: Vec<Pose2f> = match &ds {
        Some(d) => vlgloc::eval::run::select_frames(d.frames.len(), args.frames)
            .into_iter()
            .filter_map(|i| d.frames[i].ground_truth.map(Pose2f::from))
            .collect(),
        None => vec![],
    };
    let options = PrepareOptions {
        walls: args.walls.map(|margin_m| WallOcclusion { margin_m }),
        build_table: args.visibility == VisibilityBackend::Fast,
        ..Default::default()
    };
    let (prepared, _) = args.prepared_cache.prepare(&map, &options, &[])?;
    let grid = GridOptions {
        step_m: args.grid_step,
        headings: args.headings,
        population: args.population,
        seed: args.seed,
    };
    let sigs = FootprintSignatures::build(
        &prepared,
        prepared.visibility(args.visibility),
        &grid,
        &probes,
    )?;
    let bar = progress_bar(0, "advise");
    bar.set_message("suggestions");
    let advice = advisor::advise(
        &map.footprints,
        &sigs,
        model.as_ref(),
        &AdviseOptions {
            grid,
            samples: args.samples,
            exclude_labels: args.exclude_labels.clone(),
            suggestions: args.suggestions,
        },
        &vlgloc::limits::Cancel::never(),
    )?;
    bar.finish_and_clear();
    if args.heatmap.is_some() || args.rerun.is_some() {
        let png = advisor::render::to_png(&sigs.grid, &advice.localizability.values)?;
        if let Some(path) = &args.heatmap {
            vlgloc::files::write_atomic(path, &png)?;
        }
        if let Some(target) = &args.rerun {
            let id = vlgloc::viz::new_recording_id("advise");
            vlgloc::viz::record_advice(target, &id, &map, &advice, png)?;
            eprintln!("recorded {id}");
        }
    }
    if let (Some(path), Some(m)) = (&args.model_out, &advice.confusion) {
        let text = serde_json::to_string_pretty(m)? + "\n";
        vlgloc::files::write_atomic(path, text.as_bytes())?;
    }
    if let Some(rank) = args.apply {
        apply(&map, &advice, rank, args.out.as_deref().expect("required"))?;
    }
    if args.json {
        println!("{}", serde_json::to_string(&advice)?);
    } else {
        print_advice(&map, &advice, &prepared, &sigs);
    }
    Ok(())
}

/// Suggestion `rank`'s relabels on a copy of the map in `out`.
fn apply(map: &MapDir, advice: &advisor::Advice, rank: usize, out: &std::path::Path) -> Result<()> {
    let s = advice
        .suggestions
        .iter()
        .find(|s| s.rank == rank)
        .with_context(|| {
            format!(
                "--apply {rank}: there are {} suggestions",
                advice.suggestions.len()
            )
        })?;
    if s.relabel.is_empty() {
        bail!(
            "--apply {rank}: suggestion {rank} ({}) changes no footprint; it drops {} from recognition: use --exclude-label",
            s.kind,
            s.exclude_labels.join(", ")
        );
    }
    if !out.exists() {
        copy_map_dir(&map.dir, out)?;
    }
    let mut footprints = map.footprints.clone();
    s.edit.apply_to(&mut footprints)?;
    vlgloc::map::geojson::save_footprints(
        &footprints,
        &out.join(vlgloc::map::dir::FOOTPRINTS_FILE),
    )?;
    eprintln!(
        "applied suggestion {rank} ({}: {} footprint(s)) to {}",
        s.kind,
        s.relabel.len(),
        out.display()
    );
    Ok(())
}

/// The map's files (not its history or frames).
fn copy_map_dir(from: &std::path::Path, to: &std::path::Path) -> Result<()> {
    std::fs::create_dir_all(to).with_context(|| format!("creating {}", to.display()))?;
    for e in std::fs::read_dir(from).with_context(|| format!("reading {}", from.display()))? {
        let e = e?;
        if e.path().is_file() {
            std::fs::copy(e.path(), to.join(e.file_name()))
                .with_context(|| format!("copying {}", e.path().display()))?;
        }
    }
    Ok(())
}

fn pct(x: f64) -> String {
    format!("{:.0}%", 100.0 * x)
}

/// The advice as text: what the map is worth now, what the recognizer confuses, the
/// suggestions, and what each step cost.
fn print_advice(
    map: &MapDir,
    a: &advisor::Advice,
    prepared: &PreparedMap,
    sigs: &FootprintSignatures,
) {
    print_assessment(map, a);
    print_confusions(a);
    print_suggestions(a);
    let st = &a.stats;
    println!(
        "\ntime: map prepared {:.1} s, signatures {:.2} s ({} distinct), assessment {:.2} s ({} label groups, {} draws), suggestions {:.1} s ({} candidates)",
        prepared.prepare_ms / 1e3,
        sigs.build_ms / 1e3,
        st.signatures,
        st.assess_ms / 1e3,
        st.label_groups,
        st.distinct_draws,
        st.suggest_ms / 1e3,
        st.candidates
    );
}

/// The map as it is: the grid and model assessed, the coverage and expected error under
/// the model, with perfect detections and at the dataset's frames.
fn print_assessment(map: &MapDir, a: &advisor::Advice) {
    let st = &a.stats;
    println!(
        "map {} · model: {} · grid {} m × {} headings ({} poses), population {}",
        map.name(),
        a.model,
        a.grid.step_m,
        a.grid.headings,
        st.grid_poses,
        st.population
    );
    if !a.exclude_labels.is_empty() {
        println!(
            "dropped from recognition (unlabel): {}",
            a.exclude_labels.join(", ")
        );
    }
    println!(
        "coverage {} (expected error ≤ {} m) · mean expected error {:.2} m / {:.2} rad",
        pct(a.coverage),
        a.covered_m,
        a.mean_expected_error_m,
        a.mean_expected_error_rad
    );
    println!(
        "perfect detections: coverage {}, mean error {:.2} m; {} of the poses have a multimodal tie set",
        pct(a.summary.perfect_coverage),
        a.summary.mean_perfect_error_m,
        pct(a.summary.multimodal_share)
    );
    if let Some(p) = &a.probes {
        println!(
            "at the {} dataset frames: mean expected error {:.2} m (perfect detections {:.2} m), coverage {}",
            p.poses,
            p.mean_expected_error_m,
            p.mean_perfect_error_m,
            pct(p.coverage)
        );
    }
}

/// What the recognizer reports in place of what it sees: the commonest confusions, and the
/// labels reported for several others (over-abstract).
fn print_confusions(a: &advisor::Advice) {
    if let Some(m) = &a.confusion {
        let pairs: Vec<String> = m
            .pairs()
            .iter()
            .take(6)
            .map(|(s, r, p)| format!("{s} → {r} {}", pct(*p)))
            .collect();
        if !pairs.is_empty() {
            println!("reported as: {}", pairs.join(", "));
        }
    }
    for l in a.labels.iter().filter(|l| l.over_abstract) {
        let from: Vec<String> = l
            .reported_for
            .iter()
            .map(|(s, p)| format!("{s} {}", pct(*p)))
            .collect();
        println!(
            "over-abstract: `{}` ({} footprint(s)) is reported for {}{}",
            l.label,
            l.footprints,
            from.join(", "),
            l.precision
                .map(|p| format!("; its reports are right {}", pct(p)))
                .unwrap_or_default()
        );
    }
}

/// The ranked edits, each with its predicted effect and the sentence that explains it.
fn print_suggestions(a: &advisor::Advice) {
    if a.suggestions.is_empty() {
        println!("\nno edit among {} candidates helps", a.stats.candidates);
    } else {
        println!("\nsuggestions ({}):", a.search);
    }
    for s in &a.suggestions {
        println!(
            "{:>2}. {:<10} {:<28} coverage {} → {}, error {:.2} → {:.2} m ({:+.3} m per footprint){}",
            s.rank,
            s.kind,
            s.labels.join(" / "),
            pct(a.coverage),
            pct(s.coverage_after),
            a.mean_expected_error_m,
            s.mean_expected_error_m_after,
            -s.gain_per_footprint_m,
            if s.speculative { ", speculative" } else { "" }
        );
        if let Some(p) = &s.probes_after {
            println!(
                "    at the dataset frames: {:.2} → {:.2} m",
                a.probes.map_or(f64::NAN, |b| b.mean_expected_error_m),
                p.mean_expected_error_m
            );
        }
        println!("    {}", s.sentence);
    }
}
