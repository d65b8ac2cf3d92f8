//! The live node's logic, without DDS: messages as they arrive in, tracking steps and what
//! to publish out. [`LiveTracker`] turns a robot's message streams into the frames of a
//! [`TrackingSession`], the same session `vlgloc track` and the server's sessions step:
//!
//! - A scan paces a frame. It waits (up to `odometry_wait_s` of arrival time) for odometry
//!   stamped at or after it, and is paired with the odometry pose at its stamp as `vlgloc
//!   import rosbag` pairs them (interpolated, within `max_skew_s`). The odometry comes from
//!   Odometry messages or from TF ([`OdometrySource`], [`crate::tf`]): the same samples
//!   either way, paired alike. With a detections topic it may wait `detections_wait_s` for
//!   the detections of its stamp; otherwise the newest detections not yet used, stamped up
//!   to `max_skew_s` after the scan, go with it.
//! - Bounded: one scan waits at a time (a newer one replaces it: the older is dropped and
//!   counted), odometry keeps the last [`ODOMETRY_KEPT`] samples, detections the newest.
//! - Stamps: a scan stamped like the last frame is a duplicate, dropped; one stamped before
//!   it is stepped with no time passing, as the replay of a recording does
//!   (`eval::drives::track_frames`), with a warning.
//! - `/initialpose` restarts the filter around its pose, as AMCL does; a reinitialization
//!   restarts it over the whole map.
//! - [`Nav2Seeder`]: when to hand nav2's AMCL a pose.
//!
//! Time: stamps are the messages' (seconds); waits and staleness use `now`, the caller's
//! monotonic clock in seconds, so tests drive them without sleeping.

use crate::convert::{odometry_of, scan_of};
use crate::msg::{LaserScan, Odometry, TfMessage, Time};
use crate::tf::{TfOdometry, TfOdometrySample};
use std::collections::VecDeque;
use std::sync::Arc;
use vlgloc_core::Pose2;
use vlgloc_core::geometry::Pose2f;
use vlgloc_core::limits::Cancel;
use vlgloc_core::localizer::PreparedMap;
use vlgloc_core::localizer::tracker::{TrackFrame, TrackStep, TrackingOptions, TrackingSession};
use vlgloc_core::map::FootprintMap;
use vlgloc_core::mcl::covariance::Covariance;
use vlgloc_core::observation::{Detections, Scan};
use vlgloc_sim::dataset::rosbag::import::{Stamped, pose_at};

/// Odometry samples kept to pair with scans (20 s at 50 Hz).
pub const ODOMETRY_KEPT: usize = 1000;
/// Particles each step carries for display (`/vlgloc/particlecloud` publishes its own count).
pub const DISPLAY_PARTICLES: usize = 500;

/// How the node pairs its streams.
#[derive(Clone, Debug, PartialEq)]
pub struct LiveOptions {
    /// The farthest odometry or detections may be in time from their scan, seconds.
    pub max_skew_s: f64,
    /// How long (arrival time) a scan waits for odometry stamped at or after it.
    pub odometry_wait_s: f64,
    /// How long a scan waits for detections stamped at or after it (0: it does not wait;
    /// for detections slower than the scans).
    pub detections_wait_s: f64,
    /// A topic silent this long (arrival time) is reported stale.
    pub stale_after_s: f64,
    /// The laser's pose on the robot [x, y, yaw] (`None`: at the robot's origin).
    pub laser_mount: Option<[f64; 3]>,
    /// Detections come on a topic (the scans may wait for them).
    pub detections_topic: bool,
    /// Where the odometry comes from.
    pub odometry: OdometrySource,
}

/// Where the odometry comes from.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum OdometrySource {
    /// `nav_msgs/Odometry` messages ([`Input::Odometry`]).
    #[default]
    Topic,
    /// TF ([`Input::Tf`], [`Input::TfStatic`]): the pose of `base_frame` in `odom_frame`, a
    /// moving link on `/tf` and fixed links on `/tf_static` ([`crate::tf`]).
    Tf {
        odom_frame: String,
        base_frame: String,
    },
}

impl Default for LiveOptions {
    fn default() -> Self {
        LiveOptions {
            max_skew_s: 0.1,
            odometry_wait_s: 0.1,
            detections_wait_s: 0.0,
            stale_after_s: 2.0,
            laser_mount: None,
            detections_topic: false,
            odometry: OdometrySource::Topic,
        }
    }
}

/// What the node heard.
#[derive(Clone, Debug)]
pub enum Input {
    Scan(LaserScan),
    /// Boxed: an Odometry message carries two 6×6 covariances.
    Odometry(Box<Odometry>),
    /// A `/tf` message: odometry when it holds the odometry frame's moving link (with
    /// [`OdometrySource::Tf`]; otherwise ignored).
    Tf(TfMessage),
    /// A `/tf_static` message: fixed links between the moving one and the base frame.
    TfStatic(TfMessage),
    /// The labels each camera reported, stamped with the images' time.
    Detections(Time, Detections),
    /// RViz's "2D Pose Estimate": restart around it.
    InitialPose(Pose2, Covariance),
    /// Localize over the whole map again (AMCL's `reinitialize_global_localization`).
    Reinitialize,
}

/// The streams the node follows, for staleness.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stream {
    Scan,
    Odometry,
    Detections,
}

impl Stream {
    pub fn name(self) -> &'static str {
        match self {
            Stream::Scan => "scan",
            Stream::Odometry => "odometry",
            Stream::Detections => "detections",
        }
    }
}

/// Counters for the diagnostics.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LiveCounters {
    pub frames: usize,
    /// Scans replaced by a newer one before they were stepped.
    pub scans_dropped: usize,
    /// Scans stamped like the frame before.
    pub duplicates: usize,
    /// Scans stamped before the frame before (stepped with no time passing).
    pub back_in_time: usize,
    /// Detections replaced by newer ones before a scan took them.
    pub detections_dropped: usize,
    /// Frames without odometry within the skew.
    pub without_odometry: usize,
    /// `/tf` transforms from the odometry frame with no fixed link to the base frame (with
    /// [`OdometrySource::Tf`]).
    pub tf_unresolved: usize,
    pub restarts: usize,
}

/// One stepped frame.
#[derive(Clone, Debug)]
pub struct LiveStep {
    /// The scan's stamp (the pose's header stamp).
    pub stamp: Time,
    pub step: TrackStep,
    /// The odometry pose the frame was paired with.
    pub odometry: Option<Pose2>,
    pub with_detections: bool,
    /// The detections the frame was weighed with.
    pub detections: Option<Detections>,
    /// A sample of the particles after the step, for display.
    pub particles: Vec<Pose2f>,
}

struct PendingScan {
    arrived: f64,
    stamp: Time,
    scan: Scan,
}

/// A robot's streams in, tracking steps out.
pub struct LiveTracker {
    footprints: FootprintMap,
    prepared: Arc<PreparedMap>,
    tracking: TrackingOptions,
    options: LiveOptions,
    session: TrackingSession,
    pending: Option<PendingScan>,
    odometry: VecDeque<Stamped<Pose2>>,
    /// The TF tree's odometry, with [`OdometrySource::Tf`].
    tf: Option<TfOdometry>,
    detections: Option<(Time, Detections)>,
    last_stamp: Option<Time>,
    last_t: f64,
    heard: [Option<f64>; 3],
    counters: LiveCounters,
}

fn ns(t: Time) -> i64 {
    t.sec as i64 * 1_000_000_000 + t.nanosec as i64
}

impl LiveTracker {
    pub fn new(
        footprints: FootprintMap,
        prepared: Arc<PreparedMap>,
        tracking: TrackingOptions,
        options: LiveOptions,
    ) -> vlgloc_core::Result<LiveTracker> {
        let session = TrackingSession::new(
            &footprints,
            prepared.clone(),
            tracking.clone(),
            &Cancel::never(),
        )?;
        let tf = match &options.odometry {
            OdometrySource::Topic => None,
            OdometrySource::Tf {
                odom_frame,
                base_frame,
            } => Some(TfOdometry::new(odom_frame, base_frame)),
        };
        Ok(LiveTracker {
            footprints,
            prepared,
            tracking,
            options,
            session,
            pending: None,
            odometry: VecDeque::new(),
            tf,
            detections: None,
            last_stamp: None,
            last_t: f64::NEG_INFINITY,
            heard: [None; 3],
            counters: LiveCounters::default(),
        })
    }

    /// The map's footprints the session tracks on.
    pub fn footprints(&self) -> &FootprintMap {
        &self.footprints
    }

    /// How the streams are paired (and where the odometry comes from).
    pub fn options(&self) -> &LiveOptions {
        &self.options
    }

    pub fn counters(&self) -> &LiveCounters {
        &self.counters
    }

    pub fn session(&self) -> &TrackingSession {
        &self.session
    }

    /// The streams silent for longer than `stale_after_s` at `now` (never heard counts only
    /// once another stream has been), with how long.
    pub fn stale(&self, now: f64) -> Vec<(Stream, Option<f64>)> {
        let mut out = vec![];
        let streams = [Stream::Scan, Stream::Odometry, Stream::Detections];
        let any_heard = self.heard.iter().any(Option::is_some);
        for (k, s) in streams.into_iter().enumerate() {
            if s == Stream::Detections && !self.options.detections_topic {
                continue;
            }
            match self.heard[k] {
                Some(t) if now - t > self.options.stale_after_s => out.push((s, Some(now - t))),
                None if any_heard => out.push((s, None)),
                _ => {}
            }
        }
        out
    }

    /// Take one message heard at `now`; a restart happens at once.
    pub fn hear(&mut self, input: Input, now: f64) -> vlgloc_core::Result<()> {
        match input {
            Input::Scan(m) => {
                self.heard[0] = Some(now);
                let scan = scan_of(&m, self.options.laser_mount);
                let stamp = m.header.stamp;
                if self.pending.is_some() {
                    self.counters.scans_dropped += 1;
                }
                self.pending = Some(PendingScan {
                    arrived: now,
                    stamp,
                    scan,
                });
            }
            Input::Odometry(m) => self.odometry_sample(m.header.stamp, odometry_of(&m), now),
            Input::Tf(m) => match self.tf.as_ref().map(|tf| tf.sample(&m)) {
                Some(TfOdometrySample::Pose(stamp, pose)) => self.odometry_sample(stamp, pose, now),
                Some(TfOdometrySample::NoPath { .. }) => self.counters.tf_unresolved += 1,
                Some(TfOdometrySample::None) | None => {}
            },
            Input::TfStatic(m) => {
                if let Some(tf) = self.tf.as_mut() {
                    tf.add_static(&m);
                }
            }
            Input::Detections(stamp, d) => {
                self.heard[2] = Some(now);
                if self.detections.is_some() {
                    self.counters.detections_dropped += 1;
                }
                self.detections = Some((stamp, d));
            }
            Input::InitialPose(pose, cov) => self.restart(Some((pose, cov)))?,
            Input::Reinitialize => self.restart(None)?,
        }
        Ok(())
    }

    /// One odometry pose, from an Odometry message or TF.
    fn odometry_sample(&mut self, stamp: Time, pose: Pose2, now: f64) {
        self.heard[1] = Some(now);
        let sample = Stamped {
            ns: ns(stamp),
            value: pose,
        };
        // Keep them sorted: a late sample goes in its place.
        let at = self.odometry.partition_point(|s| s.ns <= sample.ns);
        self.odometry.insert(at, sample);
        while self.odometry.len() > ODOMETRY_KEPT {
            self.odometry.pop_front();
        }
    }

    fn restart(&mut self, start: Option<(Pose2, Covariance)>) -> vlgloc_core::Result<()> {
        let options = TrackingOptions {
            start,
            ..self.tracking.clone()
        };
        self.session = TrackingSession::new(
            &self.footprints,
            self.prepared.clone(),
            options,
            &Cancel::never(),
        )?;
        self.last_stamp = None;
        self.last_t = f64::NEG_INFINITY;
        self.counters.restarts += 1;
        Ok(())
    }

    /// Whether the waiting scan may be stepped at `now`.
    fn ready(&self, p: &PendingScan, now: f64) -> bool {
        let waited = now - p.arrived;
        let t = ns(p.stamp);
        let odometry_in = self.odometry.back().is_some_and(|s| s.ns >= t);
        let detections_in = !self.options.detections_topic
            || self.options.detections_wait_s <= 0.0
            || self.detections.as_ref().is_some_and(|(s, _)| ns(*s) >= t);
        (odometry_in || waited >= self.options.odometry_wait_s)
            && (detections_in || waited >= self.options.detections_wait_s)
    }

    /// Step the waiting scan if it is ready at `now`.
    pub fn poll(&mut self, now: f64) -> vlgloc_core::Result<Option<LiveStep>> {
        match &self.pending {
            Some(p) if self.ready(p, now) => {}
            _ => return Ok(None),
        }
        let p = self.pending.take().expect("checked");
        if self.last_stamp == Some(p.stamp) {
            self.counters.duplicates += 1;
            return Ok(None);
        }
        let skew = (self.options.max_skew_s * 1e9) as i64;
        let t_ns = ns(p.stamp);
        let odometry = pose_at(self.odometry.make_contiguous(), t_ns, skew);
        let detections = match &self.detections {
            Some((s, _)) if ns(*s) <= t_ns.saturating_add(skew) => {
                self.detections.take().map(|(_, d)| d)
            }
            _ => None,
        };
        let mut t = p.stamp.seconds();
        let back = t < self.last_t;
        if back {
            t = self.last_t;
            self.counters.back_in_time += 1;
        }
        let id = format!("{}.{:09}", p.stamp.sec, p.stamp.nanosec);
        let frame = TrackFrame {
            id: &id,
            t,
            odometry,
            detections: detections.as_ref(),
            scan: Some(&p.scan),
        };
        let mut step = self.session.step(&frame, &Cancel::never())?;
        if back {
            step.warnings.push(format!(
                "scan {id}: stamped before the previous frame; stepped with no time passing"
            ));
        }
        if odometry.is_none() {
            self.counters.without_odometry += 1;
        }
        self.counters.frames += 1;
        self.last_stamp = Some(p.stamp);
        self.last_t = t;
        Ok(Some(LiveStep {
            stamp: p.stamp,
            step,
            odometry,
            with_detections: detections.is_some(),
            detections,
            particles: self
                .session
                .particles_sample(DISPLAY_PARTICLES)
                .into_iter()
                .map(|(p, _)| p)
                .collect(),
        }))
    }
}

/// When to hand nav2's AMCL a pose (`--seed-nav2`): once the answer is `converged` (which
/// is never while the filter is split between places), and again only when a converged
/// answer lies away from where the odometry has carried the last pose handed over — a
/// kidnapped robot found again — so nav2 is not reset while both agree.
#[derive(Clone, Debug, Default)]
pub struct Nav2Seeder {
    /// The pose last handed over and the odometry then.
    seeded: Option<(Pose2, Option<Pose2>)>,
}

/// How far a converged answer may lie from the last seed carried by the odometry before it
/// is handed over again.
pub const RESEED_DISTANCE_M: f64 = 1.0;
pub const RESEED_ANGLE_RAD: f64 = 0.5;

impl Nav2Seeder {
    /// Whether this step's answer should go to `/initialpose`.
    pub fn should_seed(&mut self, step: &TrackStep, odometry: Option<Pose2>) -> bool {
        if !step.converged {
            return false;
        }
        let far = match self.seeded {
            None => true,
            Some((pose, then)) => {
                let expected = match (then, odometry) {
                    (Some(a), Some(b)) => pose.compose(&relative(&a, &b)),
                    _ => pose,
                };
                expected.distance_m(&step.pose) > RESEED_DISTANCE_M
                    || expected.rotation_error_rad(&step.pose) > RESEED_ANGLE_RAD
            }
        };
        if far {
            self.seeded = Some((step.pose, odometry));
        }
        far
    }

    /// A pose given from outside (`/initialpose`): nav2 has it already.
    pub fn given(&mut self, pose: Pose2, odometry: Option<Pose2>) {
        self.seeded = Some((pose, odometry));
    }
}

/// `a⁻¹ ∘ b`: `b` in `a`'s frame.
pub fn relative(a: &Pose2, b: &Pose2) -> Pose2 {
    let (s, c) = a.theta.sin_cos();
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    Pose2::new(
        c * dx + s * dy,
        -s * dx + c * dy,
        vlgloc_core::geometry::wrap_angle(b.theta - a.theta),
    )
}
