//! On-disk answer cache: rerunning a localization or an ablation on the same images costs no
//! API call.
//!
//! A key is the SHA-256 of everything that determines an answer: the backend and endpoint,
//! the model, the prompt (which holds the label list, so excluding a label changes the key),
//! the label list itself, the request settings, and the SHA-256 of the image as sent. An
//! entry is one JSON file `<dir>/<key[0..2]>/<key>.json` holding the raw answer, the token
//! usage and the original latency; it is written atomically, and an unreadable entry is a
//! miss (and is overwritten).

use super::TokenUsage;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// The default cache directory: `$VLGLOC_CACHE_DIR`, else `$XDG_CACHE_HOME/vlgloc/vlm`, else
/// `$HOME/.cache/vlgloc/vlm`; `None` when none of them is set.
pub fn default_dir() -> Option<PathBuf> {
    let var = |k: &str| {
        std::env::var_os(k)
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
    };
    var("VLGLOC_CACHE_DIR")
        .or_else(|| var("XDG_CACHE_HOME").map(|d| d.join("vlgloc").join("vlm")))
        .or_else(|| var("HOME").map(|h| h.join(".cache").join("vlgloc").join("vlm")))
}

/// What identifies one answer.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CacheKey<'a> {
    pub backend: &'a str,
    /// Endpoint (base URL) or tool version.
    pub endpoint: &'a str,
    pub model: &'a str,
    pub prompt: &'a str,
    pub labels: &'a [String],
    /// Hex SHA-256 of the image bytes as sent.
    pub image_sha256: &'a str,
    /// Other request settings (detail, structured output, temperature, …).
    pub settings: serde_json::Value,
}

impl CacheKey<'_> {
    /// Hex SHA-256 of the key's canonical JSON.
    pub fn digest(&self) -> String {
        let json = serde_json::to_vec(&("vlgloc-answer-cache-v1", self)).expect("key serialises");
        Sha256::digest(&json)
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect()
    }
}

/// A cached answer.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CachedAnswer {
    pub raw: String,
    pub usage: Option<TokenUsage>,
    /// Latency of the call that produced it.
    pub latency_ms: f64,
    pub backend: String,
    pub model: String,
    /// Notes of the original call (e.g. that the server ignored the schema).
    #[serde(default)]
    pub notes: Vec<String>,
    /// The OCR's words with their extents in the image (absent in other backends' entries).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub words: Vec<super::ocr_words::LocatedWord>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct AnswerCache {
    pub dir: PathBuf,
}

impl AnswerCache {
    pub fn new(dir: PathBuf) -> AnswerCache {
        AnswerCache { dir }
    }

    fn path(&self, digest: &str) -> PathBuf {
        self.dir.join(&digest[..2]).join(format!("{digest}.json"))
    }

    pub fn get(&self, digest: &str) -> Option<CachedAnswer> {
        let path = self.path(digest);
        let text = std::fs::read_to_string(&path).ok()?;
        match serde_json::from_str(&text) {
            Ok(a) => Some(a),
            Err(e) => {
                tracing::warn!("ignoring unreadable cache entry {}: {e}", path.display());
                None
            }
        }
    }

    /// Store an answer; failures are logged and otherwise ignored (the cache is an optimisation).
    pub fn put(&self, digest: &str, answer: &CachedAnswer) {
        let path = self.path(digest);
        let result = (|| -> vlgloc_core::Result<()> {
            let parent = path.parent().unwrap_or(Path::new("."));
            std::fs::create_dir_all(parent).map_err(|e| vlgloc_core::Error::io(parent, e))?;
            let json = serde_json::to_vec_pretty(answer).expect("answer serialises");
            vlgloc_core::files::write_atomic(&path, &json)
        })();
        if let Err(e) = result {
            tracing::warn!("could not write the answer cache: {e}");
        }
    }
}
