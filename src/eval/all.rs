//! `vlgloc eval-all`: the whole evaluation in one command, written to `docs/results.md`.
//!
//! 1. Simulate the six worlds (`sim`, fixed seeds) and evaluate MCL, CBGL, VO and VS on each.
//! 2. Import the two CARMEN logs when the data directory has them and evaluate MCL and CBGL.
//! 3. Ablate every label of the retail store (VO without each label in turn).
//! 4. Sweep the rate at which the recognizer reports `gum` and `chocolate` as `snack`, with
//!    and without `snack`: where removing the over-abstract label starts to help.
//! 5. Write the tables, automatic checks of the paper's pattern, timings and figures.
//!
//! The section between `<!-- discussion:begin -->` and `<!-- discussion:end -->` of an
//! existing results file is kept, so the written analysis survives a rerun. Figures linked
//! from the results go to the folder beside it (`docs/results/`): bar charts (SVG and PNG),
//! error CDFs (SVG) and maps (PNG); each dataset's full output stays in the work directory.

use crate::dataset::format::Dataset;
use crate::dataset::from_sim::{SimParams, simulate};
use crate::eval::ablate::{AblationReport, ablate, ablation_markdown};
use crate::eval::plot::dataset_overview;
use crate::eval::report::{bar_figures, cdf_figures, median_table, paper_table, write_report};
use crate::eval::run::{EvalReport, EvalSettings, Evaluator, Method};
use crate::files::write_atomic;
use crate::sim::sensors::recognizer::{Confusion, PerceptionModel};
use crate::sim::world::Env;
use crate::{Error, Result};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

const BEGIN: &str = "<!-- discussion:begin -->";
const END: &str = "<!-- discussion:end -->";

/// The paper's Table (translational / rotational error, mean ± std), for comparison.
pub const PAPER_TABLE: &str = "| method | UG/UA | UG/DA | DG/UA | DG/DA | Retail | Retail (subst.) |
|---|---|---|---|---|---|---|
| MCL | 6.94±3.71 / 1.82±1.05 | 3.39±4.01 / 1.29±1.48 | 2.15±3.49 / 0.62±1.04 | 2.26±3.89 / 0.61±1.05 | 1.97±2.05 / 1.01±1.11 | 0.69±1.11 / 0.42±0.94 |
| CBGL | 6.90±3.99 / 1.69±1.10 | 3.62±4.10 / 1.17±1.25 | 1.68±2.91 / 0.70±1.01 | 2.11±3.43 / 0.64±0.89 | 2.31±1.98 / 1.26±1.14 | 1.97±1.81 / 1.02±1.06 |
| VLG-Loc (VO) | 11.62±3.89 / 1.78±0.76 | 1.08±0.62 / 0.24±0.14 | 2.36±2.22 / 0.63±0.76 | 1.65±1.96 / 0.33±0.51 | 1.08±0.78 / 0.46±0.49 | 0.43±0.23 / 0.17±0.16 |
| VLG-Loc (VS) | 9.39±3.53 / 1.82±1.05 | 0.21±0.28 / 0.03±0.03 | 0.67±1.69 / 0.21±0.72 | 0.62±1.43 / 0.12±0.44 | 0.52±0.92 / 0.19±0.52 | 0.18±0.41 / 0.09±0.42 |
";

#[derive(Clone, Debug)]
pub struct EvalAllOptions {
    /// The results file (`docs/results.md`); figures go to `<stem>/` beside it.
    pub out: PathBuf,
    /// Where datasets and per-world outputs are written.
    pub work: PathBuf,
    /// Frames simulated per world (a frame every 1–2 s).
    pub sim_frames: usize,
    /// Frames evaluated per dataset, evenly spaced.
    pub frames: usize,
    pub hypotheses: usize,
    pub seed: u64,
    /// Directory holding `intel.log.gz` and `csail.log.gz` (skipped when absent).
    pub carmen_dir: Option<PathBuf>,
    /// Confusion rates of the snack sweep.
    pub sweep: Vec<f64>,
    /// The command line to print in the results (how to regenerate them).
    pub command: String,
}

/// What to report per step, for a progress bar: (step name, done, total).
pub type Progress<'a> = &'a dyn Fn(&str, usize, usize);

struct Timed<T> {
    value: T,
    ms: f64,
}

fn timed<T>(f: impl FnOnce() -> Result<T>) -> Result<Timed<T>> {
    let t = Instant::now();
    let value = f()?;
    Ok(Timed {
        value,
        ms: t.elapsed().as_secs_f64() * 1e3,
    })
}

/// The snack sweep's result at one confusion rate.
pub struct SweepPoint {
    pub p: f64,
    pub with_snack: crate::eval::run::MethodSummary,
    pub without_snack: crate::eval::run::MethodSummary,
    pub snack_precision: f64,
}

pub fn eval_all(o: &EvalAllOptions, progress: Progress) -> Result<()> {
    let t_all = Instant::now();
    std::fs::create_dir_all(&o.work).map_err(|e| Error::io(&o.work, e))?;
    let fig_dir = o.out.with_extension("");
    std::fs::create_dir_all(&fig_dir).map_err(|e| Error::io(&fig_dir, e))?;
    let settings = EvalSettings {
        hypotheses: o.hypotheses,
        seed: o.seed,
        frames: Some(o.frames),
        ..Default::default()
    };

    // 1. Simulated worlds.
    let mut worlds: Vec<(Env, Timed<EvalReport>, f64)> = vec![];
    for env in Env::PAPER {
        let dir = o.work.join(env.name());
        let sim = timed(|| simulate(&SimParams::new(env, o.seed, o.sim_frames), &dir, None))?;
        let ds = Dataset::load(&dir)?;
        dataset_overview(&ds)?.write(&dir.join("overview"))?;
        let name = format!("eval {}", env.name());
        let report = timed(|| {
            crate::eval::run::evaluate(&ds, &settings, &Method::ALL, &[], &|d, n| {
                progress(&name, d, n)
            })
        })?;
        write_report(&report.value, &dir.join("eval"))?;
        let (t, r) = cdf_figures(&report.value);
        write_svg(&t, &fig_dir.join(format!("cdf_trans_{}.svg", env.name())))?;
        write_svg(&r, &fig_dir.join(format!("cdf_rot_{}.svg", env.name())))?;
        std::fs::copy(
            dir.join("overview.png"),
            fig_dir.join(format!("map_{}.png", env.name())),
        )
        .map_err(|e| Error::io(dir.join("overview.png"), e))?;
        worlds.push((env, report, sim.ms));
    }
    let sim_reports: Vec<&EvalReport> = worlds.iter().map(|w| &w.1.value).collect();
    let (bt, br) = bar_figures(&sim_reports, &Method::ALL);
    bt.write(&fig_dir.join("bars_trans"))?;
    br.write(&fig_dir.join("bars_rot"))?;

    // 2. Real scans.
    let mut real: Vec<(String, Timed<EvalReport>)> = vec![];
    let mut real_missing = vec![];
    for log in ["intel", "csail"] {
        let path = o
            .carmen_dir
            .as_ref()
            .map(|d| d.join(format!("{log}.log.gz")));
        match path.filter(|p| p.exists()) {
            Some(path) => {
                let dir = o.work.join(log);
                crate::dataset::carmen::import(&path, &dir, &Default::default())?;
                let ds = Dataset::load(&dir)?;
                dataset_overview(&ds)?.write(&dir.join("overview"))?;
                let name = format!("eval {log}");
                let methods = [Method::Mcl, Method::Cbgl];
                let report = timed(|| {
                    crate::eval::run::evaluate(&ds, &settings, &methods, &[], &|d, n| {
                        progress(&name, d, n)
                    })
                })?;
                write_report(&report.value, &dir.join("eval"))?;
                let (t, _) = cdf_figures(&report.value);
                write_svg(&t, &fig_dir.join(format!("cdf_trans_{log}.svg")))?;
                std::fs::copy(
                    dir.join("overview.png"),
                    fig_dir.join(format!("map_{log}.png")),
                )
                .map_err(|e| Error::io(dir.join("overview.png"), e))?;
                real.push((log.to_string(), report));
            }
            None => real_missing.push(log),
        }
    }

    // 3. Ablation on the retail store.
    let retail = Dataset::load(&o.work.join(Env::Retail.name()))?;
    let abl = timed(|| {
        ablate(&retail, &settings, Method::Vo, &|d, n| {
            progress("ablate retail", d, n)
        })
    })?;

    // 4. Snack sweep.
    let mut sweep = vec![];
    let t_sweep = Instant::now();
    for (k, &p) in o.sweep.iter().enumerate() {
        let dir = o
            .work
            .join(format!("retail-snack-{:02}", (p * 100.0).round() as u32));
        let mut params = SimParams::new(Env::Retail, o.seed, o.sim_frames);
        let mut perception = PerceptionModel::for_env(Env::Retail);
        perception
            .confusions
            .retain(|c| !(c.reported == "snack" && (c.seen == "gum" || c.seen == "chocolate")));
        for seen in ["gum", "chocolate"] {
            perception.confusions.push(Confusion {
                seen: seen.into(),
                reported: "snack".into(),
                p,
            });
        }
        params.perception = Some(perception);
        simulate(&params, &dir, None)?;
        let ds = Dataset::load(&dir)?;
        let ev = Evaluator::new(&ds, settings.clone(), &[Method::Vo])?;
        let cb = |d: usize, n: usize| progress("snack sweep", k * 2 * n + d, o.sweep.len() * 2 * n);
        let with = ev.run(&[Method::Vo], &[], &cb)?;
        let cb2 =
            |d: usize, n: usize| progress("snack sweep", k * 2 * n + n + d, o.sweep.len() * 2 * n);
        let without = ev.run(&[Method::Vo], &["snack".to_string()], &cb2)?;
        sweep.push(SweepPoint {
            p,
            with_snack: with.summary(Method::Vo).expect("ran").clone(),
            without_snack: without.summary(Method::Vo).expect("ran").clone(),
            snack_precision: snack_precision(&ds, &settings),
        });
    }
    let sweep_ms = t_sweep.elapsed().as_secs_f64() * 1e3;

    let total_ms = t_all.elapsed().as_secs_f64() * 1e3;
    let md = render(
        o,
        &worlds,
        &real,
        &real_missing,
        &abl,
        &sweep,
        sweep_ms,
        total_ms,
        &fig_dir,
    );
    let previous = std::fs::read_to_string(&o.out).unwrap_or_default();
    let md = keep_discussion(&md, &previous);
    write_atomic(&o.out, md.as_bytes())
}

fn write_svg(f: &crate::eval::plot::Figure, path: &Path) -> Result<()> {
    write_atomic(path, f.to_svg().as_bytes())
}

/// Share of `snack` reports that are true, over the evaluated frames.
fn snack_precision(ds: &Dataset, settings: &EvalSettings) -> f64 {
    let (mut n, mut ok) = (0usize, 0usize);
    for i in crate::eval::run::select_frames(ds.frames.len(), settings.frames) {
        let f = &ds.frames[i];
        if let (Some(d), Some(v)) = (&f.detections, &f.visible) {
            for (c, cam) in d.cameras.iter().enumerate() {
                if cam.iter().any(|l| l == "snack") {
                    n += 1;
                    if v[c].iter().any(|l| l == "snack") {
                        ok += 1;
                    }
                }
            }
        }
    }
    ok as f64 / n.max(1) as f64
}

/// Replace the discussion block of `generated` by the one in `previous`, if it has one.
pub fn keep_discussion(generated: &str, previous: &str) -> String {
    let block = |s: &str| -> Option<(usize, usize)> {
        let a = s.find(BEGIN)?;
        let b = s[a..].find(END)? + a + END.len();
        Some((a, b))
    };
    match (block(generated), block(previous)) {
        (Some((a, b)), Some((pa, pb))) => {
            format!(
                "{}{}{}",
                &generated[..a],
                &previous[pa..pb],
                &generated[b..]
            )
        }
        _ => generated.to_string(),
    }
}

fn rel(fig_dir: &Path, out: &Path, name: &str) -> String {
    let dir = fig_dir
        .strip_prefix(out.parent().unwrap_or(Path::new("")))
        .unwrap_or(fig_dir);
    format!("{}/{name}", dir.display())
}

fn check(s: &mut String, ok: bool, what: &str, evidence: String) {
    let _ = writeln!(
        s,
        "- {} {what} — {evidence}",
        if ok { "✅ agrees:" } else { "❌ differs:" }
    );
}

#[allow(clippy::too_many_arguments)]
fn render(
    o: &EvalAllOptions,
    worlds: &[(Env, Timed<EvalReport>, f64)],
    real: &[(String, Timed<EvalReport>)],
    real_missing: &[&str],
    abl: &Timed<AblationReport>,
    sweep: &[SweepPoint],
    sweep_ms: f64,
    total_ms: f64,
    fig_dir: &Path,
) -> String {
    let mut s = String::new();
    let reports: Vec<&EvalReport> = worlds.iter().map(|w| &w.1.value).collect();
    let _ = writeln!(s, "# Results\n");
    let _ = writeln!(
        s,
        "Generated by `{}` in {:.1} min on this project's 2-core machine. Everything below except the discussion is rewritten by that command; the discussion (between the `discussion` markers) is kept.\n",
        o.command,
        total_ms / 60e3
    );
    let _ = writeln!(
        s,
        "Settings: {} frames simulated per world (one every 1–2 s along a drive through the free space), {} of them evaluated (evenly spaced), {} hypotheses per frame shared by MCL, VO and VS (frame i uses seed {} + i), CBGL with dl = 15 positions/m², da = 32 orientations, k = 10 refined. Errors: e_trans = Euclidean distance [m], e_rot = |wrap(θ̂ − θ)| [rad]; mean ± population std over the frames.\n",
        o.sim_frames, o.frames, o.hypotheses, o.seed
    );
    let _ = writeln!(s, "## Simulated worlds\n");
    let _ = writeln!(
        s,
        "Translational error [m] / rotational error [rad], mean ± std (this reproduction):\n"
    );
    s.push_str(&paper_table(&reports, &Method::ALL));
    let _ = writeln!(s, "\nThe paper's table, for comparison:\n");
    s.push_str(PAPER_TABLE);
    let _ = writeln!(
        s,
        "\nMedian e_trans / median e_rot (share of frames within {} m and {} rad):\n",
        crate::eval::metrics::SUCCESS_TRANS_M,
        crate::eval::metrics::SUCCESS_ROT_RAD
    );
    s.push_str(&median_table(&reports, &Method::ALL));
    let _ = writeln!(
        s,
        "\n![translational error]({}) ![rotational error]({})\n",
        rel(fig_dir, &o.out, "bars_trans.svg"),
        rel(fig_dir, &o.out, "bars_rot.svg")
    );
    let _ = writeln!(
        s,
        "| world | size | free area | labels (footprints) | map | error CDFs |\n|---|---|---|---|---|---|"
    );
    for (env, r, _) in worlds {
        let ds_dir = o.work.join(env.name());
        let (labels, fps) = crate::map::MapDir::load(&ds_dir.join("map"))
            .map(|m| (m.footprints.labels().len(), m.footprints.footprints.len()))
            .unwrap_or((0, 0));
        let w = crate::sim::world::generate(*env);
        let _ = writeln!(
            s,
            "| {} (`{}`) | {:.0} m × {:.0} m | {:.0} m² | {labels} ({fps}) | [map]({}) | [trans]({}) [rot]({}) |",
            env.title(),
            env.name(),
            w.floor.width(),
            w.floor.height(),
            r.value.free_area_m2,
            rel(fig_dir, &o.out, &format!("map_{}.png", env.name())),
            rel(fig_dir, &o.out, &format!("cdf_trans_{}.svg", env.name())),
            rel(fig_dir, &o.out, &format!("cdf_rot_{}.svg", env.name())),
        );
    }

    let _ = writeln!(s, "\n## Real scans (Radish CARMEN logs)\n");
    if real.is_empty() {
        let _ = writeln!(s, "Skipped: the logs were not found (`--carmen-dir`).\n");
    } else {
        let _ = writeln!(
            s,
            "Scan-only methods on real sensor noise: the map is built from the corrected poses (mapping with known poses), which are also the ground truth; 180° field of view.\n"
        );
        let rs: Vec<&EvalReport> = real.iter().map(|r| &r.1.value).collect();
        s.push_str(&paper_table(&rs, &[Method::Mcl, Method::Cbgl]));
        s.push('\n');
        s.push_str(&median_table(&rs, &[Method::Mcl, Method::Cbgl]));
        let _ = writeln!(s);
        for (log, r) in real {
            let _ = writeln!(
                s,
                "- `{log}`: {} scans, {:.0} m² free; [map]({}), [CDF]({})",
                r.value.frames_available,
                r.value.free_area_m2,
                rel(fig_dir, &o.out, &format!("map_{log}.png")),
                rel(fig_dir, &o.out, &format!("cdf_trans_{log}.svg"))
            );
        }
        for m in real_missing {
            let _ = writeln!(s, "- `{m}`: not found, skipped");
        }
    }

    let a = &abl.value;
    let _ = writeln!(
        s,
        "\n## Ablation: {} without each label ({})\n",
        a.method.title(),
        a.title
    );
    let _ = writeln!(
        s,
        "Each label of the map removed from the detections in turn (`vlgloc ablate`), most helpful removal first. \"reported in\": share of (frame, camera) detections naming the label; \"reports correct\": share of those where the camera truly saw it.\n"
    );
    s.push_str(&ablation_markdown(a));
    let _ = writeln!(
        s,
        "\n### Sensitivity: how often `gum` and `chocolate` are reported as `snack`\n"
    );
    let _ = writeln!(
        s,
        "The retail world resimulated with each confusion rate (everything else equal); VO with and without `snack`.\n"
    );
    s.push_str("| P(gum→snack) = P(chocolate→snack) | `snack` reports correct | VO | VO without `snack` | Δ e_trans [m] |\n|---|---|---|---|---|\n");
    for p in sweep {
        let _ = writeln!(
            s,
            "| {:.1} | {:.0}% | {} | {} | {:+.2} |",
            p.p,
            100.0 * p.snack_precision,
            p.with_snack.paper_cell(),
            p.without_snack.paper_cell(),
            p.without_snack.e_trans.mean - p.with_snack.e_trans.mean
        );
    }

    // Automatic checks of the paper's pattern.
    let get = |env: Env, m: Method| -> f64 {
        worlds
            .iter()
            .find(|w| w.0 == env)
            .and_then(|w| w.1.value.summary(m))
            .map_or(f64::NAN, |x| x.e_trans.mean)
    };
    let _ = writeln!(s, "\n## The paper's pattern, checked\n");
    for env in [Env::UgUa, Env::UgDa] {
        let (a, b) = (get(env, Method::Mcl), get(env, Method::Cbgl));
        check(
            &mut s,
            a > 1.0 && b > 1.0,
            &format!("scan methods fail by metres in {}", env.title()),
            format!("MCL {a:.2} m, CBGL {b:.2} m"),
        );
    }
    let pairs = [
        (Env::UgDa, Env::UgUa),
        (Env::DgDa, Env::DgUa),
        (Env::RetailSubst, Env::Retail),
    ];
    for (da, ua) in pairs {
        let (x, y) = (get(da, Method::Vo), get(ua, Method::Vo));
        check(
            &mut s,
            x < y,
            &format!(
                "VO is better with distinct appearance ({} vs {})",
                da.title(),
                ua.title()
            ),
            format!("{x:.2} m vs {y:.2} m"),
        );
    }
    for env in [Env::UgDa, Env::DgUa, Env::DgDa, Env::Retail] {
        let vs = get(env, Method::Vs);
        let best = Method::ALL
            .iter()
            .map(|&m| (m, get(env, m)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .expect("methods");
        check(
            &mut s,
            best.0 == Method::Vs,
            &format!("VS is best in {}", env.title()),
            format!("VS {vs:.2} m; best {} {:.2} m", best.0.title(), best.1),
        );
    }
    let worst_ok = Method::ALL.iter().all(|&m| get(Env::UgUa, m) > 2.0);
    check(
        &mut s,
        worst_ok,
        "everything is poor in UG/UA",
        Method::ALL
            .iter()
            .map(|&m| format!("{} {:.2} m", m.title(), get(Env::UgUa, m)))
            .collect::<Vec<_>>()
            .join(", "),
    );
    let snack = a.rows.iter().find(|r| r.label == "snack");
    if let Some(r) = snack {
        check(
            &mut s,
            r.delta_trans_m < 0.0,
            "removing the over-abstract `snack` helps VO (default confusion rates)",
            format!(
                "Δ e_trans {:+.2} m; `snack` reports {:.0}% correct",
                r.delta_trans_m,
                100.0 * r.precision.unwrap_or(f64::NAN)
            ),
        );
    }
    match sweep
        .iter()
        .find(|p| p.without_snack.e_trans.mean < p.with_snack.e_trans.mean)
    {
        Some(p) => check(
            &mut s,
            true,
            "removing `snack` helps once it is confused often enough",
            format!(
                "first at P = {:.1} in the sweep (Δ e_trans {:+.2} m, `snack` reports {:.0}% correct)",
                p.p,
                p.without_snack.e_trans.mean - p.with_snack.e_trans.mean,
                100.0 * p.snack_precision
            ),
        ),
        None => check(
            &mut s,
            false,
            "removing `snack` helps once it is confused often enough",
            "not at any rate of the sweep".into(),
        ),
    }

    let _ = writeln!(s, "\n## Timings\n");
    let _ = writeln!(
        s,
        "Wall-clock on the 2-core machine (shared with other work, so indicative). \"prepare\": map loading, visibility table, likelihood field and CBGL's distance field and lines. Per-frame times are means. CBGL's rule of thumb (Filotheou et al.): about 10 µs × free area [m²] × rays per query.\n"
    );
    s.push_str("| dataset | sim [s] | prepare [s] | table cell [m] | MCL [ms] | CBGL [ms] | CBGL rule of thumb [ms] | VO [ms] | VS [ms] | total [s] |\n|---|---|---|---|---|---|---|---|---|---|\n");
    let row =
        |s: &mut String, name: &str, sim_ms: Option<f64>, r: &Timed<EvalReport>, rays: usize| {
            let t = |m: Method| {
                r.value
                    .summary(m)
                    .map_or("—".to_string(), |x| format!("{:.0}", x.time_ms_mean))
            };
            let _ = writeln!(
                s,
                "| {name} | {} | {:.1} | {} | {} | {} | {:.0} | {} | {} | {:.0} |",
                sim_ms.map_or("—".into(), |v| format!("{:.1}", v / 1e3)),
                r.value.prepare_ms / 1e3,
                r.value.table_cell_m.map_or("—".into(), |c| format!("{c}")),
                t(Method::Mcl),
                t(Method::Cbgl),
                10e-3 * r.value.free_area_m2 * rays as f64,
                t(Method::Vo),
                t(Method::Vs),
                r.ms / 1e3
            );
        };
    for (env, r, sim_ms) in worlds {
        row(&mut s, env.title(), Some(*sim_ms), r, 360);
    }
    for (log, r) in real {
        let rays = if log == "csail" { 361 } else { 180 };
        row(&mut s, log, None, r, rays);
    }
    let _ = writeln!(
        s,
        "\nAblation: {:.0} s ({} labels + baseline); sensitivity sweep: {:.0} s; everything: {:.1} min.\n",
        abl.ms / 1e3,
        a.rows.len(),
        sweep_ms / 1e3,
        total_ms / 60e3
    );
    let _ = writeln!(
        s,
        "## Discussion\n\n{BEGIN}\n(Write the analysis here; it is kept when the file is regenerated.)\n{END}"
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discussion_survives_regeneration() {
        let old = format!("a\n{BEGIN}\nmy notes\n{END}\nz");
        let new = format!("b\n{BEGIN}\nplaceholder\n{END}\ny");
        assert_eq!(
            keep_discussion(&new, &old),
            format!("b\n{BEGIN}\nmy notes\n{END}\ny")
        );
        assert_eq!(keep_discussion(&new, ""), new);
    }
}
