//! Local refinement of a global estimate on the continuous pose.
//!
//! The global step picks among sampled hypotheses, so its answer is off by about the
//! sampling spacing. [`refine`] maximises the scan log-likelihood with bilinear distances
//! ([`ContinuousScan`]) by Levenberg–Marquardt on its Gauss–Newton model (iteratively
//! reweighted least squares on the beam end points' distances, each beam weighted by its
//! inlier responsibility). A step is taken only when it raises the likelihood and `admit`
//! accepts the new pose — the localizer uses it to keep the vision term's value: a step that
//! would leave the region where S(x) keeps the start's value is rejected. The Gauss–Newton
//! information at the optimum gives the refined covariance.

use crate::geometry::{Pose2, wrap_angle};
use crate::likelihood::scan::{ContinuousScan, LikelihoodField};
use crate::mcl::covariance::Covariance;
use serde::{Deserialize, Serialize};

/// Settings of the refinement.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RefineParams {
    /// Beams of the scan the refinement uses (evenly chosen, as for the global step).
    pub max_beams: usize,
    pub max_iterations: usize,
    /// Distinct modes refined (the best first); the best refined one is the answer.
    pub starts: usize,
    /// Stop when a step moves less than this (metres, and radians times 1 m).
    pub tolerance: f64,
    /// The largest distance from its start a refined pose may reach, metres: refinement
    /// polishes a mode, it does not search the map.
    pub max_shift_m: f64,
}

impl Default for RefineParams {
    fn default() -> Self {
        RefineParams {
            max_beams: 360,
            max_iterations: 50,
            starts: 3,
            tolerance: 1e-5,
            max_shift_m: 1.0,
        }
    }
}

/// A refined pose.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Refined {
    pub start: Pose2,
    pub pose: Pose2,
    /// log p(Z_s|x) with bilinear distances at the start and at the refined pose.
    pub start_log_likelihood: f64,
    pub log_likelihood: f64,
    pub iterations: usize,
    /// Steps rejected because they left the vision term's tie region.
    pub rejected_by_vision: usize,
    pub converged: bool,
    /// Σ_b w_b/σ² J_bᵀJ_b at the refined pose.
    #[serde(skip)]
    pub information: [[f64; 3]; 3],
}

impl Refined {
    /// The covariance of the refined pose: the inverse of the scan's information plus the
    /// `prior`'s (the global step's mode), so that a direction the scan cannot see (a long
    /// corridor) keeps the global step's uncertainty instead of becoming infinite.
    pub fn covariance(&self, prior: &Covariance) -> Option<Covariance> {
        self.tempered_covariance(prior, 1.0)
    }

    /// [`Self::covariance`] of the scan's likelihood raised to `temper`: the information
    /// scales by `temper`, the prior's does not.
    fn tempered_covariance(&self, prior: &Covariance, temper: f64) -> Option<Covariance> {
        let mut h = self.information.map(|row| row.map(|v| v * temper));
        if let Some(p) = prior.information() {
            for (i, row) in h.iter_mut().enumerate() {
                for (j, v) in row.iter_mut().enumerate() {
                    *v += p[i][j];
                }
            }
        }
        Covariance::from_information(h)
    }

    /// The log mass of this optimum by Laplace's approximation of ∫ p(Z_s|x)^τ·prior dx,
    /// τ = `temper`: τ·ℓ* + ½ ln det Σ*_τ, with Σ*_τ the inverse of τ·information plus the
    /// prior's. Tempering both terms keeps the mass unchanged when every beam is counted k
    /// times and τ divided by k; tempering ℓ* alone would favour, by ½ ln τ per direction,
    /// an optimum the scan constrains in fewer directions.
    pub fn laplace_log_mass(&self, prior: &Covariance, temper: f64) -> f64 {
        self.log_likelihood * temper
            + self
                .tempered_covariance(prior, temper)
                .map_or(f64::NEG_INFINITY, |c| 0.5 * c.determinant().ln())
    }

    /// [`Self::covariance`], and when the vision term held the refinement back (a step the
    /// scan wanted was refused, [`Self::rejected_by_vision`]) plus b·bᵀ, b the way on from
    /// the held pose to the scan's own optimum: the answer sits at the edge of the vision
    /// term's tie region, not at the scan's optimum, and the scan's information says
    /// nothing of how far the truth may be, which can be anywhere up to where the scan
    /// alone would go.
    pub fn covariance_with_hold(
        &self,
        field: &LikelihoodField,
        scan: &ContinuousScan,
        params: &RefineParams,
        prior: &Covariance,
    ) -> Option<Covariance> {
        let cov = self.covariance(prior)?;
        if self.rejected_by_vision == 0 {
            return Some(cov);
        }
        let free = refine(field, scan, self.pose, params, |_| true);
        Some(cov.plus(&Covariance::of_offset([
            free.pose.x - self.pose.x,
            free.pose.y - self.pose.y,
            wrap_angle(free.pose.theta - self.pose.theta),
        ])))
    }
}

/// Refine `start` by Levenberg–Marquardt on `scan`'s continuous likelihood; `admit(pose)`
/// may veto a step (it is asked only about poses that raise the likelihood).
pub fn refine(
    field: &LikelihoodField,
    scan: &ContinuousScan,
    start: Pose2,
    params: &RefineParams,
    mut admit: impl FnMut(&Pose2) -> bool,
) -> Refined {
    let mut pose = start;
    let mut d = scan.derivatives(field, &pose);
    let start_ll = d.log_likelihood;
    let mut mu = 1e-3;
    let mut iterations = 0;
    let mut rejected_by_vision = 0;
    let mut converged = scan.beams() == 0;
    while !converged && iterations < params.max_iterations {
        iterations += 1;
        let mut a = d.information;
        for (k, row) in a.iter_mut().enumerate() {
            // Marquardt's scaling, with a floor so a flat direction still damps.
            row[k] += mu * row[k].max(1e-6);
        }
        let Some(step) = solve3(a, d.gradient) else {
            break;
        };
        let candidate = Pose2::new(
            pose.x + step[0],
            pose.y + step[1],
            wrap_angle(pose.theta + step[2]),
        );
        let size = step[0].hypot(step[1]).max(step[2].abs());
        let within = candidate.distance_m(&start) <= params.max_shift_m;
        let next = within.then(|| scan.derivatives(field, &candidate));
        match next {
            Some(n) if n.log_likelihood > d.log_likelihood => {
                if admit(&candidate) {
                    pose = candidate;
                    d = n;
                    mu = (mu * 0.3).max(1e-9);
                    if size < params.tolerance {
                        converged = true;
                    }
                } else {
                    rejected_by_vision += 1;
                    mu *= 10.0;
                }
            }
            _ => {
                mu *= 10.0;
                if size < params.tolerance {
                    converged = true;
                }
            }
        }
        if mu > 1e8 {
            converged = true;
        }
    }
    Refined {
        start,
        pose,
        start_log_likelihood: start_ll,
        log_likelihood: d.log_likelihood,
        iterations,
        rejected_by_vision,
        converged,
        information: d.information,
    }
}

/// Solve the symmetric 3×3 system `a·x = b`.
fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let inv = crate::mcl::covariance::invert3(a)?;
    Some([0, 1, 2].map(|i| (0..3).map(|j| inv[i][j] * b[j]).sum()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::likelihood::scan::ScanModelParams;
    use crate::map::OccupancyGrid;
    use crate::map::occupancy::{FREE, OCCUPIED};
    use crate::observation::Scan;

    /// A 6 m × 4 m room at 5 cm with an L-shaped obstacle, and a scan taken from `truth` by
    /// casting against the occupied cells.
    fn room() -> OccupancyGrid {
        let mut g = OccupancyGrid::new_filled(120, 80, 0.05, [0.0, 0.0, 0.0], FREE);
        for c in 0..120 {
            for r in 0..80 {
                let wall = c == 0 || r == 0 || c == 119 || r == 79;
                let block = (30..34).contains(&c) && (20..50).contains(&r)
                    || (30..70).contains(&c) && (46..50).contains(&r);
                if wall || block {
                    let i = g.index(c, r);
                    g.cells[i] = OCCUPIED;
                }
            }
        }
        g
    }

    fn cast_scan(g: &OccupancyGrid, truth: Pose2, beams: usize) -> Scan {
        let inc = std::f64::consts::TAU / beams as f64;
        let ranges = (0..beams)
            .map(|i| {
                let a = truth.theta - std::f64::consts::PI + i as f64 * inc;
                let mut r = 0.0;
                while r < 10.0 {
                    r += 0.005;
                    let p = [truth.x + r * a.cos(), truth.y + r * a.sin()];
                    let (c, row) = ((p[0] / 0.05) as usize, (p[1] / 0.05) as usize);
                    if OccupancyGrid::is_occupied_value(g.cells[g.index(c, row)]) {
                        return Some(r);
                    }
                }
                None
            })
            .collect();
        Scan {
            angle_min: -std::f64::consts::PI,
            angle_increment: inc,
            range_min: 0.05,
            range_max: 10.0,
            ranges,
            pose: None,
        }
    }

    #[test]
    fn refinement_recovers_the_pose_from_a_sampled_neighbour() {
        let g = room();
        let field = LikelihoodField::new(&g, 2.0);
        let truth = Pose2::new(2.2, 1.3, 0.4);
        let scan = cast_scan(&g, truth, 360);
        let cs = ContinuousScan::new(&scan, &ScanModelParams::default(), 360);
        let start = Pose2::new(2.33, 1.21, 0.47);
        let r = refine(&field, &cs, start, &RefineParams::default(), |_| true);
        assert!(r.log_likelihood > r.start_log_likelihood);
        let e = r.pose.distance_m(&truth);
        assert!(e < 0.02, "refined error {e} m ({:?})", r);
        assert!(wrap_angle(r.pose.theta - truth.theta).abs() < 0.01);
        let cov = r.covariance(&Covariance::ZERO).unwrap();
        let sd = cov.std_devs();
        assert!(
            sd.iter().all(|s| s.is_finite() && *s > 0.0 && *s < 0.1),
            "{sd:?}"
        );
    }

    #[test]
    fn a_vetoed_step_is_not_taken() {
        let g = room();
        let field = LikelihoodField::new(&g, 2.0);
        let truth = Pose2::new(2.2, 1.3, 0.4);
        let scan = cast_scan(&g, truth, 180);
        let cs = ContinuousScan::new(&scan, &ScanModelParams::default(), 180);
        let start = Pose2::new(2.33, 1.21, 0.47);
        // Only poses with x ≥ 2.3 are admitted: the refinement stops at the border.
        let r = refine(&field, &cs, start, &RefineParams::default(), |p| p.x >= 2.3);
        assert!(r.pose.x >= 2.3, "{:?}", r.pose);
        assert!(r.rejected_by_vision > 0);
        let none = refine(&field, &cs, start, &RefineParams::default(), |_| false);
        assert_eq!(none.pose, start);
        // Held 0.1 m short of the truth: the scan's information alone puts the truth far
        // outside 3 σ; with the way on to the scan's optimum it is inside.
        let params = RefineParams::default();
        let scan_only = r.covariance(&Covariance::ZERO).unwrap();
        assert!(!scan_only.contains(&r.pose, &truth, 3.0), "{scan_only:?}");
        let held = r
            .covariance_with_hold(&field, &cs, &params, &Covariance::ZERO)
            .unwrap();
        assert!(held.contains(&r.pose, &truth, 3.0), "{held:?}");
        assert!(
            held.std_devs()[0] > 0.05 && held.std_devs()[0] < 0.2,
            "{held:?}"
        );
        // Not held: the same covariance as before.
        let free = refine(&field, &cs, start, &params, |_| true);
        assert_eq!(
            free.covariance_with_hold(&field, &cs, &params, &Covariance::ZERO),
            free.covariance(&Covariance::ZERO)
        );
    }

    /// Counting every beam twice and halving the temper is the same evidence: the optimum's
    /// Laplace mass must not change.
    #[test]
    fn the_laplace_mass_is_unchanged_by_counting_each_beam_twice_at_half_the_temper() {
        let g = room();
        let field = LikelihoodField::new(&g, 2.0);
        let truth = Pose2::new(2.2, 1.3, 0.4);
        let scan = cast_scan(&g, truth, 120);
        let once = ContinuousScan::new(&scan, &ScanModelParams::default(), 120);
        let mut twice = once.clone();
        twice.endpoints_m.extend(once.endpoints_m.clone());
        let start = Pose2::new(2.25, 1.27, 0.42);
        let params = RefineParams::default();
        let (r1, r2) = (
            refine(&field, &once, start, &params, |_| true),
            refine(&field, &twice, start, &params, |_| true),
        );
        assert!(r1.pose.distance_m(&r2.pose) < 1e-6, "{r1:?} {r2:?}");
        let prior = Covariance::diagonal(1.0, 1.0, 1.0);
        let (m1, m2) = (
            r1.laplace_log_mass(&prior, 30.0 / once.beams() as f64),
            r2.laplace_log_mass(&prior, 30.0 / twice.beams() as f64),
        );
        assert!((m1 - m2).abs() < 1e-6, "{m1} vs {m2}");
    }

    #[test]
    fn bilinear_gradient_matches_finite_differences() {
        let g = room();
        let field = LikelihoodField::new(&g, 2.0);
        let scan = cast_scan(&g, Pose2::new(4.0, 2.0, -0.3), 90);
        let cs = ContinuousScan::new(&scan, &ScanModelParams::default(), 90);
        let p = Pose2::new(4.013, 2.021, -0.27);
        let d = cs.derivatives(&field, &p);
        assert!((d.log_likelihood - cs.log_likelihood(&field, &p)).abs() < 1e-9);
        let h = 1e-6;
        for k in 0..3 {
            let mut a = [p.x, p.y, p.theta];
            let mut b = a;
            a[k] += h;
            b[k] -= h;
            let fa = cs.log_likelihood(&field, &Pose2::new(a[0], a[1], a[2]));
            let fb = cs.log_likelihood(&field, &Pose2::new(b[0], b[1], b[2]));
            let fd = (fa - fb) / (2.0 * h);
            assert!(
                (fd - d.gradient[k]).abs() < 1e-3 * (1.0 + fd.abs()),
                "∂/∂{k}: {fd} vs {}",
                d.gradient[k]
            );
        }
    }
}
