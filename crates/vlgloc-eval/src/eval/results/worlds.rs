//! The simulated worlds' section: this reproduction's tables beside the paper's
//! ([`PAPER_TABLE`]) with the answers' rows below, the bar charts, and one row per world
//! with its size and figures.

use crate::eval::report::{median_table, paper_table};
use crate::eval::results::links::Links;
use crate::eval::results::options::EvalAllOptions;
use crate::eval::results::outcome::Evaluated;
use crate::eval::run::{EvalReport, Method};
use std::fmt::Write as _;

/// Below the simulated worlds' tables: what their last rows are.
const ANSWERS_NOTE: &str = "The rows after the paper's four are beyond the paper: the localizer's default answers on the same frames and hypotheses. *MCL refined* and *VLG-Loc (VS) refined* refine the argmax on the continuous pose (Levenberg–Marquardt on the scan's likelihood field, the vision term held at its value); *VLG-Loc (VO) rescore* rescores the near-ties with more rays, walls occluding and a detection model that counts what was not reported (`--estimator rescore`, the vision default). The paper's rows keep its estimators (`--estimator ties`, argmax, `--no-refine`). Goals and the covariances' calibration: [Beyond the paper](#beyond-the-paper-the-answers-a-robot-acts-on).";

/// The paper's Table (translational / rotational error, mean ± std), for comparison.
pub const PAPER_TABLE: &str = "| method | UG/UA | UG/DA | DG/UA | DG/DA | Retail | Retail (subst.) |
|---|---|---|---|---|---|---|
| MCL | 6.94±3.71 / 1.82±1.05 | 3.39±4.01 / 1.29±1.48 | 2.15±3.49 / 0.62±1.04 | 2.26±3.89 / 0.61±1.05 | 1.97±2.05 / 1.01±1.11 | 0.69±1.11 / 0.42±0.94 |
| CBGL | 6.90±3.99 / 1.69±1.10 | 3.62±4.10 / 1.17±1.25 | 1.68±2.91 / 0.70±1.01 | 2.11±3.43 / 0.64±0.89 | 2.31±1.98 / 1.26±1.14 | 1.97±1.81 / 1.02±1.06 |
| VLG-Loc (VO) | 11.62±3.89 / 1.78±0.76 | 1.08±0.62 / 0.24±0.14 | 2.36±2.22 / 0.63±0.76 | 1.65±1.96 / 0.33±0.51 | 1.08±0.78 / 0.46±0.49 | 0.43±0.23 / 0.17±0.16 |
| VLG-Loc (VS) | 9.39±3.53 / 1.82±1.05 | 0.21±0.28 / 0.03±0.03 | 0.67±1.69 / 0.21±0.72 | 0.62±1.43 / 0.12±0.44 | 0.52±0.92 / 0.19±0.52 | 0.18±0.41 / 0.09±0.42 |
";

/// The tables of the simulated worlds beside the paper's, the bar charts and one row per
/// world with its size and figures.
pub(super) fn simulated_worlds_section(
    o: &EvalAllOptions,
    worlds: &[Evaluated],
    links: &Links,
) -> String {
    let mut s = String::new();
    let both: Vec<EvalReport> = worlds.iter().map(Evaluated::both).collect();
    let reports: Vec<&EvalReport> = both.iter().collect();
    let rows: Vec<Method> = Method::ALL
        .iter()
        .chain(&Method::ANSWERS)
        .copied()
        .collect();
    let _ = writeln!(s, "## Simulated worlds\n");
    let _ = writeln!(
        s,
        "Translational error [m] / rotational error [rad], mean ± std (this reproduction):\n"
    );
    s.push_str(&paper_table(&reports, &rows));
    let _ = writeln!(s, "\nThe paper's table, for comparison:\n");
    s.push_str(PAPER_TABLE);
    let _ = writeln!(
        s,
        "\nMedian e_trans / median e_rot (share of frames within {} m and {} rad):\n",
        crate::eval::metrics::SUCCESS_TRANS_M,
        crate::eval::metrics::SUCCESS_ROT_RAD
    );
    s.push_str(&median_table(&reports, &rows));
    let _ = writeln!(s, "\n{ANSWERS_NOTE}");
    let _ = writeln!(
        s,
        "\n![translational error]({}) ![rotational error]({})\n",
        links.to("bars_trans.svg"),
        links.to("bars_rot.svg")
    );
    let _ = writeln!(
        s,
        "| world | size | free area | labels (footprints) | map | error CDFs |\n|---|---|---|---|---|---|"
    );
    for w in worlds {
        let Some(env) = &w.env else { continue };
        let r = &w.paper;
        let ds_dir = o.work.join(env.name());
        let (labels, fps) = vlgloc_core::map::MapDir::load(&ds_dir.join("map"))
            .map(|m| (m.footprints.labels().len(), m.footprints.footprints.len()))
            .unwrap_or((0, 0));
        let w = vlgloc_sim::sim::world::generate(*env);
        let _ = writeln!(
            s,
            "| {} (`{}`) | {:.0} m × {:.0} m | {:.0} m² | {labels} ({fps}) | [map]({}) | [trans]({}) [rot]({}) |",
            env.title(),
            env.name(),
            w.floor.width(),
            w.floor.height(),
            r.value.free_area_m2,
            links.to(&format!("map_{}.png", env.name())),
            links.to(&format!("cdf_trans_{}.svg", env.name())),
            links.to(&format!("cdf_rot_{}.svg", env.name())),
        );
    }
    s
}
