//! A map's sample frame: one recorded observation with its ground truth, stored as
//! `maps/<name>/frames/<id>/` with `detections.json`, `scan.json`, `pose.json` and one image
//! per camera, `<camera>.jpg`. Every file is optional; the file names live here only.

use crate::error::{Error, Result};
use crate::files::write_atomic;
use crate::geometry::Pose2;
use crate::observation::{Detections, Scan};
use crate::rig::Rig;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The folder of a map directory that holds its sample frames.
pub const FRAMES_DIR: &str = "frames";
pub const DETECTIONS_FILE: &str = "detections.json";
pub const SCAN_FILE: &str = "scan.json";
/// The ground truth `{"x", "y", "theta"}`.
pub const POSE_FILE: &str = "pose.json";

/// The file name of a camera's image in a frame directory.
pub fn camera_image_file(camera: &str) -> String {
    format!("{camera}.jpg")
}

/// One sample frame, loaded and validated.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SampleFrame {
    pub id: String,
    #[serde(skip)]
    pub dir: PathBuf,
    pub detections: Option<Detections>,
    pub scan: Option<Scan>,
    /// The ground truth (`pose.json`).
    #[serde(rename = "pose")]
    pub ground_truth: Option<Pose2>,
}

impl SampleFrame {
    /// Load a frame directory; missing files are `None`, unreadable ones an error naming them.
    pub fn load(dir: &Path) -> Result<SampleFrame> {
        if !dir.is_dir() {
            return Err(Error::invalid(format!(
                "{}: not a frame directory",
                dir.display()
            )));
        }
        let existing = |f: &str| Some(dir.join(f)).filter(|p| p.exists());
        let detections = existing(DETECTIONS_FILE)
            .map(|p| Detections::load(&p))
            .transpose()?;
        let scan = existing(SCAN_FILE).map(|p| Scan::load(&p)).transpose()?;
        let ground_truth = existing(POSE_FILE).map(|p| load_pose(&p)).transpose()?;
        Ok(SampleFrame {
            id: dir
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            dir: dir.to_path_buf(),
            detections,
            scan,
            ground_truth,
        })
    }

    /// The frame ids of a map directory, sorted (none when it has no `frames/`).
    pub fn ids(map_dir: &Path) -> Vec<String> {
        let mut ids: Vec<String> = std::fs::read_dir(map_dir.join(FRAMES_DIR))
            .map(|d| {
                d.filter_map(|e| e.ok())
                    .filter(|e| e.path().is_dir())
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .collect()
            })
            .unwrap_or_default();
        ids.sort();
        ids
    }

    /// The directory of frame `id` of a map directory (`id` must already be a checked name).
    pub fn dir_of(map_dir: &Path, id: &str) -> PathBuf {
        map_dir.join(FRAMES_DIR).join(id)
    }

    /// The path of a camera's image in this frame.
    pub fn image_path(&self, camera: &str) -> PathBuf {
        self.dir.join(camera_image_file(camera))
    }

    /// Each camera's image bytes in rig order, where the frame has one.
    pub fn camera_images(&self, rig: &Rig) -> Vec<Option<Vec<u8>>> {
        rig.cameras
            .iter()
            .map(|c| std::fs::read(self.image_path(&c.name)).ok())
            .collect()
    }

    /// The names of the frame's files other than its JSON files (its images), sorted.
    pub fn other_files(&self) -> Vec<String> {
        let mut files: Vec<String> = std::fs::read_dir(&self.dir)
            .map(|d| {
                d.filter_map(|e| e.ok())
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .filter(|f| !f.ends_with(".json"))
                    .collect()
            })
            .unwrap_or_default();
        files.sort();
        files
    }

    /// Write the frame's JSON files (pretty, atomically) into `self.dir`; `None` fields are
    /// left alone. Images are written by the caller with [`SampleFrame::image_path`].
    pub fn write(&self) -> Result<()> {
        std::fs::create_dir_all(&self.dir).map_err(|e| Error::io(&self.dir, e))?;
        if let Some(d) = &self.detections {
            write_atomic(&self.dir.join(DETECTIONS_FILE), pretty_json(d).as_bytes())?;
        }
        if let Some(s) = &self.scan {
            let mut text = s.to_json_pretty();
            text.push('\n');
            write_atomic(&self.dir.join(SCAN_FILE), text.as_bytes())?;
        }
        if let Some(p) = &self.ground_truth {
            write_atomic(&self.dir.join(POSE_FILE), pretty_json(p).as_bytes())?;
        }
        Ok(())
    }
}

/// A pose file `{"x", "y", "theta"}`.
pub fn load_pose(path: &Path) -> Result<Pose2> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let pose: Pose2 = serde_json::from_str(&text)
        .map_err(|e| Error::format(path.display().to_string(), e.to_string()))?;
    if !pose.is_finite() {
        return Err(Error::format(
            path.display().to_string(),
            "x, y and theta must be finite",
        ));
    }
    crate::limits::caps::check_coordinate("x", pose.x)
        .and_then(|()| crate::limits::caps::check_coordinate("y", pose.y))
        .map_err(|e| Error::format(path.display().to_string(), e))?;
    Ok(pose)
}

fn pretty_json<T: Serialize>(value: &T) -> String {
    let mut text = serde_json::to_string_pretty(value).expect("plain data serialises");
    text.push('\n');
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pose_file_out_of_range_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("pose.json");
        std::fs::write(&path, r#"{"x": 1e7, "y": 0, "theta": 0}"#).unwrap();
        let e = load_pose(&path).unwrap_err().to_string();
        assert!(
            e.contains("pose.json") && e.contains("field `x`") && e.contains("±10000 m"),
            "{e}"
        );
    }

    #[test]
    fn a_frame_round_trips_and_names_a_bad_file() {
        let dir = tempfile::tempdir().unwrap();
        let f = SampleFrame {
            id: "f".into(),
            dir: dir.path().join("f"),
            detections: Some(Detections {
                extents: vec![],
                cameras: vec![vec!["snack".into()], vec![], vec![]],
            }),
            scan: None,
            ground_truth: Some(Pose2::new(1.0, 2.0, 0.5)),
        };
        f.write().unwrap();
        assert_eq!(SampleFrame::load(&f.dir).unwrap(), f);
        assert_eq!(SampleFrame::ids(dir.path().parent().unwrap()).len(), 0);
        std::fs::write(f.dir.join(POSE_FILE), "{\"x\": 1}").unwrap();
        let e = SampleFrame::load(&f.dir).unwrap_err().to_string();
        assert!(e.contains(POSE_FILE), "{e}");
    }
}
