//! `vlgloc eval-all --env supermarket`: a world beyond the paper's six, in a section of its
//! own ([`blocks::SUPERMARKET`]): the world simulated with the seeds of `eval-all`, the
//! paper's methods and the answers on it, with the same settings, its map and error CDFs.
//! Only that section of the results file is rewritten; the paper's tables never include
//! the world, so they stay as they are.

use crate::eval::plot::dataset_overview;
use crate::eval::report::{cdf_figures, median_table, paper_table, write_report};
use crate::eval::results::blocks::{self, Block};
use crate::eval::results::links::Links;
use crate::eval::results::options::{EvalAllOptions, Progress};
use crate::eval::results::outcome::{Evaluated, timed};
use crate::eval::results::studies::evaluate_both;
use crate::eval::run::{EvalSettings, Method};
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;
use vlgloc_core::files::write_atomic;
use vlgloc_core::{Error, Result};
use vlgloc_sim::dataset::format::Dataset;
use vlgloc_sim::dataset::from_sim::{SimParams, simulate};
use vlgloc_sim::sim::world::Env;

/// What the supermarket is, for its section (the layout is `sim::world::supermarket`'s).
const SUPERMARKET_TEXT: &str = "A store at the size of a real supermarket, to see how the method and its answers fare where categories recur: 120 m × 84 m inside its walls; 28 two-faced gondolas (14 per block, two blocks across a cross-aisle, 4.1 m aisles) whose faces are labeled in 3–4 m segments by departments (a family of labels each, the larger ones over several aisles, the beverages and their `drinks` in three aisles far apart), `promotion` on all 56 end caps; counters along the walls (produce racks, bakery, meat, deli, frozen, dairy) in 4 m segments; 18 produce islands (six `fruit`, four `vegetables`); 12 identical `checkout` counters, the service desk, the pharmacy and the bottle return at the front; unlabeled pillars and cart corrals; 4 unmapped people around the robot per frame. The recognizer confuses a family's specific names with its general one (`soft drinks` as `drinks`, `apples` as `fruit`, …). `vlgloc sim --env supermarket --layout-seed S` varies which department takes which faces, the segment lengths, the islands' labels and small offsets; the evaluation uses the default layout.";

/// The block of a world beyond the paper's six; an error for any other world.
fn block_of(env: Env) -> Result<Block> {
    match env {
        Env::Supermarket => Ok(blocks::SUPERMARKET),
        _ => Err(Error::invalid(format!(
            "eval-all --env {env}: only the worlds beyond the paper's six have a section of their own ({}); the paper's worlds run without --env",
            Env::BEYOND_PAPER.map(|e| e.name()).join(", ")
        ))),
    }
}

/// Simulate `env`, evaluate the paper's methods and the answers on it, and write its
/// section into `o.out` (the rest of the file kept).
pub fn beyond_paper(o: &EvalAllOptions, env: Env, progress: Progress) -> Result<()> {
    let block = block_of(env)?;
    let t0 = Instant::now();
    std::fs::create_dir_all(&o.work).map_err(|e| Error::io(&o.work, e))?;
    let fig_dir = o.out.with_extension("");
    std::fs::create_dir_all(&fig_dir).map_err(|e| Error::io(&fig_dir, e))?;
    let settings = EvalSettings {
        hypotheses: o.hypotheses,
        seed: o.seed,
        frames: Some(o.frames),
        ..Default::default()
    };
    let evaluated = evaluate_world(o, env, &settings, &fig_dir, progress)?;
    let links = Links {
        fig_dir: &fig_dir,
        out: &o.out,
    };
    let section = render(
        o,
        &evaluated,
        &block,
        &links,
        t0.elapsed().as_secs_f64() * 1e3,
    );
    let previous = std::fs::read_to_string(&o.out).unwrap_or_default();
    let results = block.insert(&previous, &section, Some(&blocks::TRACKING));
    write_atomic(&o.out, results.as_bytes())
}

/// `env` simulated into the work directory and evaluated, its figures written.
fn evaluate_world(
    o: &EvalAllOptions,
    env: Env,
    settings: &EvalSettings,
    fig_dir: &Path,
    progress: Progress,
) -> Result<Evaluated> {
    let dir = o.work.join(env.name());
    let sim = timed(|| simulate(&SimParams::new(env, o.seed, o.sim_frames), &dir, None))?;
    let ds = Dataset::load(&dir)?;
    dataset_overview(&ds)?.write(&dir.join("overview"))?;
    let name = format!("eval {}", env.name());
    let (paper, answers) = evaluate_both(
        &ds,
        settings,
        &Method::ALL,
        &Method::ANSWERS,
        &name,
        progress,
    )?;
    write_report(&paper.value, &dir.join("eval"))?;
    write_report(&answers.value, &dir.join("eval-answers"))?;
    let (t, r) = cdf_figures(&paper.value);
    t.write_svg(&fig_dir.join(format!("cdf_trans_{}.svg", env.name())))?;
    r.write_svg(&fig_dir.join(format!("cdf_rot_{}.svg", env.name())))?;
    let png = dir.join("overview.png");
    std::fs::copy(&png, fig_dir.join(format!("map_{}.png", env.name())))
        .map_err(|e| Error::io(&png, e))?;
    Ok(Evaluated {
        env: Some(env),
        name: env.name().to_string(),
        sim_ms: Some(sim.ms),
        paper,
        answers,
    })
}

/// The section: what the world is, its size, the tables and the timings.
fn render(o: &EvalAllOptions, w: &Evaluated, block: &Block, links: &Links, ms: f64) -> String {
    let env = w.env.expect("a simulated world");
    let mut s = String::new();
    let _ = writeln!(s, "{}\n{}\n", block.begin, block.heading);
    let _ = writeln!(
        s,
        "Generated by `{} --env {}` in {:.1} min; rewritten by that command, kept by the others. Beyond the paper: none of its tables includes this world. Settings as for the paper's worlds above, with {} frames simulated, {} of them evaluated, {} hypotheses per frame, seed {}.\n",
        o.command,
        env.name(),
        ms / 6e4,
        o.sim_frames,
        o.frames,
        o.hypotheses,
        o.seed
    );
    let _ = writeln!(s, "{SUPERMARKET_TEXT}\n");
    let _ = writeln!(s, "{}\n", describe(o, env, w, links));
    let both = w.both();
    let rows: Vec<Method> = Method::ALL
        .iter()
        .chain(&Method::ANSWERS)
        .copied()
        .collect();
    let _ = writeln!(
        s,
        "Translational error [m] / rotational error [rad], mean ± std:\n"
    );
    s.push_str(&paper_table(&[&both], &rows));
    let _ = writeln!(
        s,
        "\nMedian e_trans / median e_rot (share of frames within {} m and {} rad):\n",
        crate::eval::metrics::SUCCESS_TRANS_M,
        crate::eval::metrics::SUCCESS_ROT_RAD
    );
    s.push_str(&median_table(&[&both], &rows));
    for (m, why) in w.paper.value.skipped.iter().chain(&w.answers.value.skipped) {
        let _ = writeln!(s, "\n{} did not run: {why}.", m.title());
    }
    let _ = writeln!(s, "\n{}", timings(w));
    let _ = writeln!(s, "{}", block.end);
    s
}

/// The world's size, map and figures.
fn describe(o: &EvalAllOptions, env: Env, w: &Evaluated, links: &Links) -> String {
    let map = vlgloc_core::map::MapDir::load(&o.work.join(env.name()).join("map"));
    let (labels, fps) = map
        .map(|m| (m.footprints.labels().len(), m.footprints.footprints.len()))
        .unwrap_or((0, 0));
    let world = vlgloc_sim::sim::world::generate(env);
    format!(
        "| world | size | free area | labels (footprints) | map | error CDFs |\n|---|---|---|---|---|---|\n| {} (`{}`) | {:.0} m × {:.0} m | {:.0} m² | {labels} ({fps}) | [map]({}) | [trans]({}) [rot]({}) |",
        env.title(),
        env.name(),
        world.floor.width(),
        world.floor.height(),
        w.paper.value.free_area_m2,
        links.to(&format!("map_{}.png", env.name())),
        links.to(&format!("cdf_trans_{}.svg", env.name())),
        links.to(&format!("cdf_rot_{}.svg", env.name())),
    )
}

/// How long simulating, preparing the map and each method took.
fn timings(w: &Evaluated) -> String {
    let mut s = format!(
        "Timings: simulating {:.1} s, preparing the map {:.1} s; mean per frame:",
        w.sim_ms.unwrap_or(0.0) / 1e3,
        w.paper.value.prepare_ms / 1e3
    );
    let methods = w.paper.value.methods.iter().chain(&w.answers.value.methods);
    let per: Vec<String> = methods
        .map(|m| format!(" {} {:.1} s", m.method.title(), m.time_ms_mean / 1e3))
        .collect();
    s.push_str(&per.join(","));
    s.push('.');
    s
}
