//! The timings' section: each dataset's simulation, preparation and per-frame times of the
//! paper's methods, then of the answers, and the studies' totals.

use crate::eval::results::outcome::{Outcome, Timed};
use crate::eval::run::{EvalReport, Method};
use std::fmt::Write as _;

pub(super) fn timings_section(r: &Outcome) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "\n## Timings\n");
    let _ = writeln!(
        s,
        "Wall-clock on the 2-core machine (shared with other work, so indicative). \"prepare\": map loading, visibility table, likelihood field and CBGL's distance field and lines. Per-frame times are means. CBGL's rule of thumb (Filotheou et al.): about 10 µs × free area [m²] × rays per query.\n"
    );
    s.push_str("| dataset | sim [s] | prepare [s] | table cell [m] | MCL [ms] | CBGL [ms] | CBGL rule of thumb [ms] | VO [ms] | VS [ms] | total [s] |\n|---|---|---|---|---|---|---|---|---|---|\n");
    for w in r.worlds {
        s.push_str(&timing_row(w.title(), w.sim_ms, &w.paper, 360));
    }
    for e in r.real {
        let rays = if e.name == "csail" { 361 } else { 180 };
        s.push_str(&timing_row(&e.name, None, &e.paper, rays));
    }
    let _ = writeln!(
        s,
        "\nThe answers on the same frames and hypotheses (per-frame means; \"total\" is their run, after the paper's methods):\n"
    );
    s.push_str("| dataset | MCL refined [ms] | VO rescore [ms] | VS refined [ms] | total [s] |\n|---|---|---|---|---|\n");
    for e in r.worlds.iter().chain(r.real) {
        s.push_str(&answers_timing_row(e.title(), &e.answers));
    }
    let _ = writeln!(
        s,
        "\nAblation: {:.0} s ({} labels + baseline); sensitivity sweep: {:.0} s; everything: {:.1} min.\n",
        r.abl.ms / 1e3,
        r.abl.value.rows.len(),
        r.sweep_ms / 1e3,
        r.total_ms / 60e3
    );
    s
}

/// One dataset's row of the timings table; `rays` per scan for CBGL's rule of thumb.
pub(super) fn timing_row(
    name: &str,
    sim_ms: Option<f64>,
    r: &Timed<EvalReport>,
    rays: usize,
) -> String {
    let t = |m: Method| {
        r.value
            .summary(m)
            .map_or("—".to_string(), |x| format!("{:.0}", x.time_ms_mean))
    };
    format!(
        "| {name} | {} | {:.1} | {} | {} | {} | {:.0} | {} | {} | {:.0} |\n",
        sim_ms.map_or("—".into(), |v| format!("{:.1}", v / 1e3)),
        r.value.prepare_ms / 1e3,
        r.value.table_cell_m.map_or("—".into(), |c| format!("{c}")),
        t(Method::Mcl),
        t(Method::Cbgl),
        10e-3 * r.value.free_area_m2 * rays as f64,
        t(Method::Vo),
        t(Method::Vs),
        r.ms / 1e3
    )
}

/// One dataset's row of the answers' timings.
fn answers_timing_row(name: &str, r: &Timed<EvalReport>) -> String {
    let t = |m: Method| {
        r.value
            .summary(m)
            .map_or("—".to_string(), |x| format!("{:.0}", x.time_ms_mean))
    };
    format!(
        "| {name} | {} | {} | {} | {:.0} |\n",
        t(Method::MclRefined),
        t(Method::VoRescore),
        t(Method::VsRefined),
        r.ms / 1e3
    )
}
