//! [`TrackingSession`]: a robot followed frame by frame on one prepared map, with the
//! particle filter of [`crate::mcl::particle_filter`] weighed by the global step's
//! likelihoods. [`TrackingSession::step`]: check the frame → predict from the odometry
//! increment → weigh the particles by the frame's likelihood, prepared once
//! (`FrameLikelihood`, which also draws a lost filter's injected hypotheses: sensor
//! resetting) → estimate → resample.
//!
//! The likelihoods, and why they differ from the global step's (evidence:
//! `docs/results.md#discussion`, the items on tracking):
//! - vision: σ(α(S − μ_S)) (with extents T = D·S + E + C, slope α/D), μ_S over a fixed
//!   uniform `reference` sample so it means what it means globally; vision alone weighs
//!   label sets by the `rescore` estimator's camera model instead
//!   ([`VisionLikelihood::Detection`]), centred and divided by [`DETECTION_TEMPERATURE`],
//!   because S ties every pose that sees the reported labels and more;
//! - scan: log p(Z_s|x)/`scan_temperature`, since the beams are not independent;
//! - fused: log σ(α(S − μ_S)) + log p(Z_s|x)/λ with λ = [`TRACKING_LAMBDA`], not the
//!   paper's 1500, under which the scan only breaks ties and a filter hears nothing of it;
//! - a particle outside the free space weighs 0.
//!
//! The estimate keeps the mode ([`crate::mcl::modes`]) the previous estimate, moved by the
//! odometry, lies in unless another outweighs it `mode_switch_ratio` times, and is the
//! weighted mean of the particles within `ESTIMATE_WINDOW_M` of it, refined on the scan;
//! `converged` says the answer can be handed on (nav2's `/initialpose`): it has followed
//! the odometry within `converged_radius_m` for `converged_frames` frames in a row, no place
//! farther away holds a tenth (1/`mode_switch_ratio`) of the weight near it, and no other
//! place out-votes the held track on the scan. The share of the weight near the answer is
//! reported (`share_near`) but not required: a filter split among near-identical twins that
//! the frames have told apart keeps many small modes for a while.
//!
//! Once converged, with a scan, the session holds the robot it found (issue 33: tracking
//! is never worse than localizing each frame alone): the held track, its last answer moved
//! by the odometry, has its predicted region searched at a global query's density every
//! frame ([`ParticleFilter::predict_holding`]), and the answer stays on it while the
//! filter's answer is elsewhere: a place whose refined scan likelihood beats the track's by
//! the switch ratio takes the answer only once it has followed the odometry for
//! `CHALLENGER_ESTABLISHED_FRAMES` frames in a row, and a track out-voted for
//! `HOLD_OUTVOTED_FRAMES` frames in a row is let go.

use super::vision_term::VisionTerm;
use super::{PreparedMap, VisibilityBackend};
use crate::geometry::{Pose2, Pose2f, wrap_angle};
use crate::likelihood::Objective;
use crate::likelihood::extent::ExtentParams;
use crate::likelihood::fusion::fused_log_likelihood;
use crate::likelihood::scan::{ContinuousScan, PreparedScan, ScanModelParams};
use crate::limits::Cancel;
use crate::map::{FootprintMap, LabelId, LabelTable};
use crate::mcl::covariance::Covariance;
use crate::mcl::hypotheses::HypothesisSpace;
use crate::mcl::modes::{
    CANDIDATES, LikelihoodMode, MODE_RADIUS_M, MODE_RADIUS_RAD, best_candidates, cluster_modes,
    tracked_mode,
};
use crate::mcl::particle_filter::{
    FilterParams, Hold, Motion, OdometryDelta, ParticleFilter, ResampleStats, Scorer,
};
use crate::mcl::refine::{RefineParams, refine};
use crate::mcl::rescore::{DetectionModel, RescoreParams, rescore};
use crate::mcl::scoring::{mean_score, scan_log_likelihoods, vision_log_likelihood_by_score};
use crate::observation::{Detections, ResolvedDetections, Scan};
use crate::visibility::RigRays;
use crate::visibility::exact::ExactVisibility;
use crate::{Error, Result};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use std::time::Instant;

/// The scan-only filter's temperature T: log p(Z_s|x)/T.
pub const SCAN_TEMPERATURE: f64 = 10.0;
/// λ of fused tracking (not the global step's; see the module's documentation).
pub const TRACKING_LAMBDA: f64 = 30.0;
/// The particles within this distance and heading of the chosen mode give the estimate
/// (their weighted mean) and its covariance.
pub const ESTIMATE_WINDOW_M: f64 = 1.0;
/// The heading half of that window.
pub const ESTIMATE_WINDOW_RAD: f64 = 1.0;
/// How far from where the odometry carried the estimate a particle still counts as the
/// tracked mode when another mode outweighs it.
const HELD_RADIUS_M: f64 = 2.0;
const HELD_RADIUS_RAD: f64 = 1.0;
/// Frames in a row the answer must follow the odometry before it is `converged`.
pub const CONVERGED_FRAMES: usize = 3;
/// The heaviest modes checked for a rival place when deciding `converged`.
const RIVAL_MODES: usize = 4;
/// Frames in a row another mode may out-vote a found robot's track before the tracker
/// lets it go (a kidnap): about the longest stretch of the real logs where the scan fits
/// the map better elsewhere than at the truth (FHW, frames 55–64 at 1 m).
const HOLD_OUTVOTED_FRAMES: usize = 20;
/// Frames in a row a mode that out-votes the held track must follow the odometry before the
/// answer moves to it. A kidnapped robot, once found, is a mode that moves as the odometry
/// says; the better-fitting places of a real log are not: on FHW at 1 m (frames 48–174)
/// they follow it for at most 4 frames in a row, jumping between twins in between.
pub const CHALLENGER_ESTABLISHED_FRAMES: usize = 5;
/// How close to where the odometry carried it a challenger must be to count as following.
const CHALLENGER_FOLLOWS_M: f64 = 0.5;
/// The camera model's temperature T in vision-only tracking: log L/T. A label the cameras
/// report stays in the reports for 2.2–4.8 consecutive frames on average on the simulated
/// drives off UG/UA (`docs/results.md#discussion`), and whatever makes its report
/// wrong at a pose — a person in front of it, a footprint drawn off, a confusion — stays
/// with it; multiplied frame by frame as if independent, its evidence counts about three
/// times.
pub const DETECTION_TEMPERATURE: f64 = 3.0;
/// The spread (σ of x, y in metres and θ in radians) of a start from a given pose when its
/// covariance is not given: nav2 AMCL's `initial_cov_xx`, `initial_cov_yy` (0.5²) and
/// `initial_cov_aa` ((π/12)²).
pub const START_SIGMA: [f64; 3] = [0.5, 0.5, std::f64::consts::PI / 12.0];

/// The uncorrelated covariance of a start with these σ (x, y in metres, θ in radians).
pub fn start_covariance([sx, sy, st]: [f64; 3]) -> Covariance {
    Covariance::diagonal(sx * sx, sy * sy, st * st)
}

/// How tracking's vision term weighs a frame's reported label sets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum VisionLikelihood {
    /// log σ(α(S − μ_S)) over the rig's rays, as the global step (the paper's likelihood);
    /// with extents, T(x) in place of S(x).
    Score,
    /// The `rescore` estimator's camera model ([`crate::mcl::rescore`]): more rays per
    /// camera, walls occluding, and a label the map puts close in view that the camera did
    /// not report counts against the pose. With extents, plus the extent term of the score,
    /// (α/D)(E − μ_E): where in the image each label was seen.
    Detection,
}

impl VisionLikelihood {
    /// One line for a reader (the Rerun recording's settings).
    pub fn describe(&self) -> &'static str {
        match self {
            VisionLikelihood::Score => "score: log σ(α(S − μ_S)) over the rig's rays (the paper's)",
            VisionLikelihood::Detection => {
                "detection: the rescore estimator's camera model (walls occluding; a label close in view that was not reported counts against the pose; log L divided by the detection temperature, 3 by default), plus the extent term with extents"
            }
        }
    }
}

impl std::fmt::Display for VisionLikelihood {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            VisionLikelihood::Score => "score",
            VisionLikelihood::Detection => "detection",
        })
    }
}

/// Settings of a tracking session.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrackingOptions {
    /// Serialised as `mode`, the name users read (`--mode`, the answer's JSON).
    #[serde(rename = "mode")]
    pub objective: Objective,
    pub filter: FilterParams,
    pub seed: u64,
    pub alpha: f64,
    pub lambda: f64,
    pub scan_model: ScanModelParams,
    /// Scan mode: the scan's log-likelihood is divided by this.
    pub scan_temperature: f64,
    pub visibility: VisibilityBackend,
    /// Uniform hypotheses whose mean S is μ_S.
    pub reference: usize,
    /// Refine the estimate on the scan (scan and fused modes).
    pub refine: bool,
    pub refine_params: RefineParams,
    /// `converged`: the answer followed the odometry within this distance …
    pub converged_radius_m: f64,
    /// … for this many frames in a row.
    pub converged_frames: usize,
    /// Another mode takes the estimate from the tracked one when it outweighs it this many
    /// times (1: the heaviest mode every frame).
    pub mode_switch_ratio: f64,
    pub exclude_labels: Vec<String>,
    /// The extent likelihood: used when the detections carry extents and it is enabled, as
    /// in the global step.
    pub extent: ExtentParams,
    /// The vision term's likelihood; `None`: [`VisionLikelihood::Detection`] for vision
    /// alone, [`VisionLikelihood::Score`] when fused with the scan (which makes the estimate
    /// precise).
    pub vision_likelihood: Option<VisionLikelihood>,
    /// Rays per camera of [`VisionLikelihood::Detection`].
    pub detection_rays_per_camera: usize,
    /// The camera model of [`VisionLikelihood::Detection`].
    pub detection_model: DetectionModel,
    /// [`VisionLikelihood::Detection`]'s log L is divided by this (T; 1: untempered).
    pub detection_temperature: f64,
    /// Start from N(pose, covariance) instead of the global hypotheses.
    #[serde(skip)]
    pub start: Option<(Pose2, Covariance)>,
}

impl Default for TrackingOptions {
    fn default() -> Self {
        TrackingOptions {
            objective: Objective::Fused,
            filter: FilterParams::default(),
            seed: 0,
            alpha: crate::likelihood::vision::DEFAULT_ALPHA,
            lambda: TRACKING_LAMBDA,
            scan_model: ScanModelParams::default(),
            scan_temperature: SCAN_TEMPERATURE,
            visibility: VisibilityBackend::Fast,
            reference: 4096,
            refine: true,
            refine_params: RefineParams {
                max_shift_m: 0.5,
                starts: 1,
                ..RefineParams::default()
            },
            converged_radius_m: 0.5,
            converged_frames: CONVERGED_FRAMES,
            mode_switch_ratio: 10.0,
            exclude_labels: vec![],
            extent: ExtentParams::default(),
            vision_likelihood: None,
            detection_rays_per_camera: RescoreParams::default().rays_per_camera,
            detection_model: DetectionModel::default(),
            detection_temperature: DETECTION_TEMPERATURE,
            start: None,
        }
    }
}

impl TrackingOptions {
    pub fn validate(&self) -> Result<()> {
        self.filter.validate()?;
        for (name, v) in [
            ("alpha", self.alpha),
            ("lambda", self.lambda),
            ("scan_temperature", self.scan_temperature),
            ("detection_temperature", self.detection_temperature),
            ("converged_radius_m", self.converged_radius_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::invalid(format!(
                    "{name} must be a finite number greater than 0, got {v}"
                )));
            }
        }
        if !(self.mode_switch_ratio.is_finite() && self.mode_switch_ratio >= 1.0) {
            return Err(Error::invalid(format!(
                "mode_switch_ratio must be a finite number of at least 1, got {}",
                self.mode_switch_ratio
            )));
        }
        if self.converged_frames == 0 {
            return Err(Error::invalid("converged_frames must be at least 1"));
        }
        self.extent.validate()?;
        if self.reference == 0 {
            return Err(Error::invalid("reference must be at least 1"));
        }
        if !(2..=MAX_DETECTION_RAYS).contains(&self.detection_rays_per_camera) {
            return Err(Error::invalid(format!(
                "detection_rays_per_camera must lie in 2..={MAX_DETECTION_RAYS}, got {}",
                self.detection_rays_per_camera
            )));
        }
        Ok(())
    }

    /// The vision likelihood the frames are weighed by: the option, else the mode's default.
    pub fn resolved_vision_likelihood(&self) -> VisionLikelihood {
        self.vision_likelihood.unwrap_or(match self.objective {
            Objective::Vision => VisionLikelihood::Detection,
            _ => VisionLikelihood::Score,
        })
    }
}

/// Reference poses (of the session's uniform sample) whose mean log L centres
/// [`VisionLikelihood::Detection`].
const DETECTION_REFERENCE: usize = 512;

/// The most rays per camera [`VisionLikelihood::Detection`] casts.
pub const MAX_DETECTION_RAYS: usize = 360;

/// One frame of a drive: its time, the robot's odometry pose (any odometry frame; only
/// increments count) and what it observed.
#[derive(Clone, Copy, Debug)]
pub struct TrackFrame<'a> {
    pub id: &'a str,
    /// Seconds, not decreasing along a session.
    pub t: f64,
    pub odometry: Option<Pose2>,
    pub detections: Option<&'a Detections>,
    pub scan: Option<&'a Scan>,
}

/// What one frame gave.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrackStep {
    pub id: String,
    pub t: f64,
    /// The estimate (refined when refined).
    pub pose: Pose2,
    /// The particles' estimate before refinement.
    pub filter_pose: Pose2,
    pub refined: bool,
    /// The vision term scored the detections' extents (T, or the camera model plus E), not
    /// only their labels.
    pub extents: bool,
    /// The vision likelihood that weighed this frame (`None`: no vision term).
    pub vision_likelihood: Option<VisionLikelihood>,
    pub covariance: Covariance,
    /// The answer can be handed on: steady for `converged_frames`, not split, not out-voted
    /// (see the module's documentation).
    pub converged: bool,
    /// Frames in a row the answer has followed the odometry within `converged_radius_m`.
    pub steady_frames: usize,
    /// A place away from the answer holds a tenth of the weight near it or more.
    pub split: bool,
    /// Particles weighted in this frame.
    pub particles: usize,
    /// Particles after resampling (the next frame's).
    pub particles_next: usize,
    pub effective_size: f64,
    pub resampled: bool,
    /// Global hypotheses injected by the recovery.
    pub injected: usize,
    /// Global hypotheses scored by the frame's likelihood to draw the injected ones from
    /// (0 when none were injected, or drawn uniformly).
    pub proposals: usize,
    /// Modes among the best particles, and the estimate's share of their weight.
    pub mode_count: usize,
    pub share: f64,
    /// The share of all the weight within `converged_radius_m` and 0.5 rad of the estimate.
    pub share_near: f64,
    /// The recovery's averages after this frame.
    pub w_slow: f64,
    pub w_fast: f64,
    pub warnings: Vec<String>,
    pub time_ms: f64,
}

/// A robot tracked on one map.
pub struct TrackingSession {
    prepared: Arc<PreparedMap>,
    labels: LabelTable,
    excluded: Vec<LabelId>,
    options: TrackingOptions,
    filter: ParticleFilter,
    reference: Vec<Pose2f>,
    /// The previous frame's time and odometry.
    last: Option<(f64, Option<Pose2>)>,
    scan_table: Option<PreparedScan>,
    frames: usize,
    /// The previous frame's estimate (before refinement).
    last_estimate: Option<Pose2>,
    /// The robot the tracker has found, held against the filter's modes.
    held: Option<HeldTrack>,
    /// The previous frame's answer, and for how many frames in a row the answers have
    /// followed the odometry within `converged_radius_m`.
    last_answer: Option<Pose2>,
    steady_frames: usize,
}

/// A robot the tracker has found: where it is by its last answer and the odometry since,
/// for how many frames in a row another mode's scan likelihood has out-voted it, and that
/// mode as last seen.
#[derive(Clone, Copy, Debug, PartialEq)]
struct HeldTrack {
    pose: Pose2,
    outvoted: usize,
    challenger: Option<Challenger>,
}

/// The filter's answer while it out-votes the held track, and for how many frames in a row
/// it has moved as the odometry says (within `CHALLENGER_FOLLOWS_M`).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Challenger {
    pose: Pose2,
    frames: usize,
}

impl HeldTrack {
    fn at(pose: Pose2) -> HeldTrack {
        HeldTrack {
            pose,
            outvoted: 0,
            challenger: None,
        }
    }
}

impl TrackingSession {
    /// A session on `prepared` (the geometry of `footprints`), or an error when the options,
    /// the map or the start do not fit; stopped by `cancel` (a million particles take a
    /// while to draw).
    pub fn new(
        footprints: &FootprintMap,
        prepared: Arc<PreparedMap>,
        options: TrackingOptions,
        cancel: &Cancel,
    ) -> Result<TrackingSession> {
        options.validate()?;
        let labels = footprints.label_table();
        if labels.footprint_label.len() != prepared.n_footprints {
            return Err(Error::invalid(
                "the footprints changed shape since the map was prepared; prepare it again",
            ));
        }
        let excluded = labels.ids_to_exclude(&options.exclude_labels)?;
        let needs_vision = matches!(options.objective, Objective::Vision | Objective::Fused);
        let needs_scan = matches!(options.objective, Objective::Scan | Objective::Fused);
        if needs_vision && footprints.is_empty() {
            return Err(Error::invalid(format!(
                "{} tracking needs footprints, and the map has none",
                options.objective
            )));
        }
        if needs_scan && prepared.field.is_none() {
            return Err(Error::invalid(format!(
                "{} tracking needs an occupancy grid (map.yaml) for the scan likelihood",
                options.objective
            )));
        }
        let filter = match options.start {
            Some((pose, cov)) => {
                let filter = ParticleFilter::around(pose, &cov, options.filter, options.seed)?;
                // Every particle off the free space would weigh nothing, frame after frame:
                // a start off the map (or inside a wall) is a mistake to say, not to follow.
                let space = &prepared.space;
                if !filter
                    .poses()
                    .iter()
                    .any(|p| space.contains([p.x as f64, p.y as f64]))
                {
                    return Err(Error::invalid(format!(
                        "start ({}, {}): none of the {} particles drawn around it lies in the map's free space; give a pose on the map",
                        pose.x,
                        pose.y,
                        filter.len()
                    )));
                }
                filter
            }
            None => ParticleFilter::global(&prepared.space, options.filter, options.seed)?,
        };
        cancel.check("the tracking session's start")?;
        let reference = prepared
            .space
            .sample(options.reference, options.seed ^ 0x5EED_0F5E_7E7E_CE00);
        cancel.check("the tracking session's start")?;
        Ok(TrackingSession {
            prepared,
            labels,
            excluded,
            options,
            filter,
            reference,
            last: None,
            scan_table: None,
            frames: 0,
            last_estimate: None,
            held: None,
            last_answer: None,
            steady_frames: 0,
        })
    }

    pub fn options(&self) -> &TrackingOptions {
        &self.options
    }

    pub fn filter(&self) -> &ParticleFilter {
        &self.filter
    }

    /// Where the prediction holds a found robot: its last answer, the predicted region
    /// searched at the density of a global query of `initial_particles` hypotheses.
    fn hold(&self) -> Option<Hold> {
        // Vision alone has no scan to say whether the held track is still supported.
        if self.options.objective == Objective::Vision {
            return None;
        }
        let pose = self.held?.pose;
        let volume = self.prepared.space.area_m2() * std::f64::consts::TAU;
        Some(Hold {
            pose,
            density: self.options.filter.initial_particles as f64 / volume.max(1e-9),
        })
    }

    /// Frames processed so far.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Follow the robot through one more frame: check → predict → weigh → estimate →
    /// resample. A frame refused, or stopped by `cancel` (checked between the stages and
    /// last just before the step is committed), leaves the session exactly as it was: the
    /// same frame stepped again gives what it would have given the first time.
    pub fn step(&mut self, frame: &TrackFrame, cancel: &Cancel) -> Result<TrackStep> {
        // The filter as it was, to return to when the step stops after the particles moved
        // (a copy of 20 bytes a particle: cheap beside the step, and obviously exact).
        let before = self.filter.clone();
        let step = self.step_or_stop(frame, cancel);
        if step.is_err() {
            self.filter = before;
        }
        step
    }

    /// [`Self::step`], leaving the filter changed when it fails: everything but the filter
    /// is committed only after the last check.
    fn step_or_stop(&mut self, frame: &TrackFrame, cancel: &Cancel) -> Result<TrackStep> {
        let t0 = Instant::now();
        let at = format!("frame {}", frame.id);
        let stop = || cancel.check(&at);
        let mut warnings = vec![];
        let (motion, resolved) = self.check_frame(frame, &at, &mut warnings)?;
        // The frame's likelihood, prepared once for the particles and, when the filter is
        // lost, for the global hypotheses its injected ones are drawn from. Everything that
        // can refuse the frame runs before the particles move: a refused frame leaves the
        // session as it was.
        let prepared = Arc::clone(&self.prepared);
        let vision = self.vision_term(&prepared, resolved.as_ref(), &at, &mut warnings)?;
        let extents = vision.as_ref().is_some_and(|v| v.term.extent().is_some());
        let (scan_table, continuous) = self.scan_terms(frame, &at, &mut warnings);
        stop()?;
        let hold = self.hold();
        self.filter.predict_holding(&motion, hold.as_ref());
        stop()?;
        let likelihood = FrameLikelihood {
            vision,
            scan: scan_table.as_ref(),
            objective: self.options.objective,
            lambda: self.options.lambda,
            scan_temperature: self.options.scan_temperature,
            space: &prepared.space,
        };
        let weighed = self.weigh(&likelihood)?;
        stop()?;
        let estimate = self.estimate(&motion, continuous.as_ref());
        stop()?;
        // A lost filter draws its global hypotheses from this frame's likelihood (sensor
        // resetting). As AMCL, only a sensor update resamples: a blind frame only moved the
        // particles, and resampling or injecting on it would throw away what the last
        // observation said.
        // Once cancelled, the proposals are not scored (the injected ones fall back to a
        // uniform draw, thrown away with the step below).
        let score = |poses: &[Pose2f]| {
            if cancel.is_cancelled() {
                vec![f64::NEG_INFINITY; poses.len()]
            } else {
                likelihood.log_likelihoods(poses)
            }
        };
        let r = if weighed.observed {
            self.filter
                .resample_with(&prepared.space, Some(&score as Scorer))
        } else {
            ResampleStats::unchanged(self.filter.len())
        };
        // The last check: from here on the step is committed.
        stop()?;
        if let Some(t) = scan_table {
            self.scan_table = Some(t);
        }
        self.last = Some((frame.t, frame.odometry));
        self.last_estimate = Some(estimate.filter_pose);
        let steady = self.last_answer.is_some_and(|p| {
            carried(p, &motion).distance_m(&estimate.pose) <= self.options.converged_radius_m
        });
        self.steady_frames = if steady { self.steady_frames + 1 } else { 1 };
        self.last_answer = Some(estimate.pose);
        let outvoted = estimate.held.is_some_and(|h| h.outvoted > 0);
        let converged =
            self.steady_frames >= self.options.converged_frames && !estimate.split && !outvoted;
        self.held = estimate
            .held
            .or(converged.then_some(HeldTrack::at(estimate.pose)));
        self.frames += 1;
        let rec = self.filter.recovery();
        Ok(TrackStep {
            id: frame.id.to_string(),
            t: frame.t,
            pose: estimate.pose,
            filter_pose: estimate.filter_pose,
            refined: estimate.refined,
            extents,
            vision_likelihood: weighed.vision_likelihood,
            covariance: estimate.covariance,
            converged,
            steady_frames: self.steady_frames,
            split: estimate.split,
            particles: weighed.particles,
            particles_next: r.particles,
            effective_size: weighed.effective_size,
            resampled: r.resampled,
            injected: r.injected,
            proposals: r.proposals,
            mode_count: estimate.mode_count,
            share: estimate.share,
            share_near: estimate.share_near,
            w_slow: rec.w_slow,
            w_fast: rec.w_fast,
            warnings,
            time_ms: t0.elapsed().as_secs_f64() * 1e3,
        })
    }

    /// The frame's time, odometry, detections and scan checked; the motion since the last
    /// frame, and the detections as label ids.
    fn check_frame(
        &self,
        frame: &TrackFrame,
        at: &str,
        warnings: &mut Vec<String>,
    ) -> Result<(Motion, Option<ResolvedDetections>)> {
        if !frame.t.is_finite() {
            return Err(Error::invalid(format!(
                "{at}: time t = {} is not finite",
                frame.t
            )));
        }
        if let Some(o) = frame.odometry
            && !o.is_finite()
        {
            return Err(Error::invalid(format!(
                "{at}: field `odometry` is not finite ({}, {}, {})",
                o.x, o.y, o.theta
            )));
        }
        let motion = self.motion_to(frame, at, warnings)?;
        let resolved = match frame.detections {
            Some(d) => Some(
                ResolvedDetections::resolve(
                    d,
                    &self.labels,
                    &self.excluded,
                    self.prepared.rays.cameras.len(),
                )
                .map_err(|e| Error::invalid(format!("{at}: field `detections`: {e}")))?,
            ),
            None => None,
        };
        if let Some(s) = frame.scan {
            s.validate(&format!("{at}: field `scan`"))?;
        }
        Ok((motion, resolved))
    }

    /// The motion from the last frame to `frame`: its odometry increment, or an unknown
    /// drive's over the time between them.
    fn motion_to(
        &self,
        frame: &TrackFrame,
        at: &str,
        warnings: &mut Vec<String>,
    ) -> Result<Motion> {
        Ok(match self.last {
            None => Motion::None,
            Some((t_prev, _)) if frame.t < t_prev => {
                return Err(Error::invalid(format!(
                    "{at}: time goes back (t = {} s after t = {t_prev} s); frames must come in time order",
                    frame.t
                )));
            }
            Some((_, Some(prev))) if frame.odometry.is_some() => Motion::Odometry(
                OdometryDelta::between(&prev, &frame.odometry.expect("checked"), at)?,
            ),
            Some((t_prev, prev)) => {
                warnings.push(format!(
                    "{at}: no odometry {}; predicted with the motion of an unknown drive over {:.2} s",
                    if prev.is_none() {
                        "for the previous frame"
                    } else {
                        "for this frame"
                    },
                    frame.t - t_prev
                ));
                Motion::Unknown {
                    dt_s: frame.t - t_prev,
                }
            }
        })
    }

    /// The frame's vision term (vision and fused modes, when a camera reported a map label):
    /// S or T with μ and α over the reference sample, or the camera model.
    fn vision_term<'p>(
        &self,
        prepared: &'p PreparedMap,
        resolved: Option<&ResolvedDetections>,
        at: &str,
        warnings: &mut Vec<String>,
    ) -> Result<Option<FrameVision<'p>>> {
        if !matches!(self.options.objective, Objective::Vision | Objective::Fused) {
            return Ok(None);
        }
        let r = match resolved {
            Some(r) if r.labels.iter().any(|l| !l.is_empty()) => r,
            Some(_) => {
                warnings.push(format!(
                    "{at}: no usable label (no camera reported a map label); the vision term is flat"
                ));
                return Ok(None);
            }
            None => {
                warnings.push(format!("{at}: no detections; the vision term is skipped"));
                return Ok(None);
            }
        };
        let vision = VisionTerm::new(
            prepared,
            self.options.visibility,
            r,
            &self.labels,
            self.options.alpha,
            &self.options.extent,
        )
        .map_err(|e| Error::invalid(format!("{at}: {e}")))?;
        let mut term = FrameVision {
            term: vision,
            mu: 0.0,
            detection: None,
        };
        if self.options.resolved_vision_likelihood() == VisionLikelihood::Detection {
            let reference = &self.reference[..self.reference.len().min(DETECTION_REFERENCE)];
            term.detection = Some(DetectionTerm::new(
                prepared,
                &self.labels,
                &self.excluded,
                &self.options,
                r,
                reference,
            ));
            if term.term.extent().is_some() {
                let e = term.term.extent_scores(reference);
                term.mu = e.iter().sum::<f64>() / e.len().max(1) as f64;
            }
        } else {
            term.mu = mean_score(&term.term.scores(&self.reference));
        }
        Ok(Some(term))
    }

    /// The frame's scan term (scan and fused modes, when the frame has a scan): the
    /// likelihood-field table, reusing the last frame's when the beams are the same, and
    /// the continuous scan the refinement uses.
    fn scan_terms(
        &self,
        frame: &TrackFrame,
        at: &str,
        warnings: &mut Vec<String>,
    ) -> (Option<PreparedScan>, Option<ContinuousScan>) {
        if !matches!(self.options.objective, Objective::Scan | Objective::Fused) {
            return (None, None);
        }
        let Some(scan) = frame.scan else {
            warnings.push(format!("{at}: no scan; the scan term is skipped"));
            return (None, None);
        };
        let field = self.prepared.field.as_ref().expect("checked at the start");
        let table = match &self.scan_table {
            Some(prev) => prev.for_next_scan(field, scan, &self.options.scan_model),
            None => PreparedScan::new(field, scan, &self.options.scan_model),
        };
        let continuous = ContinuousScan::new(
            scan,
            &self.options.scan_model,
            self.options.refine_params.max_beams,
        );
        (Some(table), Some(continuous))
    }

    /// w ∝ w·p(Z|x) on the particles; a frame without any observation only moved them.
    fn weigh(&mut self, likelihood: &FrameLikelihood) -> Result<Weighed> {
        let observed = likelihood.observes();
        let vision_likelihood = likelihood.vision.as_ref().map(|v| match v.detection {
            Some(_) => VisionLikelihood::Detection,
            None => VisionLikelihood::Score,
        });
        if !observed {
            return Ok(Weighed {
                observed,
                vision_likelihood,
                effective_size: self.filter.particles().effective_size(),
                particles: self.filter.len(),
            });
        }
        let (ll, heard) = likelihood.weights_and_heard(self.filter.poses());
        let u = self.filter.update_heard(&ll, heard.as_deref())?;
        Ok(Weighed {
            observed,
            vision_likelihood,
            effective_size: u.effective_size,
            particles: u.particles,
        })
    }

    /// The estimate from the weighed particles: the mode the previous estimate, moved by
    /// the odometry, lies in keeps it unless another outweighs it; the weighted mean of the
    /// particles near that mode, refined on the scan when it improves the scan's likelihood.
    fn estimate(&self, motion: &Motion, continuous: Option<&ContinuousScan>) -> FrameEstimate {
        let log_w: Vec<f64> = self
            .filter
            .particles()
            .weights()
            .par_iter()
            .map(|w| w.ln())
            .collect();
        let poses = self.filter.poses();
        let candidates = best_candidates(&log_w, CANDIDATES);
        let max = candidates.first().map_or(0.0, |&i| log_w[i]);
        let modes = cluster_modes(poses, &log_w, &candidates, max);
        let particles = self.filter.particles();
        let tracked = self.last_estimate.map(|p| carried(p, motion));
        let chosen = tracked_mode(&modes, tracked.as_ref(), self.options.mode_switch_ratio)
            .map(|i| &modes[i]);
        let held = tracked.and_then(|t| self.held_against_switch(t, chosen?.pose, continuous));
        // The weighted mean of the particles near the chosen mode, the same window whose
        // spread is the covariance: the mode's own mean leans toward its seed, the best
        // particle, which under flat likelihoods is a noisy place.
        let filter_pose = match (held, chosen) {
            (Some(h), _) => particles.mean_near(&h, ESTIMATE_WINDOW_M, ESTIMATE_WINDOW_RAD),
            (None, Some(m)) => particles.mean_near(&m.pose, ESTIMATE_WINDOW_M, ESTIMATE_WINDOW_RAD),
            (None, None) => particles.mean(),
        };
        let covariance =
            particles.covariance_near(&filter_pose, ESTIMATE_WINDOW_M, ESTIMATE_WINDOW_RAD);
        let share_near = particles.share_near(&filter_pose, self.options.converged_radius_m, 0.5);
        let mut estimate = FrameEstimate {
            pose: filter_pose,
            filter_pose,
            covariance,
            refined: false,
            mode_count: modes.len(),
            share: chosen.map_or(0.0, |m| m.weight),
            share_near,
            held: None,
            split: false,
        };
        if self.options.refine
            && let (Some(cs), Some(field)) = (continuous, &self.prepared.field)
            && cs.beams() > 0
        {
            let r = refine(field, cs, filter_pose, &self.options.refine_params, |_| {
                true
            });
            if r.log_likelihood > r.start_log_likelihood {
                estimate.pose = r.pose;
                estimate.covariance = r.covariance(&covariance).unwrap_or(covariance);
                estimate.refined = true;
            }
        }
        let mut estimate = self.held_track(estimate, motion, continuous);
        estimate.split = self.split(&estimate.pose, &modes);
        estimate
    }

    /// The filter is split: one of the heaviest modes away from `pose` (farther than twice
    /// the held radius, or turned by more than twice its heading half) holds, within the
    /// held radius, at least 1/`mode_switch_ratio` of the weight near `pose`. The weights
    /// near each place, not the modes' shares: the modes are clustered from the frame's
    /// best particles, which a resampled cloud's density, the filter's memory of the past
    /// frames, does not enter.
    fn split(&self, pose: &Pose2, modes: &[LikelihoodMode]) -> bool {
        let particles = self.filter.particles();
        let near = |p: &Pose2| particles.share_near(p, HELD_RADIUS_M, HELD_RADIUS_RAD);
        let here = near(pose);
        modes
            .iter()
            .filter(|m| {
                m.pose.distance_m(pose) > 2.0 * HELD_RADIUS_M
                    || wrap_angle(m.pose.theta - pose.theta).abs() > 2.0 * HELD_RADIUS_RAD
            })
            .take(RIVAL_MODES)
            .any(|m| near(&m.pose) * self.options.mode_switch_ratio >= here)
    }

    /// The answer held at the robot the tracker has found. The held track moves by the
    /// odometry, and the answer stays on it (refined on the scan from where the odometry
    /// carried it and from its best particle within a mode's radius: farther, a track whose
    /// scan fits badly would drift to whatever fits less badly) unless the filter's answer
    /// is a different place whose refined scan likelihood beats the track's by the switch
    /// ratio, tempered as the weights are. Such a challenger takes the answer, and the
    /// track, only once it has followed the odometry for `CHALLENGER_ESTABLISHED_FRAMES`
    /// frames in a row (a kidnapped robot found again); a track out-voted for
    /// `HOLD_OUTVOTED_FRAMES` frames in a row is let go. So a stretch where the scan fits
    /// the map better elsewhere (a map that changed, a twin corridor) takes neither the
    /// answer nor the robot. Without a scan the answer leads.
    fn held_track(
        &self,
        mut e: FrameEstimate,
        motion: &Motion,
        continuous: Option<&ContinuousScan>,
    ) -> FrameEstimate {
        let Some(h) = self.held else {
            return e;
        };
        let moved = carried(h.pose, motion);
        let (Some(cs), Some(field)) = (continuous, self.prepared.field.as_ref()) else {
            e.held = Some(HeldTrack::at(e.pose));
            return e;
        };
        if cs.beams() == 0 || e.pose.distance_m(&moved) <= HELD_RADIUS_M {
            e.held = Some(HeldTrack::at(e.pose));
            return e;
        }
        let particles = self.filter.particles();
        let params = &self.options.refine_params;
        let from_moved = refine(field, cs, moved, params, |_| true);
        let mut held = particles
            .best_near(&moved, MODE_RADIUS_M, MODE_RADIUS_RAD)
            .map(|p| refine(field, cs, p, params, |_| true))
            .filter(|r| r.log_likelihood >= from_moved.log_likelihood)
            .unwrap_or_else(|| from_moved.clone());
        let answer = refine(field, cs, e.pose, params, |_| true).log_likelihood;
        let gain = (answer - held.log_likelihood) / self.tempering();
        let mut track = HeldTrack::at(held.pose);
        if gain >= self.options.mode_switch_ratio.ln() {
            let follows = h
                .challenger
                .filter(|c| carried(c.pose, motion).distance_m(&e.pose) <= CHALLENGER_FOLLOWS_M);
            let frames = follows.map_or(1, |c| c.frames + 1);
            if frames >= CHALLENGER_ESTABLISHED_FRAMES {
                e.held = Some(HeldTrack::at(e.pose));
                return e;
            }
            if h.outvoted + 1 > HOLD_OUTVOTED_FRAMES {
                e.held = None;
                return e;
            }
            // Out-voted, the track moves by the odometry alone and the answer is refined
            // from there only: refined from its best particle too, frame after frame, a
            // track the scan does not support would wander off with the particles.
            held = from_moved;
            track = HeldTrack {
                pose: moved,
                outvoted: h.outvoted + 1,
                challenger: Some(Challenger {
                    pose: e.pose,
                    frames,
                }),
            };
        }
        let filter_pose = particles.mean_near(&held.pose, ESTIMATE_WINDOW_M, ESTIMATE_WINDOW_RAD);
        let covariance =
            particles.covariance_near(&filter_pose, ESTIMATE_WINDOW_M, ESTIMATE_WINDOW_RAD);
        FrameEstimate {
            pose: held.pose,
            filter_pose,
            covariance: held.covariance(&covariance).unwrap_or(covariance),
            refined: true,
            share_near: particles.share_near(&held.pose, self.options.converged_radius_m, 0.5),
            held: Some(track),
            ..e
        }
    }

    /// The temperature of the scan term in the weights.
    fn tempering(&self) -> f64 {
        match self.options.objective {
            Objective::Fused => self.options.lambda,
            _ => self.options.scan_temperature,
        }
    }

    /// A switch away from the tracked mode, checked on the scan: the estimate leaves the
    /// mode the odometry carried it to (the best particle within `HELD_RADIUS_M` of
    /// `tracked`) only when the other mode's refined scan likelihood is better by the
    /// switch ratio, tempered as the weights are. The particles' weights alone would let
    /// a twin's cloud, or a recovery's injected hypotheses, take the estimate from a mode
    /// the scan still supports. `Some(pose)`: stay at this particle; `None`: the choice
    /// stands (no switch, no scan, or the other mode is clearly better).
    fn held_against_switch(
        &self,
        tracked: Pose2,
        other: Pose2,
        continuous: Option<&ContinuousScan>,
    ) -> Option<Pose2> {
        let (cs, field) = (continuous?, self.prepared.field.as_ref()?);
        if cs.beams() == 0 || other.distance_m(&tracked) <= HELD_RADIUS_M {
            return None;
        }
        let held = self
            .filter
            .particles()
            .best_near(&tracked, HELD_RADIUS_M, HELD_RADIUS_RAD)?;
        let params = &self.options.refine_params;
        let ll = |p: Pose2| refine(field, cs, p, params, |_| true).log_likelihood;
        let gain = (ll(other) - ll(held)) / self.tempering();
        (gain < self.options.mode_switch_ratio.ln()).then_some(held)
    }

    /// At most `k` particles (every n/k-th) with their weights, for display.
    pub fn particles_sample(&self, k: usize) -> Vec<(Pose2f, f64)> {
        self.filter.particles().subsample(k)
    }
}

/// What weighing the particles did.
struct Weighed {
    /// The frame observed anything (else it only moved the particles).
    observed: bool,
    vision_likelihood: Option<VisionLikelihood>,
    effective_size: f64,
    particles: usize,
}

/// One frame's estimate from the particles.
struct FrameEstimate {
    /// The answer: `filter_pose`, refined on the scan when that helped.
    pose: Pose2,
    filter_pose: Pose2,
    covariance: Covariance,
    refined: bool,
    mode_count: usize,
    /// The chosen mode's weight, and the weight within the converged radius of the
    /// estimate.
    share: f64,
    share_near: f64,
    /// The held track after this frame (`None`: none, or released).
    held: Option<HeldTrack>,
    /// See [`TrackingSession::split`].
    split: bool,
}

/// Where the odometry carries `pose` over `motion`.
fn carried(pose: Pose2, motion: &Motion) -> Pose2 {
    match motion {
        Motion::Odometry(d) => pose.compose(&d.as_pose()),
        _ => pose,
    }
}

/// The vision term of one frame ([`VisionTerm`]: S, or T with extents) with its mean over
/// the session's reference sample, or the camera model.
struct FrameVision<'a> {
    term: VisionTerm<'a>,
    /// μ_S (μ_T) over the session's reference sample; under the camera model with extents,
    /// μ_E, the mean of E + C over its reference poses.
    mu: f64,
    /// [`VisionLikelihood::Detection`]: weighs the poses in place of the score.
    detection: Option<DetectionTerm<'a>>,
}

/// [`VisionLikelihood::Detection`] for one frame: log L of the reported label sets under
/// the rescore estimator's camera model, centred and divided by `temperature`.
struct DetectionTerm<'a> {
    vis: &'a ExactVisibility,
    rays: RigRays,
    observed: Vec<Vec<LabelId>>,
    footprint_label: Vec<LabelId>,
    model: DetectionModel,
    /// The mean log L over a uniform reference sample, subtracted as μ_S is from S: the
    /// weights do not change, but log L's scale does with how many labels are in view, and
    /// the recovery's averages (w_slow, w_fast) compare frames; uncentred, a frame that sees
    /// more labels looked like a lost robot.
    mean_reference: f64,
    temperature: f64,
}

impl<'a> DetectionTerm<'a> {
    fn new(
        prepared: &'a PreparedMap,
        labels: &LabelTable,
        excluded: &[LabelId],
        options: &TrackingOptions,
        detections: &ResolvedDetections,
        reference: &[Pose2f],
    ) -> DetectionTerm<'a> {
        let mut rig = prepared.rig.clone();
        for c in &mut rig.cameras {
            c.rays = options.detection_rays_per_camera;
        }
        let mut term = DetectionTerm {
            // Walls occlude the cameras when the map has a grid, as in the rescore estimator.
            vis: prepared.occluded.as_deref().unwrap_or(&prepared.exact),
            rays: RigRays::from(&rig),
            observed: detections.labels.clone(),
            footprint_label: labels.footprint_labels_excluding(excluded),
            model: options.detection_model,
            mean_reference: 0.0,
            temperature: options.detection_temperature,
        };
        let l = term.untempered(reference);
        term.mean_reference = l.iter().sum::<f64>() / l.len().max(1) as f64;
        term
    }

    fn untempered(&self, poses: &[Pose2f]) -> Vec<f64> {
        rescore(
            self.vis,
            &self.rays,
            &self.observed,
            &self.footprint_label,
            &self.model,
            poses,
        )
    }

    /// (log L − its reference mean)/T, per pose.
    fn log_likelihoods(&self, poses: &[Pose2f]) -> Vec<f64> {
        let mut l = self.untempered(poses);
        let (mean, t) = (self.mean_reference, self.temperature);
        l.par_iter_mut().for_each(|v| *v = (*v - mean) / t);
        l
    }
}

/// One frame's log-likelihood, prepared once and evaluated on any poses: the particles,
/// and the global hypotheses a lost filter draws from.
struct FrameLikelihood<'a> {
    vision: Option<FrameVision<'a>>,
    scan: Option<&'a PreparedScan>,
    objective: Objective,
    lambda: f64,
    scan_temperature: f64,
    space: &'a HypothesisSpace,
}

impl FrameLikelihood<'_> {
    /// Whether the frame observed anything (else it only moves the particles).
    fn observes(&self) -> bool {
        self.vision.is_some() || self.scan.is_some()
    }

    /// log σ(α(S − μ_S)) (or the detection model's log L), log p(Z_s|x)/T or their fusion,
    /// per pose; −∞ outside the free space.
    fn log_likelihoods(&self, poses: &[Pose2f]) -> Vec<f64> {
        self.score(poses, false).0
    }

    /// [`Self::log_likelihoods`], and what the recovery's averages hear when that differs
    /// (`None`: the same). The detection model's centred log L, d, is unbounded, and how far
    /// the robot's place stands above a typical one changes with how many labels are in
    /// view, by orders of magnitude in e^d; averaged as it is, frames that see less looked
    /// like a lost robot. The recovery hears log σ(d) instead, bounded as the score's
    /// σ(α(S − μ_S)): the chance that a pose is the robot's rather than a typical one.
    fn weights_and_heard(&self, poses: &[Pose2f]) -> (Vec<f64>, Option<Vec<f64>>) {
        self.score(poses, true)
    }

    fn score(&self, poses: &[Pose2f], heard: bool) -> (Vec<f64>, Option<Vec<f64>>) {
        let mut ll = vec![0.0f64; poses.len()];
        // ln(1 + e^d) per pose: log σ(d) = d − ln(1 + e^d).
        let mut softplus: Option<Vec<f64>> = None;
        if let Some((v, d)) = self
            .vision
            .as_ref()
            .and_then(|v| Some((v, v.detection.as_ref()?)))
        {
            ll = d.log_likelihoods(poses);
            if v.term.extent().is_some() {
                let e = v.term.extent_scores(poses);
                let (alpha, mu) = (v.term.alpha(), v.mu);
                ll.par_iter_mut()
                    .zip(e.par_iter())
                    .for_each(|(l, &e)| *l += alpha * (e - mu));
            }
            if heard {
                softplus = Some(
                    ll.par_iter()
                        .map(|&d| d.max(0.0) + (-d.abs()).exp().ln_1p())
                        .collect(),
                );
            }
        } else if let Some(v) = &self.vision {
            let s = v.term.scores(poses);
            let by_score = vision_log_likelihood_by_score(&s, v.mu, v.term.alpha());
            ll.par_iter_mut()
                .zip(s.par_iter())
                .for_each(|(l, &s)| *l = by_score[s as usize]);
        }
        if let Some(scan) = self.scan {
            let s = scan_log_likelihoods(scan, poses);
            let (lambda, temp, fused) = (
                self.lambda,
                self.scan_temperature,
                self.objective == Objective::Fused,
            );
            ll.par_iter_mut().zip(s.par_iter()).for_each(|(l, &s)| {
                *l = if fused {
                    fused_log_likelihood(*l, s as f64, lambda)
                } else {
                    s as f64 / temp
                }
            });
        }
        // The robot stands in free space: a particle the motion carried into a wall, into a
        // footprint or off the map cannot be where the robot is, whatever the likelihoods
        // say (with the paper's α and λ they barely tell it from a good one).
        ll.par_iter_mut().zip(poses.par_iter()).for_each(|(l, p)| {
            if !self.space.contains([p.x as f64, p.y as f64]) {
                *l = f64::NEG_INFINITY;
            }
        });
        let heard = softplus.map(|sp| {
            ll.par_iter()
                .zip(sp.par_iter())
                .map(|(l, s)| l - s)
                .collect()
        });
        (ll, heard)
    }
}
