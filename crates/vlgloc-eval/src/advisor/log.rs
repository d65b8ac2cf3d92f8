//! The localization log: one JSON line per answered localization — per camera what was
//! recognized and what the map predicts at the estimate and, when known, at the ground
//! truth — from which [`super::evidence`] measures a recognizer's confusions.
//!
//! Opt-in (`vlgloc serve --log-localizations`, `vlgloc eval --log FILE`) and bounded: when the
//! file reaches its size cap it becomes `<name>.1.jsonl` (replacing the older one) and a new
//! file starts, so a log never holds more than twice the cap. Reading takes both, older
//! first, and skips lines that do not parse (counted).
//!
//! ```json
//! {"t": 1718000000.5, "source": "server", "map": "demo-store", "frame": "frame-01",
//!  "exclude_labels": [], "error_m": 0.03,
//!  "cameras": [{"recognized": ["snack"], "unmatched": [], "excluded": [],
//!               "predicted_at_estimate": ["gum"], "predicted_at_ground_truth": ["gum"]}]}
//! ```

use serde::{Deserialize, Serialize};
use std::io::{BufRead, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use vlgloc_core::{Error, Result};

/// A map directory's log file (`vlgloc serve --log-localizations`).
pub const LOG_FILE: &str = "localizations.jsonl";
/// Default size cap of one log file.
pub const DEFAULT_MAX_LOG_BYTES: u64 = 16 << 20;
/// Longest line read.
const MAX_LINE_BYTES: usize = 1 << 20;

/// One camera of a logged localization.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CameraLog {
    pub recognized: Vec<String>,
    #[serde(default)]
    pub unmatched: Vec<String>,
    #[serde(default)]
    pub excluded: Vec<String>,
    #[serde(default)]
    pub predicted_at_estimate: Vec<String>,
    #[serde(default)]
    pub predicted_at_ground_truth: Option<Vec<String>>,
}

/// One logged localization.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LogRecord {
    /// Seconds since the Unix epoch.
    pub t: f64,
    /// `server` or `eval`.
    pub source: String,
    pub map: String,
    #[serde(default)]
    pub frame: Option<String>,
    #[serde(default)]
    pub exclude_labels: Vec<String>,
    #[serde(default)]
    pub error_m: Option<f64>,
    pub cameras: Vec<CameraLog>,
}

/// Seconds since the Unix epoch, now.
pub fn now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// An append-only, size-capped log file; appends from several threads are serialised.
pub struct LocalizationLog {
    path: PathBuf,
    max_bytes: u64,
    lock: Mutex<()>,
}

/// The rotated file of `path`: `localizations.jsonl` → `localizations.1.jsonl`.
pub fn rotated(path: &Path) -> PathBuf {
    let stem = path
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let ext = path
        .extension()
        .map_or_else(String::new, |s| format!(".{}", s.to_string_lossy()));
    path.with_file_name(format!("{stem}.1{ext}"))
}

impl LocalizationLog {
    pub fn new(path: impl Into<PathBuf>, max_bytes: u64) -> LocalizationLog {
        LocalizationLog {
            path: path.into(),
            max_bytes: max_bytes.max(1024),
            lock: Mutex::new(()),
        }
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Append one record (one line), rotating first when the file is at its cap.
    pub fn append(&self, record: &LogRecord) -> Result<()> {
        let mut line = serde_json::to_string(record).map_err(|e| Error::invalid(e.to_string()))?;
        line.push('\n');
        let _held = self.lock.lock().unwrap_or_else(|e| e.into_inner());
        let size = std::fs::metadata(&self.path).map_or(0, |m| m.len());
        if size > 0 && size + line.len() as u64 > self.max_bytes {
            std::fs::rename(&self.path, rotated(&self.path))
                .map_err(|e| Error::io(&self.path, e))?;
        }
        let mut f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&self.path)
            .map_err(|e| Error::io(&self.path, e))?;
        f.write_all(line.as_bytes())
            .map_err(|e| Error::io(&self.path, e))
    }
}

/// What [`read_log`] found.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LogContents {
    pub records: Vec<LogRecord>,
    /// Lines that did not parse (or were too long), skipped.
    pub skipped: usize,
    pub files: Vec<PathBuf>,
}

/// The records of a log and of its rotated predecessor, oldest first.
pub fn read_log(path: &Path) -> Result<LogContents> {
    let mut out = LogContents::default();
    let old = rotated(path);
    for p in [old.as_path(), path] {
        if !p.exists() {
            continue;
        }
        let f = std::fs::File::open(p).map_err(|e| Error::io(p, e))?;
        let mut reader = std::io::BufReader::new(f);
        let mut line = Vec::new();
        loop {
            line.clear();
            let n = (&mut reader)
                .take(MAX_LINE_BYTES as u64 + 1)
                .read_until(b'\n', &mut line)
                .map_err(|e| Error::io(p, e))?;
            if n == 0 {
                break;
            }
            if n > MAX_LINE_BYTES {
                out.skipped += 1;
                // Skip the rest of the over-long line.
                let mut rest = Vec::new();
                reader
                    .read_until(b'\n', &mut rest)
                    .map_err(|e| Error::io(p, e))?;
                continue;
            }
            let text = String::from_utf8_lossy(&line);
            if text.trim().is_empty() {
                continue;
            }
            match serde_json::from_str::<LogRecord>(text.trim()) {
                Ok(r) => out.records.push(r),
                Err(_) => out.skipped += 1,
            }
        }
        out.files.push(p.to_path_buf());
    }
    if out.files.is_empty() {
        return Err(Error::invalid(format!(
            "{}: no localization log there (the server writes one with --log-localizations; `vlgloc eval --log FILE` too)",
            path.display()
        )));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(k: usize) -> LogRecord {
        LogRecord {
            t: k as f64,
            source: "eval".into(),
            map: "m".into(),
            frame: Some(format!("{k:06}")),
            exclude_labels: vec![],
            error_m: None,
            cameras: vec![CameraLog {
                recognized: vec!["snack".into()],
                predicted_at_ground_truth: Some(vec!["gum".into()]),
                ..Default::default()
            }],
        }
    }

    #[test]
    fn the_log_is_bounded_and_reads_back_in_order() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(LOG_FILE);
        let log = LocalizationLog::new(&path, 2000);
        for k in 0..100 {
            log.append(&record(k)).unwrap();
        }
        let size = |p: &Path| std::fs::metadata(p).unwrap().len();
        assert!(size(&path) <= 2000 && size(&rotated(&path)) <= 2000);
        std::fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .unwrap()
            .write_all(b"not json\n")
            .unwrap();
        let c = read_log(&path).unwrap();
        assert_eq!(c.skipped, 1);
        assert_eq!(c.records.last().unwrap().t, 99.0);
        assert!(c.records.windows(2).all(|w| w[0].t + 1.0 == w[1].t));
        assert!(
            c.records.len() < 100 && c.records.len() > 5,
            "{} records",
            c.records.len()
        );
        assert!(read_log(&dir.path().join("none.jsonl")).is_err());
    }
}
