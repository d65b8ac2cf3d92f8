//! The cameras' images in, the recognizer's detections out, at most once per `period_s` so a
//! paid VLM is not called at camera rate. The node keeps the newest image of each camera
//! (an older one not yet recognized is dropped and counted). It starts a recognition when
//! the period has passed and every camera has a fresh image, one at a time on a thread of
//! its own, never queued. A recognition that finishes gives detections stamped with the
//! oldest of its images' stamps, for [`crate::live::LiveTracker`].
//!
//! A camera without an image for `stale_after_s` holds recognition back, and says so, while
//! the scans go on. A recognizer that fails is counted and its error kept for the
//! diagnostics, and the next period tries again.

use crate::msg::{CompressedImage, Image, Time};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, TryRecvError, channel};
use vlgloc_core::observation::Detections;
use vlgloc_perception::vlm::{CameraImage, RecognitionRequest, Recognizer, recognize_blocking};
use vlgloc_sim::dataset::rosbag::{import::image_to_jpeg, messages};

/// What the recognition has done, for the diagnostics.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RecognitionStats {
    pub recognitions: usize,
    pub failures: usize,
    /// Images replaced by a newer one before a recognition took them.
    pub images_dropped: usize,
    /// The last recognition's time from start to answer, seconds.
    pub last_latency_s: Option<f64>,
    pub last_error: Option<String>,
    /// Cameras whose image is too old to recognize with (by rig index).
    pub stale_cameras: Vec<usize>,
}

type Outcome = Result<Detections, String>;

struct Running {
    started: f64,
    stamp: Time,
    result: Receiver<Outcome>,
}

/// The cameras of the rig, and their recognizer.
pub struct Cameras {
    recognizer: Arc<dyn Recognizer>,
    /// The request's labels, cameras and exclusions; the images are filled in per run.
    template: RecognitionRequest,
    period_s: f64,
    stale_after_s: f64,
    max_image_bytes: u64,
    latest: Vec<Option<(Time, f64, Vec<u8>)>>,
    running: Option<Running>,
    last_started: f64,
    stats: RecognitionStats,
}

/// A camera image as JPEG (or the PNG / JPEG a CompressedImage carries), the way `vlgloc
/// import rosbag` turns images into a dataset's.
pub fn compressed_bytes(m: &CompressedImage) -> Vec<u8> {
    m.data.clone()
}

/// A raw `sensor_msgs/Image` encoded as JPEG (rgb8, bgr8, mono8, … as the bag import reads
/// them), within `max_bytes`.
pub fn raw_to_jpeg(m: &Image, max_bytes: u64) -> Result<Vec<u8>, String> {
    let bag = messages::Message::Image(messages::Image {
        header: messages::Header::default(),
        height: m.height,
        width: m.width,
        encoding: m.encoding.clone(),
        is_bigendian: m.is_bigendian,
        step: m.step,
        data: m.data.clone(),
    });
    image_to_jpeg(&bag, 85, max_bytes)
}

impl Cameras {
    /// `template`: the request for the map (`RecognitionRequest::for_map` with no images).
    pub fn new(
        recognizer: Arc<dyn Recognizer>,
        template: RecognitionRequest,
        period_s: f64,
        stale_after_s: f64,
        max_image_bytes: u64,
    ) -> Cameras {
        let n = template.cameras.len();
        Cameras {
            recognizer,
            template,
            period_s,
            stale_after_s,
            max_image_bytes,
            latest: vec![None; n],
            running: None,
            last_started: f64::NEG_INFINITY,
            stats: RecognitionStats::default(),
        }
    }

    pub fn stats(&self) -> &RecognitionStats {
        &self.stats
    }

    pub fn camera_count(&self) -> usize {
        self.latest.len()
    }

    pub fn max_image_bytes(&self) -> u64 {
        self.max_image_bytes
    }

    /// Camera `camera`'s newest image, heard at `now`.
    pub fn image(&mut self, camera: usize, stamp: Time, bytes: Vec<u8>, now: f64) {
        if let Some(slot) = self.latest.get_mut(camera) {
            if slot.is_some() {
                self.stats.images_dropped += 1;
            }
            *slot = Some((stamp, now, bytes));
        }
    }

    /// A finished recognition's detections and stamp; starts the next one when due.
    pub fn poll(&mut self, now: f64) -> Option<(Time, Detections)> {
        let done = self.collect(now);
        if self.running.is_none() && now - self.last_started >= self.period_s {
            self.start(now);
        }
        done
    }

    fn collect(&mut self, now: f64) -> Option<(Time, Detections)> {
        let r = self.running.as_ref()?;
        let outcome = match r.result.try_recv() {
            Ok(o) => o,
            Err(TryRecvError::Empty) => return None,
            Err(TryRecvError::Disconnected) => Err("the recognizer's thread ended".into()),
        };
        let r = self.running.take().expect("checked");
        self.stats.last_latency_s = Some(now - r.started);
        match outcome {
            Ok(d) => {
                self.stats.recognitions += 1;
                self.stats.last_error = None;
                Some((r.stamp, d))
            }
            Err(e) => {
                self.stats.failures += 1;
                self.stats.last_error = Some(e);
                None
            }
        }
    }

    fn start(&mut self, now: f64) {
        self.stats.stale_cameras = self
            .latest
            .iter()
            .enumerate()
            .filter(|(_, s)| {
                s.as_ref()
                    .is_none_or(|(_, heard, _)| now - heard > self.stale_after_s)
            })
            .map(|(i, _)| i)
            .collect();
        if !self.stats.stale_cameras.is_empty() {
            return;
        }
        let taken: Vec<(Time, Vec<u8>)> = self
            .latest
            .iter_mut()
            .map(|s| s.take().map(|(t, _, b)| (t, b)).expect("fresh"))
            .collect();
        let stamp = taken
            .iter()
            .map(|(t, _)| *t)
            .min_by_key(|t| (t.sec, t.nanosec))
            .expect("a rig has cameras");
        let mut request = self.template.clone();
        request.images = taken
            .into_iter()
            .zip(&self.template.cameras)
            .map(|((_, b), name)| CameraImage::new(name.clone(), b))
            .collect();
        let (tx, rx) = channel();
        let recognizer = self.recognizer.clone();
        let spawned = std::thread::Builder::new()
            .name("recognize".into())
            .spawn(move || {
                let out = recognize_blocking(recognizer.as_ref(), &request)
                    .map(|r| r.detections())
                    .map_err(|e| e.to_string());
                let _ = tx.send(out);
            });
        if let Err(e) = spawned {
            self.stats.failures += 1;
            self.stats.last_error = Some(format!("cannot start the recognizer's thread: {e}"));
            return;
        }
        self.last_started = now;
        self.running = Some(Running {
            started: now,
            stamp,
            result: rx,
        });
    }
}
