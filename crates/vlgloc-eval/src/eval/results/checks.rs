//! The checks of the results, each a line "✅ …" or "❌ …" with its evidence: the paper's
//! pattern (its section, [`pattern_section`]) and the answers' goals (the end of the
//! answers' section, [`goals_checked`]).

use crate::eval::ablate::AblationReport;
use crate::eval::results::outcome::{Evaluated, Outcome, SweepPoint, refinement_pair};
use crate::eval::run::Method;
use std::fmt::Write as _;
use vlgloc_sim::sim::world::Env;

/// The goals of the answers: VO rescore at most half the paper's VO median
/// error on every world, refined MCL's median on the real logs at most 5 cm, and at least
/// 80% of the frames inside the answer's 3-σ ellipsoid.
pub(super) const GOAL_VO_RATIO: f64 = 0.5;
pub(super) const GOAL_REAL_MEDIAN_M: f64 = 0.05;
pub(super) const GOAL_CALIBRATION: f64 = 0.8;

fn check(s: &mut String, ok: bool, what: &str, evidence: String) {
    let _ = writeln!(
        s,
        "- {} {what} — {evidence}",
        if ok { "✅ agrees:" } else { "❌ differs:" }
    );
}

/// Automatic checks of the paper's pattern.
pub(super) fn pattern_section(r: &Outcome) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "\n## The paper's pattern, checked\n");
    check_scan_methods_fail(&mut s, r);
    check_vo_prefers_distinct_appearance(&mut s, r);
    check_vs_is_best(&mut s, r);
    check_all_poor_in_ug_ua(&mut s, r);
    check_snack(&mut s, &r.abl.value, r.sweep);
    s
}

fn check_scan_methods_fail(s: &mut String, r: &Outcome) {
    for env in [Env::UgUa, Env::UgDa] {
        let (a, b) = (r.e_trans(env, Method::Mcl), r.e_trans(env, Method::Cbgl));
        check(
            s,
            a > 1.0 && b > 1.0,
            &format!("scan methods fail by metres in {}", env.title()),
            format!("MCL {a:.2} m, CBGL {b:.2} m"),
        );
    }
}

fn check_vo_prefers_distinct_appearance(s: &mut String, r: &Outcome) {
    let pairs = [
        (Env::UgDa, Env::UgUa),
        (Env::DgDa, Env::DgUa),
        (Env::RetailSubst, Env::Retail),
    ];
    for (da, ua) in pairs {
        let (x, y) = (r.e_trans(da, Method::Vo), r.e_trans(ua, Method::Vo));
        check(
            s,
            x < y,
            &format!(
                "VO is better with distinct appearance ({} vs {})",
                da.title(),
                ua.title()
            ),
            format!("{x:.2} m vs {y:.2} m"),
        );
    }
}

fn check_vs_is_best(s: &mut String, r: &Outcome) {
    for env in [Env::UgDa, Env::DgUa, Env::DgDa, Env::Retail] {
        let vs = r.e_trans(env, Method::Vs);
        let best = Method::ALL
            .iter()
            .map(|&m| (m, r.e_trans(env, m)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .expect("methods");
        check(
            s,
            best.0 == Method::Vs,
            &format!("VS is best in {}", env.title()),
            format!("VS {vs:.2} m; best {} {:.2} m", best.0.title(), best.1),
        );
    }
}

fn check_all_poor_in_ug_ua(s: &mut String, r: &Outcome) {
    let worst_ok = Method::ALL.iter().all(|&m| r.e_trans(Env::UgUa, m) > 2.0);
    check(
        s,
        worst_ok,
        "everything is poor in UG/UA",
        Method::ALL
            .iter()
            .map(|&m| format!("{} {:.2} m", m.title(), r.e_trans(Env::UgUa, m)))
            .collect::<Vec<_>>()
            .join(", "),
    );
}

/// Removing the over-abstract `snack`: at the default rates (ablation) and in the sweep.
pub(super) fn check_snack(s: &mut String, a: &AblationReport, sweep: &[SweepPoint]) {
    if let Some(r) = a.rows.iter().find(|r| r.label == "snack") {
        check(
            s,
            r.delta_trans_m < 0.0,
            "removing the over-abstract `snack` helps VO (default confusion rates)",
            format!(
                "Δ e_trans {:+.2} m; `snack` reports {:.0}% correct",
                r.delta_trans_m,
                100.0 * r.precision.unwrap_or(f64::NAN)
            ),
        );
    }
    check_exclusion_helps(s, sweep, "unlabel", |p| &p.without_snack);
    check_exclusion_helps(s, sweep, "remove: its footprints gone too", |p| {
        &p.without_snack_removed
    });
    if let Some(p) = sweep.last() {
        let top = p.advisor.ranked.first();
        check(
            s,
            top.is_some_and(|(_, l)| l.iter().any(|l| l == "snack")),
            &format!(
                "the advisor finds the `snack` problem by itself (P = {:.1})",
                p.p
            ),
            match top {
                Some((k, l)) => format!("its top suggestion: {k} {}", l.join(" / ")),
                None => "no suggestion".into(),
            },
        );
    }
}

/// Whether excluding `snack` (in one exclude mode, `without`) helps at some rate of the sweep.
fn check_exclusion_helps(
    s: &mut String,
    sweep: &[SweepPoint],
    mode: &str,
    without: fn(&SweepPoint) -> &crate::eval::run::MethodSummary,
) {
    let delta = |p: &SweepPoint| without(p).e_trans.mean - p.with_snack.e_trans.mean;
    let first = sweep.iter().find(|p| delta(p) < 0.0);
    check(
        s,
        first.is_some(),
        &format!("removing `snack` ({mode}) helps once it is confused often enough"),
        match first {
            Some(p) => format!(
                "first at P = {:.1} in the sweep (Δ e_trans {:+.2} m, `snack` reports {:.0}% correct)",
                p.p,
                delta(p),
                100.0 * p.snack_precision
            ),
            None => "not at any rate of the sweep".into(),
        },
    );
}

/// The answers' goals: VO rescore within [`GOAL_VO_RATIO`] of the paper's VO on every world
/// (`vo_ok` on `vo_worlds` worlds), refined MCL on the `real` logs (`real_ok`), and every
/// (answer, dataset, share) of `calibrated` at least [`GOAL_CALIBRATION`].
pub(super) fn goals_checked(
    s: &mut String,
    real: &[Evaluated],
    vo_ok: bool,
    vo_worlds: usize,
    real_ok: bool,
    calibrated: &[(Method, String, f64)],
) {
    let _ = writeln!(s, "\n### Goals, checked\n");
    check_goal(
        s,
        vo_ok && vo_worlds > 0,
        &format!("VO rescore within {GOAL_VO_RATIO}× the paper's VO median on every world"),
        format!("{vo_worlds} worlds; see the first table"),
    );
    check_goal(
        s,
        real_ok,
        &format!(
            "refined MCL on the real logs: median ≤ {GOAL_REAL_MEDIAN_M} m and no frame leaves {} m",
            crate::eval::metrics::SUCCESS_TRANS_M
        ),
        real.iter()
            .filter_map(|e| {
                refinement_pair(e, Method::Mcl, Method::MclRefined)
                    .map(|p| format!("{} {:.3} m ({} left)", e.title(), p.median_after, p.left))
            })
            .collect::<Vec<_>>()
            .join(", "),
    );
    let short: Vec<String> = calibrated
        .iter()
        .filter(|c| c.2 < GOAL_CALIBRATION)
        .map(|(m, d, share)| format!("{} in {d} {:.0}%", m.title(), 100.0 * share))
        .collect();
    check_goal(
        s,
        !calibrated.is_empty() && short.is_empty(),
        &format!(
            "at least {:.0}% inside the 3-σ ellipsoid for every answer and dataset",
            100.0 * GOAL_CALIBRATION
        ),
        if short.is_empty() {
            format!("{} (answer, dataset) pairs", calibrated.len())
        } else {
            format!("short: {}", short.join(", "))
        },
    );
}

fn check_goal(s: &mut String, ok: bool, what: &str, evidence: String) {
    let _ = writeln!(
        s,
        "- {} {what} — {evidence}",
        if ok { "✅ met:" } else { "❌ not met:" }
    );
}
