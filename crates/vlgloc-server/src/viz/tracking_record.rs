//! A tracking run on the `frame` timeline (`vlgloc track --rerun`): per frame the particles
//! (`tracking/particles`), the estimate and the ground truth (`tracking/estimate`,
//! `tracking/ground_truth`), their trails so far (`tracking/trail/{estimate,ground_truth}`),
//! the 3-σ covariance ellipse (`tracking/uncertainty`, an `Ellipses2D`), the tracking state
//! (`tracking/state`, a `StateChange`: [`tracking_state`]) and the error and particle count as
//! time series (`tracking/error/translation_m`, `tracking/particles_count`, and the global
//! hypotheses a lost filter injected, `tracking/injected_count`); once, the method, the
//! motion model's noise, the recovery's settings and the vision likelihood
//! (`tracking/settings`). Only
//! conversions of what the filter computed; no tracking math here.

#[cfg(feature = "rerun")]
use super::record::{
    log_ellipse, log_map, open_recording, pose_arrow, recording_name, send_blueprint,
    tracking_blueprint,
};
#[cfg(feature = "rerun")]
use super::to_view;
use super::{RerunTarget, VizError};
#[cfg(feature = "rerun")]
use rerun::RecordingStream;
use vlgloc_core::map::MapDir;
#[cfg(feature = "rerun")]
use vlgloc_core::mcl::covariance::ELLIPSE_SIGMAS;
use vlgloc_eval::eval::drives::{TrackReport, TrackedFrame};

/// Record `report` as the recording `recording_id` on `target`.
#[cfg(feature = "rerun")]
pub fn record_tracking(
    target: &RerunTarget,
    recording_id: &str,
    map: &MapDir,
    report: &TrackReport,
) -> Result<(), VizError> {
    let what = format!("track {} · {}", report.objective, report.dataset);
    let rec = open_recording(target, recording_id, &recording_name(map, &what))?;
    send_blueprint(&rec, &tracking_blueprint())?;
    log_map(&rec, map)?;
    log_settings(&rec, report)?;
    log_start(&rec, report)?;
    let mut trails = Trails::default();
    for f in &report.frames {
        log_frame(&rec, f, &mut trails)?;
    }
    rec.flush_blocking()
        .map_err(|e| VizError::Rerun(e.to_string()))
}

/// A tracking run recorded as it happens (`vlgloc ros2 --rerun`): the map once, then each
/// frame as [`record_tracking`] logs it, streamed (or written) as it comes.
pub struct LiveTrackingRecording {
    #[cfg(feature = "rerun")]
    rec: RecordingStream,
    #[cfg(feature = "rerun")]
    trails: Trails,
}

impl LiveTrackingRecording {
    /// Open the recording `recording_id` on `target`; `what` names it (e.g. `ros2 fused`).
    #[cfg(feature = "rerun")]
    pub fn open(
        target: &RerunTarget,
        recording_id: &str,
        map: &MapDir,
        what: &str,
    ) -> Result<LiveTrackingRecording, VizError> {
        let rec = open_recording(target, recording_id, &recording_name(map, what))?;
        send_blueprint(&rec, &tracking_blueprint())?;
        log_map(&rec, map)?;
        Ok(LiveTrackingRecording {
            rec,
            trails: Trails::default(),
        })
    }

    /// Without the `rerun` feature: a clear error.
    #[cfg(not(feature = "rerun"))]
    pub fn open(
        _target: &RerunTarget,
        _recording_id: &str,
        _map: &MapDir,
        _what: &str,
    ) -> Result<LiveTrackingRecording, VizError> {
        Err(VizError::NotBuilt)
    }

    /// One more frame, at its index on the `frame` timeline.
    pub fn log(&mut self, f: &TrackedFrame) -> Result<(), VizError> {
        #[cfg(feature = "rerun")]
        log_frame(&self.rec, f, &mut self.trails)?;
        #[cfg(not(feature = "rerun"))]
        let _ = f;
        Ok(())
    }

    /// Everything logged so far sent (or written).
    pub fn flush(&self) -> Result<(), VizError> {
        #[cfg(feature = "rerun")]
        self.rec
            .flush_blocking()
            .map_err(|e| VizError::Rerun(e.to_string()))?;
        Ok(())
    }
}

/// `tracking/settings`, once: the method, the start, the motion noise, the recovery and the
/// vision likelihood (the first frame's that has one).
#[cfg(feature = "rerun")]
fn log_settings(rec: &RecordingStream, report: &TrackReport) -> Result<(), VizError> {
    rec.log_static(
        "tracking/settings",
        &rerun::TextDocument::from_markdown(format!(
            "**{}** tracking of `{}`\n\nstart: {}\n\nmotion model: AMCL's differential drive, {}\n\nrecovery: {}{}",
            report.objective,
            report.dataset,
            vlgloc_eval::eval::drives::describe_start(report.start),
            report.motion_noise,
            report.recovery,
            report
                .frames
                .iter()
                .find_map(|f| f.step.vision_likelihood)
                .map_or(String::new(), |v| format!(
                    "\n\nvision likelihood: {}",
                    v.describe()
                ))
        )),
    )?;
    Ok(())
}

/// The pose and ellipse the filter started around (`tracking/start/…`), when it did not
/// start from global hypotheses.
#[cfg(feature = "rerun")]
fn log_start(rec: &RecordingStream, report: &TrackReport) -> Result<(), VizError> {
    let Some((p, c)) = report.start else {
        return Ok(());
    };
    let e = c.ellipse_xy(ELLIPSE_SIGMAS);
    log_ellipse(
        rec,
        "tracking/start/ellipse",
        (p, &e),
        rerun::Ellipses2D::from_centers_and_half_sizes([[0.0, 0.0]], [[1.0, 1.0]])
            .with_colors([rerun::Color::from_rgb(150, 60, 200)])
            .with_line_radii([0.015f32]),
        true,
    )?;
    rec.log_static(
        "tracking/start/pose",
        &pose_arrow(p, "start", [150, 60, 200]),
    )?;
    Ok(())
}

/// The estimate's and the ground truth's paths so far (view coordinates).
#[cfg(feature = "rerun")]
#[derive(Default)]
struct Trails {
    estimate: Vec<[f32; 2]>,
    ground_truth: Vec<[f32; 2]>,
}

/// Frame `f` at its step of the `frame` timeline: particles, estimate, its trail and
/// ellipse, the ground truth and its trail, the error and the particle counts.
#[cfg(feature = "rerun")]
fn log_frame(rec: &RecordingStream, f: &TrackedFrame, trails: &mut Trails) -> Result<(), VizError> {
    rec.set_time_sequence("frame", f.index as i64);
    let s = &f.step;
    rec.log(
        "tracking/particles",
        &rerun::Points2D::new(
            f.particles
                .iter()
                .map(|p| to_view([p.x as f64, p.y as f64])),
        )
        .with_colors([rerun::Color::from_rgb(60, 110, 230)])
        .with_radii([0.03f32]),
    )?;
    rec.log(
        "tracking/estimate",
        &pose_arrow(
            s.pose,
            &format!("estimate ({} particles)", s.particles),
            [230, 40, 40],
        ),
    )?;
    trails.estimate.push(to_view([s.pose.x, s.pose.y]));
    rec.log(
        "tracking/trail/estimate",
        &rerun::LineStrips2D::new([trails.estimate.clone()])
            .with_colors([rerun::Color::from_rgb(230, 40, 40)])
            .with_radii([0.02f32]),
    )?;
    let e = s.covariance.ellipse_xy(ELLIPSE_SIGMAS);
    log_ellipse(
        rec,
        "tracking/uncertainty",
        (s.pose, &e),
        rerun::Ellipses2D::from_centers_and_half_sizes([[0.0, 0.0]], [[1.0, 1.0]])
            .with_colors([if s.converged {
                rerun::Color::from_rgb(230, 40, 40)
            } else {
                rerun::Color::from_rgb(245, 140, 20)
            }])
            .with_line_radii([0.015f32]),
        false,
    )?;
    rec.log(
        "tracking/state",
        &rerun::StateChange::single(tracking_state(s)),
    )?;
    if let Some(gt) = f.ground_truth {
        rec.log(
            "tracking/ground_truth",
            &pose_arrow(gt, "ground truth", [20, 170, 60]),
        )?;
        trails.ground_truth.push(to_view([gt.x, gt.y]));
        rec.log(
            "tracking/trail/ground_truth",
            &rerun::LineStrips2D::new([trails.ground_truth.clone()])
                .with_colors([rerun::Color::from_rgb(20, 170, 60)])
                .with_radii([0.02f32]),
        )?;
    }
    if let Some(e) = f.e_trans {
        rec.log("tracking/error/translation_m", &rerun::Scalars::single(e))?;
    }
    rec.log(
        "tracking/particles_count",
        &rerun::Scalars::single(s.particles as f64),
    )?;
    rec.log(
        "tracking/injected_count",
        &rerun::Scalars::single(s.injected as f64),
    )?;
    Ok(())
}

/// The step's state for the state timeline: `converged` (the answer can be handed on),
/// `ambiguous` (the filter is split between places), `recovering` (it injected global
/// hypotheses this frame), else `lost` (not converged yet, or no more).
pub fn tracking_state(s: &vlgloc_core::localizer::tracker::TrackStep) -> &'static str {
    if s.converged {
        "converged"
    } else if s.split {
        "ambiguous"
    } else if s.injected > 0 {
        "recovering"
    } else {
        "lost"
    }
}

/// Without the `rerun` feature: a clear error.
#[cfg(not(feature = "rerun"))]
pub fn record_tracking(
    _target: &RerunTarget,
    _recording_id: &str,
    _map: &MapDir,
    _report: &TrackReport,
) -> Result<(), VizError> {
    Err(VizError::NotBuilt)
}
