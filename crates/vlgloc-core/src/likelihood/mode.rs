//! Which likelihood a localization maximises: the paper's vision-only (VO), scan-only and
//! fused (VS) objectives.

use serde::{Deserialize, Serialize};

/// Which likelihood a localization maximises.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// p(Z|x) alone (the paper's VLG-Loc VO).
    Vision,
    /// p(Z_s|x) alone (scan-based global localization, the MCL baseline).
    Scan,
    /// log p(Z|x) + (1/λ)·log p(Z_s|x) (the paper's VLG-Loc VS).
    Fused,
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl Mode {
    pub const ALL: [Mode; 3] = [Mode::Vision, Mode::Scan, Mode::Fused];

    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Vision => "vision",
            Mode::Scan => "scan",
            Mode::Fused => "fused",
        }
    }
}

impl std::str::FromStr for Mode {
    type Err = String;
    fn from_str(s: &str) -> Result<Mode, String> {
        Mode::ALL
            .into_iter()
            .find(|m| m.as_str() == s)
            .ok_or_else(|| format!("unknown mode {s:?} (vision, scan or fused)"))
    }
}
