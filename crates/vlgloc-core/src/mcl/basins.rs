//! The competing basins of a query over the whole map.
//!
//! The argmax's modes come from its [`CANDIDATES`](super::modes::CANDIDATES) best
//! hypotheses under the fused objective, whose scan term is divided by λ = 1500: on a large
//! floor they can all sit in one basin, and a twin aisle 20 m away whose samples landed
//! 20 cm off its peak never competes, so the answer comes back sure. The basins rank every
//! hypothesis instead by its *mass score*
//!
//! M(x) = log p(Z|x) + τ·log p(Z_s|x),  τ = [`INDEPENDENT_BEAMS`]/n,
//!
//! the vision term plus the scan counted over 30 independent beams — the weighting the
//! refined optima's Laplace masses use ([`crate::mcl::refine::Refined::laplace_log_mass`]),
//! so a basin the scan supports competes whatever its S, and one the vision rules out does
//! not. The best [`BASIN_CANDIDATES`] are clustered into modes and the strongest
//! [`BASINS`] returned: the localizer refines each ([`crate::localizer`]'s refinement
//! stage) and weighs the answer against all of them.

use super::modes::{LikelihoodMode, best_candidates, cluster_modes};
use crate::geometry::Pose2f;
use rayon::prelude::*;

/// Beams of a scan counted as independent when modes are weighed against each other. The scan's likelihood multiplies every beam's as if independent, but neighbouring
/// beams see the same surfaces and share the map's errors (an unmapped shelf corrupts a run
/// of them), so a gap of ℓ nats over n beams is worth ℓ·30/n: AMCL's default `max_beams`,
/// the count its likelihood field is meant to be used with.
pub const INDEPENDENT_BEAMS: f64 = 30.0;
/// τ = 30/n of the mass score for a scan of `beams` beams, at most 1 (a scan of fewer beams
/// counts each as independent).
pub fn beam_temper(beams: usize) -> f64 {
    (INDEPENDENT_BEAMS / beams.max(1) as f64).min(1.0)
}

/// Hypotheses, by mass score, clustered into basins.
pub const BASIN_CANDIDATES: usize = 20_000;
/// Basins returned (strongest first) for refinement.
pub const BASINS: usize = 16;

/// The mass score M(x) of every hypothesis: `vision[s]` (log p(Z|x) at score level s) of
/// its score, plus `temper` times its scan log-likelihood (−∞ where not computed).
pub fn mass_scores(vision: Option<(&[u16], &[f64])>, scan: &[f32], temper: f64) -> Vec<f64> {
    (0..scan.len())
        .into_par_iter()
        .map(|i| {
            let v = vision.map_or(0.0, |(s, v)| v[s[i] as usize]);
            v + temper * scan[i] as f64
        })
        .collect()
}

/// The strongest basins of the mass score `mass` over `hypotheses`, heaviest first, at most
/// `basins` of them; weights are shares of the candidates' total exp(M − max M).
pub fn map_wide_basins(hypotheses: &[Pose2f], mass: &[f64], basins: usize) -> Vec<LikelihoodMode> {
    let candidates = best_candidates(mass, BASIN_CANDIDATES);
    let Some(&top) = candidates.first() else {
        return vec![];
    };
    let mut modes = cluster_modes(hypotheses, mass, &candidates, mass[top]);
    modes.truncate(basins);
    modes
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(x: f32, y: f32) -> Pose2f {
        Pose2f { x, y, theta: 0.0 }
    }

    #[test]
    fn a_basin_the_scan_supports_competes_though_its_samples_are_few() {
        // 3,000 samples near (0, 0) with a good scan, three near (20, 0) with a better one:
        // the fused argmax's 2,000 candidates all lie at the origin, the basins keep both.
        let mut h: Vec<Pose2f> = (0..3000).map(|i| pose(i as f32 * 1e-4, 0.0)).collect();
        let mut scan = vec![-40.0f32; 3000];
        h.extend([pose(20.0, 0.0), pose(20.1, 0.0), pose(20.0, 0.1)]);
        scan.extend([-38.0, -45.0, -50.0]);
        let mass = mass_scores(None, &scan, 0.5);
        let b = map_wide_basins(&h, &mass, BASINS);
        assert_eq!(b.len(), 2, "{b:?}");
        assert!(b.iter().any(|m| m.best.x > 19.0));
    }

    #[test]
    fn the_vision_term_weighs_in_at_its_score_level() {
        let scores = [3u16, 1];
        let vision = [-3.0, -2.0, -1.0, 0.0];
        let mass = mass_scores(Some((&scores, &vision)), &[-10.0, -10.0], 0.5);
        assert_eq!(mass, vec![-5.0, -7.0]);
    }
}
