//! The real scans' section: the scan-only methods and refined MCL on the CARMEN logs, or
//! why they were skipped.

use crate::eval::report::{median_table, paper_table};
use crate::eval::results::links::Links;
use crate::eval::results::outcome::{Evaluated, REAL_ANSWERS, REAL_METHODS};
use crate::eval::run::{EvalReport, Method};
use std::fmt::Write as _;

/// The scan-only methods on the CARMEN logs, or why they were skipped.
pub(super) fn real_scans_section(
    real: &[Evaluated],
    real_missing: &[&str],
    links: &Links,
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "\n## Real scans (Radish CARMEN logs)\n");
    if real.is_empty() {
        let _ = writeln!(s, "Skipped: the logs were not found (`--carmen-dir`).\n");
        return s;
    }
    let _ = writeln!(
        s,
        "Scan-only methods on real sensor noise: the map is built from the corrected poses (mapping with known poses), which are also the ground truth; 180° field of view.\n"
    );
    let both: Vec<EvalReport> = real.iter().map(Evaluated::both).collect();
    let rs: Vec<&EvalReport> = both.iter().collect();
    let rows: Vec<Method> = REAL_METHODS.iter().chain(&REAL_ANSWERS).copied().collect();
    s.push_str(&paper_table(&rs, &rows));
    s.push('\n');
    s.push_str(&median_table(&rs, &rows));
    let _ = writeln!(s);
    for e in real {
        let (log, r) = (&e.name, &e.paper);
        let _ = writeln!(
            s,
            "- `{log}`: {} scans, {:.0} m² free; [map]({}), [CDF]({})",
            r.value.frames_available,
            r.value.free_area_m2,
            links.to(&format!("map_{log}.png")),
            links.to(&format!("cdf_trans_{log}.svg"))
        );
    }
    for m in real_missing {
        let _ = writeln!(s, "- `{m}`: not found, skipped");
    }
    s
}
