//! The results file's sections on made-up evaluations (`eval-all` runs for hours).

use crate::eval::ablate::AblationReport;
use crate::eval::advisor_check::AdvisorCheck;
use crate::eval::report::paper_table;
use crate::eval::results::answers::answers_section;
use crate::eval::results::checks::check_snack;
use crate::eval::results::document::{BEGIN, END, keep_discussion, render};
use crate::eval::results::links::Links;
use crate::eval::results::options::EvalAllOptions;
use crate::eval::results::outcome::{
    Evaluated, Outcome, REAL_ANSWERS, REAL_METHODS, SweepPoint, Timed,
};
use crate::eval::results::real::real_scans_section;
use crate::eval::results::sweep::sensitivity_section;
use crate::eval::results::timings::timing_row;
use crate::eval::results::worlds::simulated_worlds_section;
use crate::eval::run::{EvalReport, EvalSettings, Method};
use std::path::{Path, PathBuf};
use vlgloc_sim::sim::world::Env;

use crate::eval::ablate::AblationRow;
use crate::eval::run::{FrameResult, MethodSummary};
use vlgloc_core::geometry::Pose2;

/// A report whose methods err by `e` times 1, 2, 3, 4 metres.
fn report(dataset: &str, methods: &[Method], e: f64) -> EvalReport {
    let frames: Vec<FrameResult> = methods
        .iter()
        .enumerate()
        .flat_map(|(k, &m)| {
            (0..2).map(move |i| FrameResult {
                frame: format!("f{i}"),
                index: i,
                method: m,
                estimate: Pose2::new(0.0, 0.0, 0.0),
                ground_truth: Pose2::new(0.0, 0.0, 0.0),
                e_trans: e * (k + 1) as f64 * (1.0 + i as f64 * 0.5),
                e_rot: 0.1 * (k + i) as f64,
                ties: 1,
                time_ms: 10.0 * (k + 1) as f64,
                covariance: Some(vlgloc_core::mcl::covariance::Covariance::diagonal(
                    1.0, 1.0, 1.0,
                )),
                // Inside the 3-σ ellipsoid on the first frame only, which is the
                // unambiguous one.
                mahalanobis: Some(1.0 + 3.0 * i as f64),
                // Under the mode's covariance alone, outside on both.
                mode_mahalanobis: Some(4.0 + i as f64),
                ambiguous: Some(i > 0),
            })
        })
        .collect();
    EvalReport {
        dataset: dataset.into(),
        title: dataset.to_uppercase(),
        settings: EvalSettings::default(),
        exclude_labels: vec![],
        exclude_mode: Default::default(),
        frames_available: 20,
        frames_used: 2,
        free_area_m2: 42.0,
        table_cell_m: Some(0.1),
        prepare_ms: 1234.0,
        methods: methods
            .iter()
            .map(|&m| MethodSummary::of(m, &frames))
            .collect(),
        skipped: vec![],
        frames,
        elapsed_ms: 5000.0,
    }
}

fn timed<T>(value: T, ms: f64) -> Timed<T> {
    Timed { value, ms }
}

fn options() -> EvalAllOptions {
    EvalAllOptions {
        out: PathBuf::from("docs/results.md"),
        work: PathBuf::from("/nonexistent/work"),
        sim_frames: 30,
        frames: 2,
        hypotheses: 1000,
        seed: 7,
        carmen_dir: None,
        sweep: vec![0.0, 0.5],
        command: "vlgloc eval-all".into(),
    }
}

struct Data {
    worlds: Vec<Evaluated>,
    real: Vec<Evaluated>,
    abl: Timed<AblationReport>,
    sweep: Vec<SweepPoint>,
}

fn data() -> Data {
    // The answers err by 0.3 of the paper's methods' scale (VO rescore: 0.2× VO).
    let worlds = Env::PAPER
        .iter()
        .enumerate()
        .map(|(k, &env)| {
            let e = 0.5 + k as f64;
            Evaluated {
                env: Some(env),
                name: env.name().into(),
                sim_ms: Some(300.0),
                paper: timed(report(env.name(), &Method::ALL, e), 9000.0),
                answers: timed(report(env.name(), &Method::ANSWERS, 0.3 * e), 4000.0),
            }
        })
        .collect();
    let real = vec![Evaluated {
        env: None,
        name: "intel".into(),
        sim_ms: None,
        paper: timed(report("intel", &REAL_METHODS, 0.2), 7000.0),
        // 0.04 and 0.06 m: median 0.05 m, both within 0.5 m as before.
        answers: timed(report("intel", &REAL_ANSWERS, 0.04), 2000.0),
    }];
    let base = report("retail", &[Method::Vo], 1.0);
    let vo = |e: f64| report("retail", &[Method::Vo], e).methods[0].clone();
    let row = |label: &str, e: f64, precision: Option<f64>| AblationRow {
        label: label.into(),
        footprints: 2,
        reported_share: 0.25,
        precision,
        summary: vo(e),
        delta_trans_m: vo(e).e_trans.mean - base.methods[0].e_trans.mean,
        delta_rot_rad: 0.0,
    };
    let abl = AblationReport {
        dataset: "retail".into(),
        title: "Retail".into(),
        method: Method::Vo,
        baseline: base.methods[0].clone(),
        rows: vec![row("snack", 0.8, Some(0.4)), row("gum", 1.3, None)],
        frames_used: 2,
        settings: EvalSettings::default(),
        elapsed_ms: 1.0,
    };
    let sweep = vec![
        SweepPoint {
            p: 0.0,
            with_snack: vo(1.0),
            without_snack: vo(1.2),
            without_snack_removed: vo(1.3),
            snack_precision: 0.9,
            advisor: AdvisorCheck {
                predicted_before_m: 0.9,
                ranked: vec![],
                top: None,
                advise_ms: 1.0,
            },
        },
        SweepPoint {
            p: 0.5,
            with_snack: vo(1.5),
            without_snack: vo(1.1),
            without_snack_removed: vo(1.0),
            snack_precision: 0.4,
            advisor: AdvisorCheck {
                predicted_before_m: 1.4,
                ranked: vec![("drop", vec!["snack".into()])],
                top: Some(crate::eval::advisor_check::CheckedSuggestion {
                    kind: "drop",
                    labels: vec!["snack".into()],
                    sentence: "Drop `snack`.".into(),
                    predicted_after_m: 1.2,
                    measured_after: Some(vo(1.1)),
                }),
                advise_ms: 1.0,
            },
        },
    ];
    Data {
        worlds,
        real,
        abl: timed(abl, 30_000.0),
        sweep,
    }
}

fn outcome<'a>(d: &'a Data, missing: &'a [&'a str]) -> Outcome<'a> {
    Outcome {
        worlds: &d.worlds,
        real: &d.real,
        real_missing: missing,
        abl: &d.abl,
        sweep: &d.sweep,
        sweep_ms: 60_000.0,
        extents: &[],
        total_ms: 600_000.0,
    }
}

#[test]
fn sections_come_in_order() {
    let (o, d) = (options(), data());
    let md = render(&o, &outcome(&d, &["csail"]), Path::new("docs/results"));
    let at = |h: &str| md.find(h).unwrap_or_else(|| panic!("{h} missing"));
    let order = [
        "# Results\n",
        "Settings: 30 frames",
        "## Simulated worlds",
        "## Real scans",
        "## Ablation: VLG-Loc (VO) without each label (Retail)",
        "### Sensitivity",
        "## The paper's pattern, checked",
        "## Beyond the paper: the answers a robot acts on",
        "## Beyond the paper: where in the image (extents)",
        "## Timings",
        "## Discussion",
    ];
    assert!(order.windows(2).all(|w| at(w[0]) < at(w[1])));
    assert!(md.contains("](results/map_ug-ua.png)"));
    assert!(md.contains("- `csail`: not found, skipped\n"));
    assert!(md.ends_with(&format!("{END}\n")));
}

#[test]
fn real_scans_say_when_skipped() {
    let links = Links {
        fig_dir: Path::new("docs/results"),
        out: Path::new("docs/results.md"),
    };
    assert_eq!(
        real_scans_section(&[], &["intel", "csail"], &links),
        "\n## Real scans (Radish CARMEN logs)\n\nSkipped: the logs were not found (`--carmen-dir`).\n\n"
    );
    let d = data();
    let s = real_scans_section(&d.real, &[], &links);
    assert!(s.contains("- `intel`: 20 scans, 42 m² free; [map](results/map_intel.png), [CDF](results/cdf_trans_intel.svg)\n"), "{s}");
}

#[test]
fn the_sweep_table_and_its_check() {
    let d = data();
    let s = sensitivity_section(&d.sweep);
    assert!(
        s.contains("| 0.5 | 40% | 1.88±0.38 / 0.05±0.05 | 1.38±0.28 / 0.05±0.05 | -0.50 | 1.25±0.25 / 0.05±0.05 | -0.62 |\n"),
        "{s}"
    );
    // The advisor's table: nothing to replay at P = 0; at P = 0.5 its drop, predicted
    // 1.40 → 1.20 m, measured as VO without snack (1.88 → 1.38 m).
    assert!(
        s.contains("| 0.0 | none | none | 0.90 | 1.25 | — | — |\n"),
        "{s}"
    );
    assert!(
        s.contains(
            "| 0.5 | drop snack | drop snack | 1.40 → 1.20 | 1.88 → 1.38 | -0.20 | -0.50 |\n"
        ),
        "{s}"
    );
    assert!(
        s.ends_with("At P = 0.5 the advisor says: Drop `snack`.\n"),
        "{s}"
    );
    let mut c = String::new();
    check_snack(&mut c, &d.abl.value, &d.sweep);
    assert_eq!(
        c,
        "- ✅ agrees: removing the over-abstract `snack` helps VO (default confusion rates) — Δ e_trans -0.25 m; `snack` reports 40% correct\n\
         - ✅ agrees: removing `snack` (unlabel) helps once it is confused often enough — first at P = 0.5 in the sweep (Δ e_trans -0.50 m, `snack` reports 40% correct)\n\
         - ✅ agrees: removing `snack` (remove: its footprints gone too) helps once it is confused often enough — first at P = 0.5 in the sweep (Δ e_trans -0.62 m, `snack` reports 40% correct)\n\
         - ✅ agrees: the advisor finds the `snack` problem by itself (P = 0.5) — its top suggestion: drop snack\n"
    );
}

#[test]
fn timing_rows() {
    let d = data();
    assert_eq!(
        timing_row("UG/UA", Some(300.0), &d.worlds[0].paper, 360),
        "| UG/UA | 0.3 | 1.2 | 0.1 | 10 | 20 | 151 | 30 | 40 | 9 |\n"
    );
    assert_eq!(
        timing_row("intel", None, &d.real[0].paper, 180),
        "| intel | — | 1.2 | 0.1 | 10 | 20 | 76 | — | — | 7 |\n"
    );
}

#[test]
fn answers_rows_follow_the_papers_rows() {
    let links = Links {
        fig_dir: Path::new("docs/results"),
        out: Path::new("docs/results.md"),
    };
    let (o, d) = (options(), data());
    let s = simulated_worlds_section(&o, &d.worlds, &links);
    let rows: Vec<&str> = s
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| method"))
        .map(|l| l.split(" | ").next().unwrap())
        .take(7)
        .collect();
    assert_eq!(
        rows,
        [
            "| MCL",
            "| CBGL",
            "| VLG-Loc (VO)",
            "| VLG-Loc (VS)",
            "| MCL refined",
            "| VLG-Loc (VO) rescore",
            "| VLG-Loc (VS) refined"
        ]
    );
    // The paper's rows are those of the paper's report alone.
    let paper: Vec<&EvalReport> = d.worlds.iter().map(|w| &w.paper.value).collect();
    assert!(s.contains(&paper_table(&paper, &Method::ALL)[..]));
    let real = real_scans_section(&d.real, &[], &links);
    assert!(
        real.contains("| MCL refined | 0.05±0.01 / 0.05±0.05 |\n"),
        "{real}"
    );
}

#[test]
fn the_answers_section_checks_the_goals() {
    let d = data();
    let s = answers_section(&outcome(&d, &[]));
    // VO: k = 2 of the paper's methods, median 0.5 · 3 · 1.25; rescore k = 1 at 0.3×.
    assert!(s.contains("| UG/UA | 1.88 | 0.38 | 0.20 | ✅ |\n"), "{s}");
    assert!(
        s.contains("| intel | MCL → MCL refined | 0.250 → 0.050 | 2/2 → 2/2 | 0 |\n"),
        "{s}"
    );
    assert!(
        s.contains("| MCL refined | 50% (1/2); 0%; 100% (1/1) |"),
        "{s}"
    );
    assert!(s.contains(
        "- ✅ met: VO rescore within 0.5× the paper's VO median on every world — 6 worlds"
    ));
    assert!(s.contains("- ✅ met: refined MCL on the real logs: median ≤ 0.05 m and no frame leaves 0.5 m — intel 0.050 m (0 left)\n"), "{s}");
    assert!(s.contains("- ❌ not met: at least 80% inside the 3-σ ellipsoid for every answer and dataset — short: MCL refined in UG/UA 50%"), "{s}");
    // The calibration table has a column per world and log.
    assert!(
        s.contains(
            "| method | UG/UA | UG/DA | DG/UA | DG/DA | Retail | Retail (subst.) | intel |\n"
        ),
        "{s}"
    );
}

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
