//! A vision-only estimator better than averaging the ties: rescore the near-ties under a
//! detection model that also uses what the cameras did *not* report.
//!
//! The paper's score S(x) = Σ_i |L_i ∩ L̄_i(x)| only counts agreements, so every pose that
//! sees the reported labels — and anything else besides — ties at the maximum, and the tie
//! set is a large region (its average is the paper's estimate). This second stage takes the
//! hypotheses within one unit of S_max (at most [`RescoreParams::max_candidates`], chosen by
//! the modes' unbiased tie-break), casts more rays per camera exactly, with walls of the
//! occupancy grid occluding the cameras as they occlude a real camera, and scores each
//! candidate under a per-label detection model (labels are reported independently):
//!
//! - a label the map predicts at range r and the camera reported: log p_d(r);
//! - predicted but not reported: log(1 − p_d(r)) — a label close by that nobody reported
//!   is evidence against the pose, one far away hardly any;
//! - reported but not predicted: log ε (a false positive or a misplaced footprint);
//!
//! with p_d(r) falling linearly from `p_near` (up to `near_m`) to `p_far` at the camera's
//! range. The estimate is the mean of the candidates weighted by exp(log L − max), its
//! covariance their weighted covariance, and the modes are formed with these weights.
//! Measured against `ties` on the simulated worlds: see docs/results.md.

use crate::geometry::Pose2f;
use crate::map::LabelId;
use crate::mcl::modes::tie_rank;
use crate::visibility::RigRays;
use crate::visibility::exact::ExactVisibility;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The camera detection model of the rescoring.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DetectionModel {
    /// Probability of reporting a visible label up to `near_m`.
    pub p_near: f64,
    pub near_m: f64,
    /// … and at the camera's max range.
    pub p_far: f64,
    /// Probability of reporting a label that is not in view.
    pub false_positive: f64,
}

impl Default for DetectionModel {
    fn default() -> Self {
        DetectionModel {
            p_near: 0.9,
            near_m: 3.0,
            p_far: 0.5,
            false_positive: 0.05,
        }
    }
}

impl DetectionModel {
    pub fn p_detect(&self, range_m: f64, max_range_m: f64) -> f64 {
        let span = (max_range_m - self.near_m).max(1e-9);
        let t = ((range_m - self.near_m) / span).clamp(0.0, 1.0);
        self.p_near + t * (self.p_far - self.p_near)
    }
}

/// Settings of the rescoring estimator.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RescoreParams {
    pub rays_per_camera: usize,
    /// Candidates: hypotheses with S ≥ S_max − `levels`.
    pub levels: u16,
    pub max_candidates: usize,
    pub model: DetectionModel,
}

impl Default for RescoreParams {
    fn default() -> Self {
        RescoreParams {
            rays_per_camera: 30,
            levels: 1,
            max_candidates: 8_000,
            model: DetectionModel::default(),
        }
    }
}

/// The candidates of the rescoring: hypotheses with S ≥ S_max − `levels`, at most `max` of
/// them, picked by [`tie_rank`] (so a large set is sampled evenly, not by grid row).
pub fn rescore_candidates(scores: &[u16], levels: u16, max: usize) -> Vec<usize> {
    let smax = scores.par_iter().copied().max().unwrap_or(0);
    let floor = smax.saturating_sub(levels);
    let mut pool: Vec<usize> = (0..scores.len())
        .into_par_iter()
        .filter(|&i| scores[i] >= floor)
        .collect();
    if pool.len() > max {
        pool.select_nth_unstable_by_key(max, |&i| tie_rank(i));
        pool.truncate(max);
    }
    pool.sort_unstable();
    pool
}

/// log L of each candidate under the detection model: `observed[i]` are camera i's reported
/// labels, `footprint_label[f]` footprint f's label ([`LabelId::NONE`]: an excluded label,
/// which blocks the rays but is neither expected nor reported); `vis` should let walls
/// occlude.
pub fn rescore(
    vis: &ExactVisibility,
    rays: &RigRays,
    observed: &[Vec<LabelId>],
    footprint_label: &[LabelId],
    model: &DetectionModel,
    candidates: &[Pose2f],
) -> Vec<f64> {
    let log_fp = model.false_positive.max(1e-12).ln();
    candidates
        .par_iter()
        .map_init(Vec::new, |seen: &mut Vec<(LabelId, f32)>, &pose| {
            let mut total = 0.0;
            for (cam, obs) in rays.cameras.iter().zip(observed) {
                seen.clear();
                let o = cam.origin(pose);
                for &yaw in &cam.yaws_rad {
                    let r = vis.cast(o, pose.theta + yaw, cam.max_range_m);
                    if let Some(&l) = footprint_label.get(r.hit as usize)
                        && l != LabelId::NONE
                    {
                        match seen.iter_mut().find(|s| s.0 == l) {
                            Some(s) => s.1 = s.1.min(r.distance_m),
                            None => seen.push((l, r.distance_m)),
                        }
                    }
                }
                let max_range = cam.max_range_m as f64;
                for &(l, r) in seen.iter() {
                    let p = model
                        .p_detect(r as f64, max_range)
                        .clamp(1e-12, 1.0 - 1e-12);
                    total += if obs.contains(&l) {
                        p.ln()
                    } else {
                        (1.0 - p).ln()
                    };
                }
                total += log_fp
                    * obs
                        .iter()
                        .filter(|l| !seen.iter().any(|s| s.0 == **l))
                        .count() as f64;
            }
            total
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::{Footprint, FootprintMap, Polygon};
    use crate::rig::Rig;
    use crate::visibility::scene::Scene;

    #[test]
    fn an_unreported_label_close_by_counts_against_a_pose() {
        // Two boxes east of the origin: "a" near (3 m), "b" far (9 m) behind a gap.
        let map = FootprintMap::new(vec![
            Footprint::new("a", "a", Polygon::rectangle([3.0, -0.4], [3.5, 0.4])),
            Footprint::new("b", "b", Polygon::rectangle([9.0, 1.0], [9.5, 3.0])),
        ]);
        let labels = map.label_table();
        let vis = ExactVisibility::new(&Scene::from_footprints(&map).unwrap());
        let mut rig = Rig::default();
        for c in &mut rig.cameras {
            c.rays = 30;
        }
        let rays = RigRays::from(&rig);
        let id = |n: &str| labels.id(n).unwrap();
        let facing_a = Pose2f {
            x: 0.0,
            y: 0.0,
            theta: 0.0,
        };
        let elsewhere = Pose2f {
            x: 0.0,
            y: 10.0,
            theta: 0.0,
        };
        let model = DetectionModel::default();
        let front_reports = |l: Vec<LabelId>| {
            let mut o = vec![vec![]; rig.cameras.len()];
            o[0] = l;
            o
        };
        // Reporting "a" from where "a" is ahead beats reporting it from nowhere near.
        let obs = front_reports(vec![id("a")]);
        let s = rescore(
            &vis,
            &rays,
            &obs,
            &labels.footprint_label,
            &model,
            &[facing_a, elsewhere],
        );
        assert!(s[0] > s[1], "{s:?}");
        // Reporting nothing while "a" is 3 m ahead: worse than at the empty pose.
        let none = vec![vec![]; rig.cameras.len()];
        let s = rescore(
            &vis,
            &rays,
            &none,
            &labels.footprint_label,
            &model,
            &[facing_a, elsewhere],
        );
        assert!(s[0] < s[1], "{s:?}");
        assert_eq!(s[1], 0.0);
        // "a" excluded (`--exclude-label a`): nobody can report it, so its being 3 m ahead
        // unreported is no evidence against the pose.
        let a_excluded = labels.footprint_labels_excluding(&[id("a")]);
        let excluded = rescore(
            &vis,
            &rays,
            &none,
            &a_excluded,
            &model,
            &[facing_a, elsewhere],
        );
        assert!(excluded[0] > s[0], "{excluded:?} against {s:?}");
        assert_eq!(excluded[1], 0.0);
        let both = labels.footprint_labels_excluding(&[id("a"), id("b")]);
        let excluded = rescore(&vis, &rays, &none, &both, &model, &[facing_a, elsewhere]);
        assert_eq!(excluded, vec![0.0, 0.0]);
    }

    #[test]
    fn candidates_are_the_near_ties_sampled_evenly() {
        let scores: Vec<u16> = (0..10_000)
            .map(|i| if i % 3 == 0 { 5 } else { (i % 5) as u16 })
            .collect();
        let c = rescore_candidates(&scores, 1, 1_000);
        assert_eq!(c.len(), 1_000);
        assert!(c.iter().all(|&i| scores[i] >= 4));
        assert!(c.windows(2).all(|w| w[0] < w[1]));
        let high = c.iter().filter(|&&i| i >= 5_000).count();
        assert!((350..650).contains(&high), "{high}");
    }
}
