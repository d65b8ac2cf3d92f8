//! Which likelihood a localization maximises: the paper's vision-only (VO), scan-only and
//! fused (VS) objectives.

use serde::{Deserialize, Serialize};

/// Which likelihood a localization maximises.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Objective {
    /// p(Z|x) alone (the paper's VLG-Loc VO).
    Vision,
    /// p(Z_s|x) alone (scan-based global localization, the MCL baseline).
    Scan,
    /// log p(Z|x) + (1/λ)·log p(Z_s|x) (the paper's VLG-Loc VS).
    Fused,
}

impl std::fmt::Display for Objective {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl Objective {
    pub const ALL: [Objective; 3] = [Objective::Vision, Objective::Scan, Objective::Fused];

    pub fn as_str(self) -> &'static str {
        match self {
            Objective::Vision => "vision",
            Objective::Scan => "scan",
            Objective::Fused => "fused",
        }
    }

    /// The paper's method that maximises it, by its short name — `vo` (vision), `mcl`
    /// (scan), `vs` (fused) — as `vlgloc track --method`, a tracking session's `method` and
    /// the evaluation's rows name it. The one place the two namings meet.
    pub const fn method_name(self) -> &'static str {
        match self {
            Objective::Vision => "vo",
            Objective::Scan => "mcl",
            Objective::Fused => "vs",
        }
    }

    /// The objective of the method named `vo`, `vs` or `mcl`.
    pub fn from_method_name(name: &str) -> Option<Objective> {
        Objective::ALL.into_iter().find(|o| o.method_name() == name)
    }
}

impl std::str::FromStr for Objective {
    type Err = String;
    fn from_str(s: &str) -> Result<Objective, String> {
        Objective::ALL
            .into_iter()
            .find(|m| m.as_str() == s)
            .ok_or_else(|| format!("unknown mode {s:?} (vision, scan or fused)"))
    }
}
