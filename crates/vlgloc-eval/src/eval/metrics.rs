//! The paper's error metrics and their summary statistics.
//!
//! e_trans = ‖(x̂, ŷ) − (x, y)‖ ([`vlgloc_core::geometry::Pose2::translation_error_m`]) and e_rot =
//! |wrap(θ̂ − θ)| with wrap(φ) = atan2(sin φ, cos φ)
//! ([`vlgloc_core::geometry::Pose2::rotation_error_rad`]). Tables report mean ± standard deviation
//! over frames; the standard deviation is the population one (divide by n, as numpy's
//! default).

use serde::Serialize;

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Stats {
    pub n: usize,
    pub mean: f64,
    /// Population standard deviation.
    pub std: f64,
    pub median: f64,
    pub p90: f64,
    pub max: f64,
}

impl Stats {
    pub fn of(values: &[f64]) -> Stats {
        let n = values.len();
        if n == 0 {
            return Stats {
                n,
                mean: f64::NAN,
                std: f64::NAN,
                median: f64::NAN,
                p90: f64::NAN,
                max: f64::NAN,
            };
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
        let mut s = values.to_vec();
        s.sort_by(f64::total_cmp);
        Stats {
            n,
            mean,
            std: var.sqrt(),
            median: quantile(&s, 0.5),
            p90: quantile(&s, 0.9),
            max: s[n - 1],
        }
    }

    /// `mean±std` with two decimals, as in the paper.
    pub fn paper(&self) -> String {
        if self.n == 0 {
            "—".into()
        } else {
            format!("{:.2}±{:.2}", self.mean, self.std)
        }
    }
}

/// Linear-interpolated quantile of sorted values.
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let (i, f) = (pos.floor() as usize, pos - pos.floor());
    if i + 1 < sorted.len() {
        sorted[i] * (1.0 - f) + sorted[i + 1] * f
    } else {
        sorted[i]
    }
}

/// A frame counts as localized when both errors are within these bounds.
pub const SUCCESS_TRANS_M: f64 = 0.5;
pub const SUCCESS_ROT_RAD: f64 = 0.2;

pub fn success(e_trans: f64, e_rot: f64) -> bool {
    e_trans <= SUCCESS_TRANS_M && e_rot <= SUCCESS_ROT_RAD
}
