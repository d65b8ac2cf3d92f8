//! The particle filter: predict with the odometry motion model, weight by a frame's
//! likelihood, resample (low variance) when the effective sample size drops, with the count
//! set by KLD-sampling and global hypotheses injected when the recovery's averages say the
//! robot is lost (drawn by the frame's likelihood when the caller passes a [`Scorer`]).
//!
//! The filter does not know the likelihood: the caller scores [`ParticleFilter::poses`] under
//! its model (vision, scan, fused; [`crate::localizer::tracker`]) and passes the values to
//! [`ParticleFilter::update`]. Randomness comes from ChaCha8 streams derived from (seed,
//! update, purpose, chunk), chunks of fixed size, so the filter is a pure function of its seed
//! and inputs, whatever the thread count.

use super::kld::KldParams;
use super::motion::{Motion, MotionNoise, MotionSampler, UnknownMotion, standard_normal};
use super::particles::ParticleSet;
use super::recovery::{Recovery, RecoveryParams};
use super::resample::low_variance;
use crate::geometry::{Pose2, Pose2f, wrap_angle};
use crate::mcl::covariance::Covariance;
use crate::mcl::hypotheses::HypothesisSpace;
use crate::{Error, Result};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::HashSet;

const CHUNK: usize = 4096;

/// The frame's log-likelihood of any poses (finite or −∞, one per pose), for drawing a lost
/// filter's global hypotheses ([`ParticleFilter::resample_with`]).
pub type Scorer<'a> = &'a (dyn Fn(&[Pose2f]) -> Vec<f64> + Sync);

/// Passes of the KLD count search (each at least multiplies the count; 10⁶ is reached from
/// 2,000 in about four).
const KLD_PASSES: usize = 8;

/// Settings of the filter.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FilterParams {
    /// Particles of a global start (uniform over the free space, as the single-shot step).
    pub initial_particles: usize,
    pub min_particles: usize,
    pub max_particles: usize,
    pub kld: KldParams,
    pub motion: MotionNoise,
    /// The prediction's spread for a frame without odometry.
    pub unknown_motion: UnknownMotion,
    pub recovery: RecoveryParams,
    /// Resample when the effective sample size falls below this share of the particles
    /// (1: after every update with uneven weights, as AMCL's `resample_interval` 1).
    pub resample_below: f64,
}

impl Default for FilterParams {
    fn default() -> Self {
        FilterParams {
            initial_particles: 1_000_000,
            min_particles: 2_000,
            max_particles: 1_000_000,
            kld: KldParams::default(),
            motion: MotionNoise::default(),
            unknown_motion: UnknownMotion::default(),
            recovery: RecoveryParams::default(),
            resample_below: 1.0,
        }
    }
}

impl FilterParams {
    /// The most poses the filter holds or scores at once: its particles (never more than
    /// `max_particles`, injected ones included) and, when it is lost, the recovery's
    /// proposals scored beside them.
    pub fn most_poses(&self) -> usize {
        self.max_particles.saturating_add(self.recovery.proposals)
    }

    pub fn validate(&self) -> Result<()> {
        if self.min_particles == 0
            || self.min_particles > self.max_particles
            || self.initial_particles == 0
            || self.initial_particles > self.max_particles
        {
            return Err(Error::invalid(format!(
                "particle counts must satisfy 1 ≤ min ({}) ≤ max ({}) and 1 ≤ initial ({}) ≤ max",
                self.min_particles, self.max_particles, self.initial_particles
            )));
        }
        self.motion.validate()?;
        let k = &self.kld;
        let r = &self.recovery;
        let u = &self.unknown_motion;
        let finite_pos = |v: f64| v.is_finite() && v > 0.0;
        let finite_nonneg = |v: f64| v.is_finite() && v >= 0.0;
        if !(finite_pos(k.error)
            && finite_nonneg(k.z)
            && finite_pos(k.bin_m)
            && finite_pos(k.bin_rad))
        {
            return Err(Error::invalid(format!("kld settings out of range: {k:?}")));
        }
        if !((0.0..=1.0).contains(&r.alpha_slow)
            && (0.0..=1.0).contains(&r.alpha_fast)
            && (0.0..=1.0).contains(&r.max_share))
        {
            return Err(Error::invalid(format!(
                "recovery: alpha_slow, alpha_fast and max_share must lie in [0, 1], got {r:?}"
            )));
        }
        if ![u.speed_mps, u.turn_rate_rps, u.min_sigma_m, u.min_sigma_rad]
            .iter()
            .all(|&v| finite_nonneg(v))
        {
            return Err(Error::invalid(format!(
                "unknown_motion settings out of range: {u:?}"
            )));
        }
        if !(0.0..=1.0).contains(&self.resample_below) {
            return Err(Error::invalid(format!(
                "resample_below must lie in [0, 1], got {}",
                self.resample_below
            )));
        }
        Ok(())
    }
}

/// What one update did.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct UpdateStats {
    /// Particles weighted.
    pub particles: usize,
    /// log of the mean likelihood under the predicted weights.
    pub log_mean_likelihood: f64,
    /// The effective sample size after weighting.
    pub effective_size: f64,
}

/// What one resampling did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ResampleStats {
    pub resampled: bool,
    /// Particles after resampling.
    pub particles: usize,
    /// Of which drawn from the global hypotheses (recovery).
    pub injected: usize,
    /// Global hypotheses scored to draw the injected ones from (sensor resetting; 0 when
    /// they were drawn uniformly or none were injected).
    pub proposals: usize,
    /// Histogram bins the new set occupies (KLD).
    pub bins: usize,
}

impl ResampleStats {
    /// No resampling: the `particles` stay as they are.
    pub fn unchanged(particles: usize) -> ResampleStats {
        ResampleStats {
            resampled: false,
            particles,
            injected: 0,
            proposals: 0,
            bins: 0,
        }
    }
}

/// The filter's state.
#[derive(Clone, Debug)]
pub struct ParticleFilter {
    params: FilterParams,
    particles: ParticleSet,
    recovery: Recovery,
    seed: u64,
    /// Predictions so far (the random streams of each step derive from it).
    steps: u64,
    /// Particles at the end of the set injected by the last resampling (not yet weighed).
    injected_tail: usize,
}

/// A seed for (seed, step, purpose), SplitMix64-mixed.
fn derived_seed(seed: u64, step: u64, purpose: u64) -> u64 {
    let z = seed
        ^ step.wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ purpose.wrapping_mul(0xD1B5_4A32_D192_ED03);
    // SplitMix64 adds its increment before mixing; these seeds are mixed as they are.
    crate::mcl::hypotheses::splitmix64(z.wrapping_sub(crate::mcl::hypotheses::SPLITMIX64_INCREMENT))
}

const PURPOSE_PREDICT: u64 = 1;
const PURPOSE_RESAMPLE: u64 = 2;
const PURPOSE_INJECT: u64 = 3;
const PURPOSE_START: u64 = 4;
const PURPOSE_PROPOSE: u64 = 5;
const PURPOSE_GROW: u64 = 6;
const PURPOSE_HOLD: u64 = 7;

/// Particles first drawn around a held pose, to see how many bins its predicted region
/// spans.
const HOLD_PILOT: usize = 1024;

/// A found robot the prediction holds ([`ParticleFilter::predict_holding`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hold {
    /// The tracker's last estimate.
    pub pose: Pose2,
    /// Particles per m²·rad to search its predicted region with: a global query's, its
    /// hypotheses over the free area times 2π.
    pub density: f64,
}

impl ParticleFilter {
    /// `initial_particles` uniform hypotheses over `space`, as the single-shot step draws
    /// them (the same set for the same seed).
    pub fn global(
        space: &HypothesisSpace,
        params: FilterParams,
        seed: u64,
    ) -> Result<ParticleFilter> {
        params.validate()?;
        let poses = space.sample(params.initial_particles, seed);
        Ok(ParticleFilter::with(
            params,
            ParticleSet::uniform(poses),
            seed,
        ))
    }

    /// `initial_particles` (at least `min_particles`) drawn from N(`pose`, `covariance`).
    pub fn around(
        pose: Pose2,
        covariance: &Covariance,
        params: FilterParams,
        seed: u64,
    ) -> Result<ParticleFilter> {
        params.validate()?;
        if !pose.is_finite() {
            return Err(Error::invalid(format!(
                "initial pose ({}, {}, {}) is not finite",
                pose.x, pose.y, pose.theta
            )));
        }
        let l = cholesky3(&covariance.0).ok_or_else(|| {
            Error::invalid(
                "initial covariance must be a finite, symmetric, positive semi-definite 3×3 matrix",
            )
        })?;
        let n = params.initial_particles;
        let poses: Vec<Pose2f> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .flat_map_iter(|c| {
                let mut rng = ChaCha8Rng::seed_from_u64(derived_seed(seed, 0, PURPOSE_START));
                rng.set_stream(c as u64);
                let m = CHUNK.min(n - c * CHUNK);
                (0..m)
                    .map(|_| {
                        let z = [
                            standard_normal(&mut rng),
                            standard_normal(&mut rng),
                            standard_normal(&mut rng),
                        ];
                        let d: Vec<f64> = (0..3)
                            .map(|i| (0..=i).map(|j| l[i][j] * z[j]).sum())
                            .collect();
                        Pose2f::from(Pose2::new(
                            pose.x + d[0],
                            pose.y + d[1],
                            wrap_angle(pose.theta + d[2]),
                        ))
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
        Ok(ParticleFilter::with(
            params,
            ParticleSet::uniform(poses),
            seed,
        ))
    }

    fn with(params: FilterParams, particles: ParticleSet, seed: u64) -> ParticleFilter {
        ParticleFilter {
            params,
            particles,
            recovery: Recovery::default(),
            seed,
            steps: 0,
            injected_tail: 0,
        }
    }

    pub fn params(&self) -> &FilterParams {
        &self.params
    }

    pub fn particles(&self) -> &ParticleSet {
        &self.particles
    }

    pub fn poses(&self) -> &[Pose2f] {
        self.particles.poses()
    }

    pub fn len(&self) -> usize {
        self.particles.len()
    }

    pub fn is_empty(&self) -> bool {
        self.particles.is_empty()
    }

    pub fn recovery(&self) -> &Recovery {
        &self.recovery
    }

    /// Move every particle by a noisy copy of `motion`, with as many particles as an
    /// odometry step's predicted spread needs. KLD-sampling counts the bins of the *predicted* samples
    /// (Fox 2003): a set sized for the last posterior, a few thousand particles once
    /// converged, spread by a long step's motion noise (at 5 m, nav2's default α's spread
    /// the heading by ~2 rad) would be far sparser than a global query over the same region,
    /// and the right pose, though inside the spread, would hold no particle. So while the
    /// predicted set's KLD bound exceeds its count, the missing particles are drawn (by
    /// weight, from before the motion) and moved, each particle once, up to `max_particles`.
    pub fn predict(&mut self, motion: &Motion) {
        self.predict_holding(motion, None);
    }

    /// [`Self::predict`], and with `hold` (the tracker's estimate of a robot it has found)
    /// the region the motion predicts from that pose searched as densely as a global query
    /// searches the map, whatever weight the posterior still gives it: the particles that
    /// followed the robot can all miss it after a long step, or lose their weight to a
    /// twin or to injected hypotheses, and a mode without particles is never found again by
    /// the motion alone. The held particles are followers like the rest, weighed by the
    /// frame as any other.
    pub fn predict_holding(&mut self, motion: &Motion, hold: Option<&Hold>) {
        if matches!(motion, Motion::None) {
            return;
        }
        let seed = derived_seed(self.seed, self.steps, PURPOSE_PREDICT);
        let sampler = MotionSampler::new(motion, &self.params.motion, &self.params.unknown_motion);
        let predicted = moved(self.particles.poses(), &sampler, seed);
        let cap = self.params.max_particles;
        let held = hold.map_or_else(Vec::new, |h| {
            self.held_region(h, &sampler, cap.saturating_sub(predicted.len()))
        });
        // Odometry only: a frame without it is predicted with an unknown drive's spread,
        // wide by design, as AMCL would.
        let grown = match motion {
            Motion::Odometry(_) => self.grown(&predicted, &sampler, cap - held.len()),
            _ => (vec![], vec![]),
        };
        self.steps += 1;
        if grown.0.is_empty() && held.is_empty() {
            self.particles.poses_mut().copy_from_slice(&predicted);
            return;
        }
        self.particles = self.joined(predicted, grown, held);
    }

    /// The predicted set with the growth's draws (`(indices drawn, their moved poses)`)
    /// and the held particles: followers first, then the copies of the injected tail (so
    /// that it stays last), each particle counting as one draw of the prediction (the
    /// moved set keeps its relative weights).
    fn joined(
        &mut self,
        predicted: Vec<Pose2f>,
        (idx, drawn): (Vec<usize>, Vec<Pose2f>),
        held: Vec<Pose2f>,
    ) -> ParticleSet {
        let n0 = predicted.len();
        let total = (n0 + drawn.len() + held.len()) as f64;
        let first_injected = n0 - self.injected_tail.min(n0);
        let w = self.particles.weights();
        let own = |i: usize| w[i] * n0 as f64 / total;
        let one = 1.0 / total;
        let mut poses = Vec::with_capacity(total as usize);
        let mut weights = Vec::with_capacity(total as usize);
        let mut push = |p: Pose2f, w: f64| {
            poses.push(p);
            weights.push(w);
        };
        (0..first_injected).for_each(|i| push(predicted[i], own(i)));
        held.iter().for_each(|&p| push(p, one));
        let copies = || idx.iter().zip(&drawn);
        copies()
            .filter(|(i, _)| **i < first_injected)
            .for_each(|(_, &p)| push(p, one));
        (first_injected..n0).for_each(|i| push(predicted[i], own(i)));
        let mut tail = n0 - first_injected;
        copies()
            .filter(|(i, _)| **i >= first_injected)
            .for_each(|(_, &p)| {
                push(p, one);
                tail += 1;
            });
        self.injected_tail = tail;
        ParticleSet::weighted(poses, weights)
    }

    /// KLD growth of the predicted set: while its bins' bound exceeds its count (at most
    /// `cap`), the missing particles drawn by weight from before the motion and moved; each
    /// pass draws and moves only the new ones.
    fn grown(
        &self,
        predicted: &[Pose2f],
        sampler: &MotionSampler,
        cap: usize,
    ) -> (Vec<usize>, Vec<Pose2f>) {
        let kld = &self.params.kld;
        let mut bins = HashSet::new();
        kld.add_bins(&mut bins, predicted);
        let (mut idx, mut drawn) = (vec![], vec![]);
        for pass in 0..KLD_PASSES as u64 {
            let n = predicted.len() + drawn.len();
            let bound = (kld.particles_for_bins(bins.len()).ceil() as usize).min(cap);
            if bound <= n {
                break;
            }
            let mut rng = ChaCha8Rng::seed_from_u64(derived_seed(
                self.seed,
                self.steps,
                PURPOSE_GROW + (pass << 8),
            ));
            let new_idx = low_variance(self.particles.weights(), bound - n, rng.random());
            let from: Vec<Pose2f> = new_idx.iter().map(|&i| self.particles.poses()[i]).collect();
            let new = moved(&from, sampler, rng.random());
            kld.add_bins(&mut bins, &new);
            idx.extend(new_idx);
            drawn.extend(new);
        }
        (idx, drawn)
    }

    /// The region the motion predicts from the held pose, at most `room` particles: as many
    /// as the global density over the bins they occupy, and at least KLD's bound for them.
    fn held_region(&self, hold: &Hold, sampler: &MotionSampler, room: usize) -> Vec<Pose2f> {
        let kld = &self.params.kld;
        let bin_volume = kld.bin_m * kld.bin_m * kld.bin_rad;
        let from = Pose2f::from(hold.pose);
        let mut bins = HashSet::new();
        let mut out: Vec<Pose2f> = vec![];
        let mut want = HOLD_PILOT.min(room);
        for pass in 0..KLD_PASSES as u64 {
            if want <= out.len() {
                break;
            }
            let seed = derived_seed(self.seed, self.steps, PURPOSE_HOLD + (pass << 8));
            let new = moved(&vec![from; want - out.len()], sampler, seed);
            kld.add_bins(&mut bins, &new);
            out.extend(new);
            let k = bins.len();
            let need = (hold.density * k as f64 * bin_volume).max(kld.particles_for_bins(k));
            want = (need.ceil() as usize).min(room);
        }
        out
    }

    /// Weight the particles by exp(`log_likelihood`) (one value per particle, in the order of
    /// [`Self::poses`]; finite or −∞) and feed the recovery's averages.
    pub fn update(&mut self, log_likelihood: &[f64]) -> Result<UpdateStats> {
        self.update_heard(log_likelihood, None)
    }

    /// [`Self::update`], the recovery's averages hearing `heard` (one value per particle)
    /// instead of `log_likelihood`: a likelihood whose scale changes from frame to frame
    /// while the robot is found would otherwise look like a lost robot to them.
    pub fn update_heard(
        &mut self,
        log_likelihood: &[f64],
        heard: Option<&[f64]>,
    ) -> Result<UpdateStats> {
        if let Some(h) = heard {
            if h.len() != log_likelihood.len() {
                return Err(Error::invalid(format!(
                    "{} heard likelihoods for {} particles",
                    h.len(),
                    log_likelihood.len()
                )));
            }
            // As for the weights' likelihoods below: a NaN or +∞ would poison the averages.
            if let Some(i) = h.iter().position(|v| v.is_nan() || *v == f64::INFINITY) {
                return Err(Error::invalid(format!(
                    "the heard likelihood of particle {i} is {} (it must be finite or −∞)",
                    h[i]
                )));
            }
        }
        if log_likelihood.len() != self.len() {
            return Err(Error::invalid(format!(
                "{} likelihoods for {} particles",
                log_likelihood.len(),
                self.len()
            )));
        }
        if let Some(i) = log_likelihood
            .iter()
            .position(|v| v.is_nan() || *v == f64::INFINITY)
        {
            return Err(Error::invalid(format!(
                "the likelihood of particle {i} is {} (it must be finite or −∞)",
                log_likelihood[i]
            )));
        }
        // The recovery hears how well the particles that follow the evidence explain the
        // frame, not the global hypotheses injected last time: those explain it badly by
        // construction, and counting them would keep a found robot injecting.
        let tracked = self.len() - self.injected_tail.min(self.len());
        let signal = if self.injected_tail > 0 || heard.is_some() {
            Some(
                self.particles
                    .log_mean_likelihood_of_first(tracked, heard.unwrap_or(log_likelihood)),
            )
        } else {
            None
        };
        let log_mean = self.particles.reweight(log_likelihood);
        self.recovery
            .observe(&self.params.recovery, signal.unwrap_or(log_mean).exp());
        Ok(UpdateStats {
            particles: self.len(),
            log_mean_likelihood: log_mean,
            effective_size: self.particles.effective_size(),
        })
    }

    /// Resample when the effective sample size is below `resample_below` of the count, when
    /// the recovery asks for global hypotheses, or when the count lies outside [min, max].
    /// The new count is the KLD bound of the bins the resampled set occupies (injected
    /// particles come on top), found by resampling with the bound of the previous pass until
    /// it holds (low-variance resampling fixes
    /// the count before it draws, so the bound is met by iterating rather than by drawing
    /// one particle at a time as AMCL does).
    ///
    /// The injected particles are drawn uniformly over `space`, as AMCL's, unless `score`
    /// gives the frame's log-likelihood and `recovery.proposals` > 0: then they are drawn
    /// (low variance) by that likelihood from `proposals` uniform global hypotheses.
    pub fn resample_with(
        &mut self,
        space: &HypothesisSpace,
        score: Option<Scorer<'_>>,
    ) -> ResampleStats {
        let p = self.params;
        let n_now = self.len();
        let share = self.recovery.injection_share(&p.recovery);
        let ess = self.particles.effective_size();
        let needed = ess < p.resample_below * n_now as f64
            || share > 0.0
            || n_now < p.min_particles
            || n_now > p.max_particles;
        if !needed {
            self.injected_tail = 0;
            return ResampleStats::unchanged(n_now);
        }
        let mut rng =
            ChaCha8Rng::seed_from_u64(derived_seed(self.seed, self.steps, PURPOSE_RESAMPLE));
        let offset: f64 = rng.random();
        let mut n = p.min_particles;
        let mut pass = 0;
        // The KLD bound is taken over the particles that follow the evidence; the injected
        // ones come on top (share/(1 − share) of them), so that a small injection does not
        // count its every random particle as a bin of the posterior.
        let (poses, injected, proposals, bins) = loop {
            pass += 1;
            let idx = low_variance(self.particles.weights(), n, offset);
            let old = self.particles.poses();
            let mut poses: Vec<Pose2f> = idx.iter().map(|&i| old[i]).collect();
            let bins = p.kld.occupied_bins(&poses);
            let bound = (p.kld.particles_for_bins(bins).ceil() as usize)
                .clamp(p.min_particles, p.max_particles);
            if bound <= n || n >= p.max_particles || pass >= KLD_PASSES {
                // `max_particles` is a cap, injection included: at most half the cap is
                // injected, and the followers give up room for it.
                let injected = ((share / (1.0 - share).max(1e-9) * n as f64).round() as usize)
                    .min(p.max_particles / 2);
                if n + injected > p.max_particles {
                    let kept = p.max_particles - injected;
                    let idx = low_variance(self.particles.weights(), kept, offset);
                    poses = idx.iter().map(|&i| old[i]).collect();
                }
                let mut proposals = 0;
                if injected > 0 {
                    let (drawn, scored) = self.injected(space, injected, score);
                    poses.extend(drawn);
                    proposals = scored;
                }
                break (poses, injected, proposals, bins);
            }
            n = bound;
        };
        self.particles = ParticleSet::uniform(poses);
        self.injected_tail = injected;
        ResampleStats {
            resampled: true,
            particles: self.len(),
            injected,
            proposals,
            bins,
        }
    }

    /// [`Self::resample_with`] drawing injected particles uniformly (AMCL).
    pub fn resample(&mut self, space: &HypothesisSpace) -> ResampleStats {
        self.resample_with(space, None)
    }

    /// `k` global hypotheses for a lost filter, and how many were scored to draw them.
    /// Drawn by the frame's likelihood from `recovery.proposals` uniform ones (sensor
    /// resetting, Lenser & Veloso 2000): a uniform draw of a few thousand seldom lands
    /// within the likelihood's basin of a map's true pose, and a filter with a tight motion
    /// model never moves a near miss closer. Uniformly when there is no likelihood, or when
    /// it is −∞ everywhere.
    fn injected(
        &self,
        space: &HypothesisSpace,
        k: usize,
        score: Option<Scorer<'_>>,
    ) -> (Vec<Pose2f>, usize) {
        let seed = derived_seed(self.seed, self.steps, PURPOSE_INJECT);
        let m = self.params.recovery.proposals;
        if let Some(score) = score
            && m > 0
        {
            let candidates = space.sample(m, seed);
            let ll: Vec<f64> = score(&candidates)
                .into_iter()
                .map(|l| if l.is_nan() { f64::NEG_INFINITY } else { l })
                .collect();
            if ll.len() == candidates.len() {
                let mut set = ParticleSet::uniform(candidates);
                if set.reweight(&ll).is_finite() {
                    let mut rng = ChaCha8Rng::seed_from_u64(derived_seed(
                        self.seed,
                        self.steps,
                        PURPOSE_PROPOSE,
                    ));
                    let idx = low_variance(set.weights(), k, rng.random());
                    let drawn = idx.iter().map(|&i| set.poses()[i]).collect();
                    return (drawn, m);
                }
            }
        }
        (space.sample(k, seed), 0)
    }
}

/// `poses` each moved by a noisy copy of the sampler's motion, chunk `c` drawing from stream
/// `c` of `seed` (the same poses for any thread count).
fn moved(poses: &[Pose2f], sampler: &MotionSampler, seed: u64) -> Vec<Pose2f> {
    let mut out = poses.to_vec();
    out.par_chunks_mut(CHUNK)
        .enumerate()
        .for_each(|(c, chunk)| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(c as u64);
            for p in chunk {
                *p = sampler.sample(*p, &mut rng);
            }
        });
    out
}

/// The lower Cholesky factor of a symmetric positive semi-definite 3×3 matrix (zero pivots
/// allowed: a degenerate direction is not sampled), or `None` when it is not one. Written
/// out because nalgebra's `Cholesky` refuses a semi-definite matrix (a start known exactly
/// in one axis).
fn cholesky3(m: &[[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    if m.iter().flatten().any(|v| !v.is_finite()) {
        return None;
    }
    for i in 0..3 {
        for j in 0..3 {
            let scale = m[i][i].abs().max(m[j][j].abs()).max(1e-300);
            if (m[i][j] - m[j][i]).abs() > 1e-9 * scale {
                return None;
            }
        }
    }
    let mut l = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..=i {
            let s: f64 = (0..j).map(|k| l[i][k] * l[j][k]).sum();
            if i == j {
                let d = m[i][i] - s;
                if d < -1e-12 * m[i][i].abs().max(1.0) {
                    return None;
                }
                l[i][i] = d.max(0.0).sqrt();
            } else {
                l[i][j] = if l[j][j] > 0.0 {
                    (m[i][j] - s) / l[j][j]
                } else {
                    0.0
                };
            }
        }
    }
    Some(l)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::occupancy::FREE;
    use crate::map::{FootprintMap, OccupancyGrid};

    fn space() -> HypothesisSpace {
        let g = OccupancyGrid::new_filled(100, 100, 0.1, [0.0, 0.0, 0.0], FREE);
        HypothesisSpace::new(Some(&g), &FootprintMap::default()).unwrap()
    }

    fn params(n: usize) -> FilterParams {
        FilterParams {
            initial_particles: n,
            min_particles: 500,
            max_particles: n.max(500),
            ..Default::default()
        }
    }

    /// A Gaussian likelihood around `truth` (0.3 m, 0.3 rad).
    fn likelihood(poses: &[Pose2f], truth: Pose2) -> Vec<f64> {
        poses
            .iter()
            .map(|p| {
                let p = Pose2::from(*p);
                let d2 = (p.x - truth.x).powi(2) + (p.y - truth.y).powi(2);
                let a = wrap_angle(p.theta - truth.theta);
                -d2 / (2.0 * 0.09) - a * a / (2.0 * 0.09)
            })
            .collect()
    }

    #[test]
    fn the_count_falls_from_a_global_start_once_the_likelihood_is_peaked() {
        let s = space();
        let mut f = ParticleFilter::global(&s, params(50_000), 1).unwrap();
        let truth = Pose2::new(5.0, 5.0, 0.3);
        let ll = likelihood(f.poses(), truth);
        let u = f.update(&ll).unwrap();
        assert!(u.effective_size < 0.1 * u.particles as f64);
        let r = f.resample(&s);
        assert!(r.resampled);
        assert!(r.particles < 50_000, "{r:?}");
        assert!(r.particles >= 500);
        let m = f.particles().mean();
        assert!(m.distance_m(&truth) < 0.2, "{m:?}");
    }

    #[test]
    fn the_filter_is_a_function_of_its_seed_not_of_the_thread_count() {
        let s = space();
        let run = |threads: usize, seed: u64| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    let mut f = ParticleFilter::global(&s, params(20_000), seed).unwrap();
                    let d = super::super::motion::OdometryDelta::new(0.1, 0.5, -0.1, "t").unwrap();
                    let mut truth = Pose2::new(3.0, 4.0, 0.0);
                    for _ in 0..4 {
                        f.predict(&Motion::Odometry(d));
                        truth = truth.compose(&d.as_pose());
                        let ll = likelihood(f.poses(), truth);
                        f.update(&ll).unwrap();
                        f.resample(&s);
                    }
                    f.poses().to_vec()
                })
        };
        let a = run(1, 9);
        assert_eq!(a, run(4, 9));
        assert_ne!(a, run(1, 10));
    }

    #[test]
    fn a_collapsed_likelihood_injects_global_hypotheses() {
        let s = space();
        let mut f = ParticleFilter::global(&s, params(20_000), 2).unwrap();
        let truth = Pose2::new(2.0, 2.0, 0.0);
        for _ in 0..30 {
            let ll = likelihood(f.poses(), truth);
            f.update(&ll).unwrap();
            f.resample(&s);
        }
        // The robot is elsewhere now: every particle's likelihood drops.
        let kidnapped = Pose2::new(8.0, 8.0, 2.0);
        let mut injected = 0;
        let mut near = 0.0;
        for _ in 0..15 {
            // A robot that stands still but is not known to: the missing-odometry spread
            // (without any spread, copies of an injected particle 0.6 m off never get closer).
            f.predict(&Motion::Unknown { dt_s: 1.0 });
            let ll = likelihood(f.poses(), kidnapped);
            f.update(&ll).unwrap();
            // The weight the evidence puts near the new pose (injected particles that missed
            // it weigh nothing).
            near = f.particles().share_near(&kidnapped, 0.5, 0.5);
            injected += f.resample(&s).injected;
        }
        assert!(injected > 0);
        // Most of the weight (the likelihood is 0.3 m wide, the spread 0.2 m a frame).
        assert!(near > 0.5, "{near}");
    }

    #[test]
    fn the_particle_count_never_exceeds_its_cap_while_injecting() {
        let s = space();
        let cap = 2_000;
        let mut f = ParticleFilter::global(&s, params(cap), 2).unwrap();
        let truth = Pose2::new(2.0, 2.0, 0.0);
        let kidnapped = Pose2::new(8.0, 8.0, 2.0);
        let mut injected = 0;
        for k in 0..40 {
            f.predict(&Motion::Unknown { dt_s: 1.0 });
            let ll = likelihood(f.poses(), if k < 20 { truth } else { kidnapped });
            f.update(&ll).unwrap();
            let r = f.resample(&s);
            injected += r.injected;
            assert!(r.particles <= cap, "frame {k}: {r:?}");
            assert_eq!(f.len(), r.particles);
        }
        assert!(injected > 0);
    }

    #[test]
    fn a_lost_filter_draws_its_global_hypotheses_from_the_frames_likelihood() {
        let s = space();
        let truth = Pose2::new(2.0, 2.0, 0.0);
        let kidnapped = Pose2::new(8.0, 8.0, 2.0);
        // Converge, then lose the robot: the first frame after the kidnap asks for injection.
        let lost = |seed| {
            let mut f = ParticleFilter::global(&s, params(20_000), seed).unwrap();
            for _ in 0..30 {
                let ll = likelihood(f.poses(), truth);
                f.update(&ll).unwrap();
                f.resample(&s);
            }
            // A few frames of evidence elsewhere bring w_fast below w_slow.
            for _ in 0..3 {
                let ll = likelihood(f.poses(), kidnapped);
                f.update(&ll).unwrap();
            }
            let share = f.recovery().injection_share(&f.params().recovery);
            assert!(share > 0.0, "{:?}", f.recovery());
            f
        };
        let near = |f: &ParticleFilter, injected: usize| {
            let poses = f.poses();
            poses[poses.len() - injected..]
                .iter()
                .filter(|p| Pose2::from(**p).distance_m(&kidnapped) < 0.5)
                .count() as f64
                / injected as f64
        };
        let score = |poses: &[Pose2f]| likelihood(poses, kidnapped);
        let mut f = lost(3);
        let r = f.resample_with(&s, Some(&score));
        assert!(r.injected > 0, "{r:?}");
        assert_eq!(r.proposals, f.params().recovery.proposals);
        let drawn = near(&f, r.injected);
        // AMCL's uniform draw over the 10 m × 10 m space puts about π·0.5²/100 ≈ 0.8% there.
        let mut g = lost(3);
        let u = g.resample(&s);
        assert_eq!(u.proposals, 0);
        let uniform = near(&g, u.injected);
        assert!(drawn > 0.5 && uniform < 0.05, "{drawn} {uniform}");
        // Without proposals, or where the likelihood is −∞ everywhere, it is AMCL's.
        let none = |poses: &[Pose2f]| vec![f64::NEG_INFINITY; poses.len()];
        let mut h = lost(3);
        let n = h.resample_with(&s, Some(&none));
        assert_eq!((n.proposals, h.poses()), (0, g.poses()));
    }

    #[test]
    fn a_found_robot_stops_the_injection() {
        let s = space();
        let mut f = ParticleFilter::global(&s, params(20_000), 4).unwrap();
        let truth = Pose2::new(2.0, 2.0, 0.0);
        let kidnapped = Pose2::new(8.0, 8.0, 2.0);
        let mut injected = vec![];
        for k in 0..60 {
            f.predict(&Motion::Unknown { dt_s: 1.0 });
            let at = if k < 30 { truth } else { kidnapped };
            let ll = likelihood(f.poses(), at);
            f.update(&ll).unwrap();
            // Uniform injection (AMCL's), whose particles explain the frame worst.
            injected.push(f.resample(&s).injected);
        }
        let near = f.particles().share_near(&kidnapped, 0.5, 0.5);
        assert!(near > 0.5, "{near}");
        // The recovery hears the particles that follow the evidence: once they have found
        // the robot, the injected ones (which explain the frame badly by construction) do
        // not keep the mean likelihood down. 14 are injected after frame 40 here; hearing
        // every particle, 220, through frame 53.
        assert!(injected[30..40].iter().any(|&k| k > 0), "{injected:?}");
        let late: usize = injected[40..].iter().sum();
        assert!(late <= 50, "{late} injected after frame 40: {injected:?}");
    }

    #[test]
    fn the_recovery_hears_the_likelihood_it_is_given_not_the_scale_of_the_weights() {
        let s = space();
        let truth = Pose2::new(2.0, 2.0, 0.0);
        let run = |heard: bool| {
            let mut f = ParticleFilter::global(&s, params(20_000), 4).unwrap();
            let mut late = 0;
            for k in 0..30 {
                f.predict(&Motion::Unknown { dt_s: 1.0 });
                let ll = likelihood(f.poses(), truth);
                // Every other frame explains the observation e^8 times less everywhere (a
                // frame with more labels in view, under the detection model): the same
                // weights, a mean likelihood that swings.
                let swung: Vec<f64> = ll.iter().map(|l| l - 8.0 * (k % 2) as f64).collect();
                match heard {
                    true => f.update_heard(&swung, Some(&ll)),
                    false => f.update(&swung),
                }
                .unwrap();
                let injected = f.resample(&s).injected;
                if k >= 10 {
                    late += injected;
                }
            }
            (late, f.particles().share_near(&truth, 0.5, 0.5))
        };
        let (deaf, _) = run(false);
        let (heard, near) = run(true);
        eprintln!("injected after frame 10: {deaf} hearing the weights' scale, {heard} not");
        assert!(deaf > 100, "{deaf}");
        assert_eq!(heard, 0);
        assert!(near > 0.5, "{near}");
    }

    #[test]
    fn a_held_pose_keeps_its_predicted_region_searched_after_the_weight_left_it() {
        let s = space();
        let held = Pose2::new(2.0, 2.0, 0.0);
        let elsewhere = Pose2::new(8.0, 8.0, 2.0);
        let d = super::super::motion::OdometryDelta::new(0.0, 1.0, 0.0, "t").unwrap();
        let there = held.compose(&d.as_pose());
        let run = |hold: Option<&Hold>| {
            let mut f = ParticleFilter::global(&s, params(20_000), 6).unwrap();
            // Every particle's weight on a twin far from the held pose.
            for _ in 0..5 {
                let ll = likelihood(f.poses(), elsewhere);
                f.update(&ll).unwrap();
                f.resample(&s);
            }
            f.predict_holding(&Motion::Odometry(d), hold);
            let near = f
                .poses()
                .iter()
                .filter(|p| Pose2::from(**p).distance_m(&there) < 0.3)
                .count();
            (near, f.len())
        };
        let (without, _) = run(None);
        // A global query's density on this 10 m × 10 m space, 10⁶ hypotheses.
        let density = 1e6 / (100.0 * std::f64::consts::TAU);
        let (with, n) = run(Some(&Hold {
            pose: held,
            density,
        }));
        assert_eq!(without, 0);
        // The disc of 0.3 m holds ~0.28 m² of the prediction's ~(2·0.45 m)² spread.
        assert!(with > 100, "{with}");
        assert!(n <= 20_000, "{n}");
    }

    #[test]
    fn growth_keeps_the_moved_particles_and_draws_only_the_missing_ones() {
        let s = space();
        let mut f = ParticleFilter::global(&s, params(200_000), 7).unwrap();
        let truth = Pose2::new(5.0, 5.0, 0.0);
        for _ in 0..5 {
            let ll = likelihood(f.poses(), truth);
            f.update(&ll).unwrap();
            f.resample(&s);
        }
        let before = f.len();
        // A 5 m step under nav2's noise spreads the set far beyond its bins.
        let d = super::super::motion::OdometryDelta::new(0.0, 5.0, 0.0, "t").unwrap();
        let mut g = f.clone();
        f.predict(&Motion::Odometry(d));
        let bound = f
            .params
            .kld
            .particles_for_bins(f.params.kld.occupied_bins(f.poses()));
        assert!(f.len() > 4 * before, "{before} → {}", f.len());
        assert!(
            f.len() as f64 >= 0.5 * bound.min(200_000.0),
            "{} {bound}",
            f.len()
        );
        let total: f64 = f.particles().weights().iter().sum();
        assert!((total - 1.0).abs() < 1e-9, "{total}");
        // The first particles are the followers moved, as without growth.
        let k = before - g.injected_tail;
        let seed = derived_seed(g.seed, g.steps, PURPOSE_PREDICT);
        let sampler = MotionSampler::new(
            &Motion::Odometry(d),
            &g.params.motion,
            &g.params.unknown_motion,
        );
        let moved_only = moved(g.poses(), &sampler, seed);
        assert_eq!(&f.poses()[..k], &moved_only[..k]);
        g.predict(&Motion::Odometry(d));
        assert_eq!(f.poses(), g.poses(), "a function of the seed");
    }

    #[test]
    fn bad_likelihoods_and_settings_are_errors() {
        let s = space();
        let mut f = ParticleFilter::global(&s, params(1000), 0).unwrap();
        let mut ll = vec![0.0; 1000];
        ll[17] = f64::NAN;
        let e = f.update(&ll).unwrap_err().to_string();
        assert!(e.contains("particle 17"), "{e}");
        assert!(f.update(&[0.0; 3]).is_err());
        let e = f
            .update_heard(&[0.0; 1000], Some(&[0.0; 3]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("3 heard likelihoods for 1000"), "{e}");
        let mut heard = vec![0.0; 1000];
        heard[5] = f64::INFINITY;
        let e = f
            .update_heard(&[0.0; 1000], Some(&heard))
            .unwrap_err()
            .to_string();
        assert!(e.contains("heard likelihood of particle 5"), "{e}");
        let bad = FilterParams {
            min_particles: 10,
            max_particles: 5,
            ..Default::default()
        };
        assert!(ParticleFilter::global(&s, bad, 0).is_err());
        let not_psd = Covariance::diagonal(-1.0, 1.0, 1.0);
        assert!(ParticleFilter::around(Pose2::default(), &not_psd, params(1000), 0).is_err());
    }

    #[test]
    fn a_start_around_a_pose_follows_its_covariance() {
        let cov = Covariance([[0.04, 0.01, 0.0], [0.01, 0.09, 0.0], [0.0, 0.0, 0.01]]);
        let f = ParticleFilter::around(Pose2::new(1.0, 2.0, 3.0), &cov, params(40_000), 5).unwrap();
        let m = f.particles().mean();
        assert!(m.distance_m(&Pose2::new(1.0, 2.0, 3.0)) < 0.01, "{m:?}");
        let c = Covariance::of_weighted(
            f.poses().iter().map(|p| (Pose2::from(*p), 1.0)),
            Pose2::new(1.0, 2.0, 3.0),
        );
        for i in 0..3 {
            for j in 0..3 {
                assert!((c.0[i][j] - cov.0[i][j]).abs() < 0.004, "{i}{j}: {:?}", c.0);
            }
        }
    }
}
