//! The answers' section ("Beyond the paper: the answers a robot acts on"): VO rescore
//! against the paper's VO, what refinement does to MCL and VS, the calibration of the
//! answers' covariances, and their goals checked ([`crate::eval::results::checks`]).

use crate::eval::results::checks::{
    GOAL_CALIBRATION, GOAL_REAL_MEDIAN_M, GOAL_VO_RATIO, goals_checked,
};
use crate::eval::results::outcome::{Evaluated, Outcome, refinement_pair};
use crate::eval::run::Method;
use std::fmt::Write as _;

/// The answers against their goals: VO rescore against the paper's VO, what refinement
/// does to MCL and VS, and how often the truth lies inside the answer's 3-σ ellipsoid.
pub(super) fn answers_section(r: &Outcome) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "\n## Beyond the paper: the answers a robot acts on\n");
    let _ = writeln!(
        s,
        "The localizer's default answers (the last rows of the tables above) on the same frames and hypotheses as the paper's methods. Goals: VO with the new estimator at most {GOAL_VO_RATIO}× the paper's VO median e_trans on every world; refined MCL on the real logs with a median e_trans ≤ {GOAL_REAL_MEDIAN_M} m, and the frames within {} m staying within; at least {:.0}% of the frames inside the answer's 3-σ ellipsoid.\n",
        crate::eval::metrics::SUCCESS_TRANS_M,
        100.0 * GOAL_CALIBRATION
    );
    let (vo_ok, vo_worlds) = vo_rescore_table(&mut s, r.worlds);
    let real_ok = refinement_table(&mut s, r);
    let calibrated = calibration_table(&mut s, r);
    goals_checked(&mut s, r.real, vo_ok, vo_worlds, real_ok, &calibrated);
    s
}

/// VO rescore's median e_trans against the paper's VO on each world; whether every world
/// meets the goal, and how many worlds had both.
fn vo_rescore_table(s: &mut String, worlds: &[Evaluated]) -> (bool, usize) {
    let median = |e: &Evaluated, m: Method| {
        e.paper
            .value
            .summary(m)
            .or_else(|| e.answers.value.summary(m))
            .filter(|x| x.e_trans.n > 0)
            .map(|x| x.e_trans.median)
    };

    let _ = writeln!(
        s,
        "### VO: the rescore estimator against the paper's average of the ties\n"
    );
    s.push_str("| world | VO median e_trans [m] | VO rescore median e_trans [m] | ratio | goal |\n|---|---|---|---|---|\n");
    let mut vo_ok = true;
    let mut vo_worlds = 0;
    for w in worlds {
        let (Some(a), Some(b)) = (median(w, Method::Vo), median(w, Method::VoRescore)) else {
            continue;
        };
        let ratio = b / a;
        let ok = ratio <= GOAL_VO_RATIO;
        vo_ok &= ok;
        vo_worlds += 1;
        let _ = writeln!(
            s,
            "| {} | {a:.2} | {b:.2} | {ratio:.2} | {} |",
            w.title(),
            if ok { "✅" } else { "❌" }
        );
    }
    (vo_ok, vo_worlds)
}

/// MCL and VS before and after refinement on every dataset; whether refined MCL meets its
/// goal on the real logs (false without them).
fn refinement_table(s: &mut String, r: &Outcome) -> bool {
    let _ = writeln!(s, "\n### Refinement\n");
    let _ = writeln!(
        s,
        "Median e_trans of the sampled argmax and of its refinement; frames within {} m before → after, and how many of those that were within left it.\n",
        crate::eval::metrics::SUCCESS_TRANS_M
    );
    s.push_str(
        "| dataset | method | median e_trans [m] | within 0.5 m | left |\n|---|---|---|---|---|\n",
    );
    let mut real_ok = !r.real.is_empty();
    for e in r.worlds.iter().chain(r.real) {
        for (before, after) in [
            (Method::Mcl, Method::MclRefined),
            (Method::Vs, Method::VsRefined),
        ] {
            let Some(p) = refinement_pair(e, before, after) else {
                continue;
            };
            if e.env.is_none() && after == Method::MclRefined {
                real_ok &= p.median_after <= GOAL_REAL_MEDIAN_M && p.left == 0;
            }
            let _ = writeln!(
                s,
                "| {} | {} → {} | {:.3} → {:.3} | {}/{n} → {}/{n} | {} |",
                e.title(),
                before.title(),
                after.title(),
                p.median_before,
                p.median_after,
                p.within_before,
                p.within_after,
                p.left,
                n = p.frames
            );
        }
    }
    real_ok
}

/// The share of frames inside each answer's 3-σ ellipsoid on each dataset; the
/// (answer, dataset, share) of every cell with a covariance.
fn calibration_table(s: &mut String, r: &Outcome) -> Vec<(Method, String, f64)> {
    let _ = writeln!(s, "\n### Calibration of the covariance\n");
    let _ = writeln!(
        s,
        "Share of frames whose truth lies inside the answer's 3-σ ellipsoid over (x, y, θ), i.e. at Mahalanobis distance ≤ 3 under the answer's `covariance` (θ on the circle: the nearest turn of the heading error); a Gaussian would put 97% inside. Goal ≥ {:.0}%. The covariance is the answer's mode's unless the answer is flagged `ambiguous`; then (argmax and refined answers; rescore's covariance spans its candidates already) the other modes among the best 2,000 hypotheses add their second moment about the answer, weighted by their shares, so an answer in the wrong one of the modes can still be honest about its error. A refined answer's modes are weighed by the optima their refinements reached (Laplace's approximation, the scan counted over 30 independent beams), not by the samples that fell in them. The second figure is the share under the mode's covariance alone (the covariance before ambiguous answers spanned their modes), the third the share among the answers not flagged ambiguous.\n",
        100.0 * GOAL_CALIBRATION
    );
    let columns: Vec<&Evaluated> = r.worlds.iter().chain(r.real).collect();
    let _ = write!(s, "| method |");
    for c in &columns {
        let _ = write!(s, " {} |", c.title());
    }
    let _ = write!(s, "\n|---|");
    for _ in &columns {
        s.push_str("---|");
    }
    s.push('\n');
    let mut calibrated = vec![];
    for m in Method::ANSWERS {
        let _ = write!(s, "| {} |", m.title());
        for c in &columns {
            match c.answers.value.summary(m) {
                Some(x) if x.with_covariance > 0 => {
                    let share = x.calibration().expect("frames with a covariance");
                    calibrated.push((m, c.title().to_string(), share));
                    let _ = write!(
                        s,
                        " {:.0}% ({}/{}); {:.0}%; {} |",
                        100.0 * share,
                        x.inside_3_sigma,
                        x.with_covariance,
                        100.0 * x.inside_3_sigma_of_mode as f64 / x.with_covariance as f64,
                        if x.unambiguous > 0 {
                            format!(
                                "{:.0}% ({}/{})",
                                100.0 * x.unambiguous_inside_3_sigma as f64 / x.unambiguous as f64,
                                x.unambiguous_inside_3_sigma,
                                x.unambiguous
                            )
                        } else {
                            "— (0)".to_string()
                        }
                    );
                }
                _ => s.push_str(" — |"),
            }
        }
        s.push('\n');
    }
    calibrated
}
