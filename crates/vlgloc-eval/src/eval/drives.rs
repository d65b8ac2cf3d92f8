//! Tracking on a dataset: the particle filter of [`vlgloc_core::localizer::tracker`] run over the
//! frames in order with their odometry (`vlgloc track`, the eval methods `track-vo`,
//! `track-vs`, `track-mcl`), the per-frame errors against ground truth, frames to
//! convergence, and the kidnapped-robot variant of a drive.
//!
//! *Frames to converge*: the number of frames until the error is ≤ 0.5 m and stays there to
//! the end of the run (`None` when the last frame is still off). After a kidnap, *frames to
//! recover* counts the same from the first frame after the teleport.

use crate::eval::metrics::Stats;
use serde::Serialize;
use std::sync::Arc;
use std::time::Instant;
use vlgloc_core::geometry::Pose2;
use vlgloc_core::likelihood::Objective;
use vlgloc_core::limits::Cancel;
use vlgloc_core::localizer::{
    PreparedMap, TrackFrame, TrackStep, TrackingOptions, TrackingSession,
};
use vlgloc_core::map::MapDir;
use vlgloc_core::mcl::covariance::Covariance;
use vlgloc_core::mcl::particle_filter::{MotionNoise, RecoveryParams};
use vlgloc_core::{Error, Result};
use vlgloc_sim::dataset::format::{Dataset, FrameRecord};

/// The error below which a frame counts as localized.
pub const CONVERGED_M: f64 = 0.5;

/// The frame of a dataset as the tracker takes it.
pub fn track_frame(f: &FrameRecord) -> TrackFrame<'_> {
    TrackFrame {
        id: &f.id,
        t: f.t,
        odometry: f.odometry,
        detections: f.detections.as_ref(),
        scan: f.scan.as_ref(),
    }
}

/// One tracked frame.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrackedFrame {
    pub index: usize,
    pub step: TrackStep,
    pub ground_truth: Option<Pose2>,
    pub e_trans: Option<f64>,
    pub e_rot: Option<f64>,
    /// Up to [`DISPLAY_PARTICLES`] particles after this frame, for recordings.
    #[serde(skip)]
    pub particles: Vec<vlgloc_core::geometry::Pose2f>,
}

/// Particles kept per frame for display.
pub const DISPLAY_PARTICLES: usize = 500;

/// A run of the tracker over a drive.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrackReport {
    pub dataset: String,
    /// Serialised as `mode`, the name users read (`--mode`, the answer's JSON).
    #[serde(rename = "mode")]
    pub objective: Objective,
    /// The motion model's noise the run predicted with.
    pub motion_noise: MotionNoise,
    /// The recovery's settings (when and how global hypotheses are injected).
    pub recovery: RecoveryParams,
    /// The pose and covariance the filter started around (`None`: the global hypotheses).
    pub start: Option<(Pose2, Covariance)>,
    pub frames: Vec<TrackedFrame>,
    /// Frames until the error is ≤ 0.5 m for good (see the module).
    pub frames_to_converge: Option<usize>,
    pub final_e_trans: Option<f64>,
    /// Errors from convergence on.
    pub after_convergence: Option<Stats>,
    pub elapsed_ms: f64,
}

/// Where a run started, for its settings: around a pose (its σ per axis) or global.
pub fn describe_start(start: Option<(Pose2, Covariance)>) -> String {
    match start {
        None => "the global hypotheses, uniform over the free space".into(),
        Some((p, c)) => format!(
            "around ({:.3} m, {:.3} m, {:.3} rad), σ {:.3} m, {:.3} m, {:.3} rad",
            p.x,
            p.y,
            p.theta,
            c.0[0][0].sqrt(),
            c.0[1][1].sqrt(),
            c.0[2][2].sqrt()
        ),
    }
}

/// Frames until `errors[i..]` are all ≤ `threshold` (`None` if the last one is not).
pub fn frames_to_converge(errors: &[f64], threshold: f64) -> Option<usize> {
    let last_bad = errors.iter().rposition(|&e| e.is_nan() || e > threshold);
    match last_bad {
        None if errors.is_empty() => None,
        None => Some(1),
        Some(i) if i + 1 == errors.len() => None,
        Some(i) => Some(i + 2),
    }
}

impl TrackReport {
    pub fn errors(&self) -> Vec<f64> {
        self.frames.iter().filter_map(|f| f.e_trans).collect()
    }

    fn summarise(&mut self) {
        let e = self.errors();
        self.frames_to_converge = frames_to_converge(&e, CONVERGED_M);
        self.final_e_trans = e.last().copied();
        self.after_convergence = self.frames_to_converge.map(|k| Stats::of(&e[k - 1..]));
    }
}

/// Run a session over `frames` in order; `progress(done, total)` after each.
pub fn track_frames(
    name: &str,
    footprints: &vlgloc_core::map::FootprintMap,
    prepared: Arc<PreparedMap>,
    options: TrackingOptions,
    frames: &[FrameRecord],
    on_step: &mut dyn FnMut(&TrackedFrame, &TrackingSession),
) -> Result<TrackReport> {
    let t0 = Instant::now();
    let (objective, motion_noise, recovery, start) = (
        options.objective,
        options.filter.motion,
        options.filter.recovery,
        options.start,
    );
    let mut session = TrackingSession::new(footprints, prepared, options, &Cancel::never())?;
    let mut out = vec![];
    let mut last_t = f64::NEG_INFINITY;
    for (index, f) in frames.iter().enumerate() {
        // A recording whose stamps go back a little (the CARMEN logs do) is replayed with no
        // time passing at that frame: its odometry increment still says how the robot moved.
        let mut frame = track_frame(f);
        let back = frame.t < last_t;
        if back {
            frame.t = last_t;
        }
        let mut step = session
            .step(&frame, &Cancel::never())
            .map_err(|e| Error::invalid(format!("{name}: {e}")))?;
        if back {
            step.warnings.push(format!(
                "frame {}: its time {} s is before the previous frame's ({last_t} s); replayed with no time passing",
                f.id, f.t
            ));
        }
        last_t = frame.t;
        let e_trans = f.ground_truth.map(|g| step.pose.translation_error_m(&g));
        let e_rot = f.ground_truth.map(|g| step.pose.rotation_error_rad(&g));
        let tracked = TrackedFrame {
            index,
            step,
            ground_truth: f.ground_truth,
            e_trans,
            e_rot,
            particles: session
                .particles_sample(DISPLAY_PARTICLES)
                .into_iter()
                .map(|(p, _)| p)
                .collect(),
        };
        on_step(&tracked, &session);
        out.push(tracked);
    }
    let mut report = TrackReport {
        dataset: name.to_string(),
        objective,
        motion_noise,
        recovery,
        start,
        frames: out,
        frames_to_converge: None,
        final_e_trans: None,
        after_convergence: None,
        elapsed_ms: 0.0,
    };
    report.summarise();
    report.elapsed_ms = t0.elapsed().as_secs_f64() * 1e3;
    Ok(report)
}

/// The drive with the robot teleported after frame `at`: frames `0..=at`, then from
/// `at + 1 + skip` on, with the odometry of the later frames shifted so that it reports no
/// motion across the jump (the robot was carried, its wheels did not turn). Errors when
/// the frames lack odometry or the drive is too short.
pub fn kidnapped(frames: &[FrameRecord], at: usize, skip: usize) -> Result<Vec<FrameRecord>> {
    let resume = at + 1 + skip;
    if resume >= frames.len() {
        return Err(Error::invalid(format!(
            "kidnap after frame {at} skipping {skip}: the drive has only {} frames",
            frames.len()
        )));
    }
    let odom = |i: usize| {
        frames[i].odometry.ok_or_else(|| {
            Error::invalid(format!("kidnap: frame {} has no odometry", frames[i].id))
        })
    };
    let before = odom(at)?;
    let after = odom(resume)?;
    // before ∘ after⁻¹: maps the later odometry onto the earlier one at the jump.
    let inv = inverse(&after);
    let shift = before.compose(&inv);
    let mut out: Vec<FrameRecord> = frames[..=at].to_vec();
    let dt = frames[resume].t - frames[at].t - (frames[at].t - frames[at.saturating_sub(1)].t);
    for f in &frames[resume..] {
        let mut g = f.clone();
        g.odometry = g.odometry.map(|o| shift.compose(&o));
        g.t -= dt.max(0.0);
        out.push(g);
    }
    Ok(out)
}

fn inverse(p: &Pose2) -> Pose2 {
    let (s, c) = p.theta.sin_cos();
    Pose2::new(-(c * p.x + s * p.y), s * p.x - c * p.y, -p.theta)
}

/// Where a run's motion noise came from ([`motion_noise_for`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MotionNoiseSource {
    /// Given by the user (`--odom-alpha`, a session's `motion_noise`).
    Given,
    /// The dataset's declared odometry noise ([`Dataset::odometry_noise`]).
    Dataset,
    /// nav2's defaults: the dataset declares none.
    Nav2Defaults,
}

impl std::fmt::Display for MotionNoiseSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            MotionNoiseSource::Given => "given",
            MotionNoiseSource::Dataset => "the dataset's odometry noise",
            MotionNoiseSource::Nav2Defaults => {
                "nav2's defaults; the dataset declares no odometry noise"
            }
        })
    }
}

/// The motion model's noise for a run over `ds`: `given`, else the dataset's declared
/// odometry noise, else nav2's defaults (0.2 each, for odometry nobody measured).
pub fn motion_noise_for(
    given: Option<MotionNoise>,
    ds: &Dataset,
) -> (MotionNoise, MotionNoiseSource) {
    match (given, ds.odometry_noise()) {
        (Some(n), _) => (n, MotionNoiseSource::Given),
        (None, Some(n)) => (n, MotionNoiseSource::Dataset),
        (None, None) => (MotionNoise::default(), MotionNoiseSource::Nav2Defaults),
    }
}

/// A dataset's map loaded and prepared for tracking (the visibility table only when a
/// vision mode needs it).
pub fn prepare_for_tracking(
    ds: &Dataset,
    objective: Objective,
) -> Result<(MapDir, Arc<PreparedMap>)> {
    let (map, options) = tracking_prepare_options(ds, objective)?;
    let prepared = Arc::new(PreparedMap::new(&map, &options)?);
    Ok((map, prepared))
}

/// The map and the preparation options [`prepare_for_tracking`] uses (`vlgloc track` prepares
/// with them through the disk cache).
pub fn tracking_prepare_options(
    ds: &Dataset,
    objective: Objective,
) -> Result<(MapDir, vlgloc_core::localizer::PrepareOptions)> {
    let map = MapDir::load(&ds.require_map()?)?;
    let vision = matches!(objective, Objective::Vision | Objective::Fused);
    if vision && !ds.info.has_detections {
        return Err(Error::invalid(format!(
            "{}: {objective} tracking needs camera detections, and the dataset has none (use --method mcl)",
            ds.dir.display()
        )));
    }
    let options = vlgloc_core::localizer::PrepareOptions {
        build_table: vision && !map.footprints.is_empty(),
        table: vlgloc_core::visibility::table::TableConfig {
            cell_m: crate::eval::table_cell::auto_table_cell_m(ds.info.free_area_m2),
            ..Default::default()
        },
        ..Default::default()
    };
    Ok((map, options))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn convergence_counts_frames_until_the_error_stays_small() {
        assert_eq!(frames_to_converge(&[3.0, 2.0, 0.4, 0.3], 0.5), Some(3));
        assert_eq!(frames_to_converge(&[0.1, 0.9, 0.2, 0.1], 0.5), Some(3));
        assert_eq!(frames_to_converge(&[0.1, 0.2], 0.5), Some(1));
        assert_eq!(frames_to_converge(&[0.1, 0.7], 0.5), None);
        assert_eq!(frames_to_converge(&[0.1, f64::NAN], 0.5), None);
        assert_eq!(frames_to_converge(&[], 0.5), None);
    }

    #[test]
    fn a_kidnap_reports_no_motion_across_the_jump() {
        let f = |i: usize, x: f64| FrameRecord {
            id: format!("{i}"),
            t: i as f64,
            ground_truth: Some(Pose2::new(x, 0.0, 0.0)),
            odometry: Some(Pose2::new(x + 10.0, 5.0, 0.3 * i as f64)),
            scan: None,
            detections: None,
            visible: None,
            images: None,
        };
        let frames: Vec<FrameRecord> = (0..10).map(|i| f(i, i as f64)).collect();
        let k = kidnapped(&frames, 3, 4).unwrap();
        assert_eq!(k.len(), 4 + 2);
        assert_eq!(k[4].id, "8");
        let (a, b) = (k[3].odometry.unwrap(), k[4].odometry.unwrap());
        assert!(a.distance_m(&b) < 1e-9 && (a.theta - b.theta).abs() < 1e-9);
        // The increments after the jump are the original ones.
        let d_orig = inverse(&frames[8].odometry.unwrap()).compose(&frames[9].odometry.unwrap());
        let d_new = inverse(&k[4].odometry.unwrap()).compose(&k[5].odometry.unwrap());
        assert!(d_orig.distance_m(&d_new) < 1e-9);
        assert!(k.windows(2).all(|w| w[1].t > w[0].t));
        assert!(kidnapped(&frames, 8, 4).is_err());
    }
}
