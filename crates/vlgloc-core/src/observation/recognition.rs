//! What a recognizer reported for one frame: per camera the visible map labels (L_i), the
//! names that are not map labels, how free-form names were matched to labels, where in the
//! image labels were seen, the raw answer, latency and token usage. The recognizers
//! (`vlgloc-perception`) produce it; the localizer's input is [`Recognition::detections`],
//! and the answer reports the rest beside the prediction.

use super::{Detections, Extent};
use serde::{Deserialize, Serialize};

/// How a name was matched to a label.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MatchKind {
    /// Same after folding case, whitespace and punctuation.
    Folded,
    /// Singular/plural of the last word.
    Plural,
    /// Within a small edit distance.
    NearMiss,
}

/// A name that was matched to a label other than by exact spelling.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct NameMatch {
    pub given: String,
    pub label: String,
    pub how: MatchKind,
    /// Edit distance between the folded forms (0 for folded matches).
    pub distance: usize,
}

/// A map label with where in the image it was seen.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LocatedLabel {
    pub label: String,
    pub extent: Extent,
}

/// Token counts as reported by the endpoint.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct TokenUsage {
    pub prompt_tokens: u64,
    pub completion_tokens: u64,
    pub total_tokens: u64,
}

impl std::ops::Add for TokenUsage {
    type Output = TokenUsage;
    fn add(self, o: TokenUsage) -> TokenUsage {
        TokenUsage {
            prompt_tokens: self.prompt_tokens + o.prompt_tokens,
            completion_tokens: self.completion_tokens + o.completion_tokens,
            total_tokens: self.total_tokens + o.total_tokens,
        }
    }
}

/// What one camera's recognizer reported.
#[derive(Clone, Debug, PartialEq, Serialize, Default)]
pub struct CameraRecognition {
    pub camera: String,
    /// Visible map labels (L_i), distinct, sorted.
    pub labels: Vec<String>,
    /// Names given that are not map labels.
    pub unmatched: Vec<String>,
    /// Excluded map labels that were reported anyway.
    pub excluded: Vec<String>,
    /// Names that were matched to a label other than by exact spelling.
    pub corrections: Vec<NameMatch>,
    /// Where in the image labels of `labels` were seen, when the backend says so, in the
    /// order given (a label seen twice has two).
    pub extents: Vec<LocatedLabel>,
    /// Labels of `extents` that may also be elsewhere in the image (reported also without
    /// an extent, or, for OCR, located by their sign's text, a part of the object).
    pub unlocated: Vec<String>,
    /// The backend's answer as received (model text, OCR text, or the recorded list).
    pub raw: String,
    /// Time to get the answer (a cache hit reports the lookup time).
    pub latency_ms: f64,
    /// Token usage, where the backend reports it (the original call's on a cache hit).
    pub usage: Option<TokenUsage>,
    /// Whether the answer came from the cache.
    pub cached: bool,
    /// Anything worth knowing about how the answer was read (e.g. "the server ignored the
    /// JSON schema; parsed a comma-separated list").
    pub notes: Vec<String>,
}

/// The recognizer's result for all cameras, in rig order.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Recognition {
    /// `openai`, `ocr` or `replay`.
    pub backend: String,
    /// The model (openai), the Tesseract version (ocr), or the replayed file.
    pub model: Option<String>,
    pub cameras: Vec<CameraRecognition>,
    /// Wall time of the whole recognition (cameras run concurrently).
    pub latency_ms: f64,
}

impl Recognition {
    /// The backend and its model, for reports: `openai (gpt-4.1)`, `ocr (tesseract 5.3)`.
    pub fn describe(&self) -> String {
        match &self.model {
            Some(m) => format!("{} ({m})", self.backend),
            None => self.backend.clone(),
        }
    }

    /// Per camera the recognized labels, each with its extents when it has any (one entry
    /// per extent, plus a plain one when it may also be elsewhere): the `cameras` of a
    /// detections file.
    pub fn labels(&self) -> Detections {
        let mut d = Detections::default();
        for (i, c) in self.cameras.iter().enumerate() {
            d.cameras.resize(d.cameras.len().max(i + 1), vec![]);
            for l in &c.labels {
                let mut located = false;
                for e in c.extents.iter().filter(|e| &e.label == l) {
                    d.push(i, l.clone(), Some(e.extent));
                    located = true;
                }
                if !located || c.unlocated.contains(l) {
                    d.push(i, l.clone(), None);
                }
            }
        }
        if d.has_extents() {
            d.extents.resize(d.cameras.len(), vec![]);
        }
        d
    }

    /// The localizer's input: per camera the recognized labels (with their extents, as in
    /// [`Recognition::labels`]), then the excluded and unmatched names (so the localizer
    /// reports them the same way as for a detections file).
    pub fn detections(&self) -> Detections {
        let mut d = self.labels();
        for (i, c) in self.cameras.iter().enumerate() {
            for name in c.excluded.iter().chain(&c.unmatched) {
                d.push(i, name.clone(), None);
            }
        }
        d
    }

    /// Summed token usage, when any camera reported some.
    pub fn total_usage(&self) -> Option<TokenUsage> {
        self.cameras
            .iter()
            .filter_map(|c| c.usage)
            .reduce(|a, b| a + b)
    }

    /// The detections JSON with everything alongside, per camera in rig order:
    /// `{"cameras": [[labels, or {"label", "extent"}]], "unmatched": [[…]], "excluded", "corrections", "raw",
    /// "latency_ms", "usage", "cached", "notes", "camera_names", "backend", "model",
    /// "total_latency_ms", "total_usage"}`. Readable by `--detections` (which uses
    /// `cameras`) and by the replay backend (which also reads `unmatched`).
    pub fn to_json(&self) -> serde_json::Value {
        let per = |f: &dyn Fn(&CameraRecognition) -> serde_json::Value| -> serde_json::Value {
            self.cameras.iter().map(f).collect::<Vec<_>>().into()
        };
        let mut labels = serde_json::to_value(self.labels()).expect("detections serialise");
        serde_json::json!({
            "cameras": labels["cameras"].take(),
            "unmatched": per(&|c| serde_json::json!(c.unmatched)),
            "excluded": per(&|c| serde_json::json!(c.excluded)),
            "corrections": per(&|c| serde_json::json!(c.corrections)),
            "raw": per(&|c| serde_json::json!(c.raw)),
            "latency_ms": per(&|c| serde_json::json!(round3(c.latency_ms))),
            "usage": per(&|c| serde_json::json!(c.usage)),
            "cached": per(&|c| serde_json::json!(c.cached)),
            "notes": per(&|c| serde_json::json!(c.notes)),
            "camera_names": per(&|c| serde_json::json!(c.camera)),
            "backend": self.backend,
            "model": self.model,
            "total_latency_ms": round3(self.latency_ms),
            "total_usage": self.total_usage(),
        })
    }
}

fn round3(v: f64) -> f64 {
    (v * 1e3).round() / 1e3
}
