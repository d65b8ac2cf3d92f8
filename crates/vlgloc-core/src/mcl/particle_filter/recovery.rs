//! Recovery from a kidnap: AMCL's short- and long-term averages of the measurement
//! likelihood (*Probabilistic Robotics*, Table 8.3, "Augmented MCL").
//!
//! Each update feeds the mean likelihood of the particles that follow the evidence,
//! w_avg = Σ w_i·p(z|x_i) / Σ w_i under the predicted weights over all but those injected by
//! the last resampling: w_slow += α_slow·(w_avg − w_slow), w_fast += α_fast·(w_avg − w_fast).
//! When the short-term average falls below the long-term one, the next resampling replaces
//! a share max(0, 1 − w_fast/w_slow) of the particles by uniform global hypotheses, at most
//! `max_share` (½), so that the rest keeps following the evidence.
//!
//! Departures from nav2's AMCL, so that recovery works within tens of frames:
//! - No restart of the averages after an injection (Thrun et al.'s Augmented MCL has none;
//!   AMCL's restart sets w_slow = w_fast to the lost filter's level, and injection stops
//!   after one resampling, whether or not it found the robot).
//! - The averages start at 0 and are bias-corrected (divided by 1 − (1 − α)^t after t
//!   updates, as Kingma & Ba correct Adam's moments): until about 1/α_slow updates have
//!   passed, w_slow is the plain mean of the likelihoods since the start. AMCL starts both at
//!   the first value, which after a global start is the likelihood of a uniform cloud; w_slow
//!   then needs about 1/α_slow = 1,000 updates to learn what a converged filter sees, and a
//!   kidnap in the first few hundred frames is never noticed.
//! - AMCL divides w_avg once more by the particle count, which makes it depend on the
//!   KLD-adapted count; this one does not.
//! - w_avg leaves out the particles injected by the last resampling (Thrun et al. and AMCL
//!   average over all): they explain the frame badly by construction, so with them a
//!   share s injected lowers w_avg by about (1 − s) and w_fast stays below w_slow for
//!   tens of frames after the robot is found, injecting and scoring proposals all along.
//! - The injected hypotheses are drawn by the frame's likelihood from `proposals` uniform
//!   ones (sensor resetting, Lenser & Veloso 2000), not uniformly: AMCL's uniform draw of a
//!   few thousand seldom lands within the likelihood's basin around the true pose (about
//!   one particle in 10⁴ of a store's free space lies within 0.5 m and 0.2 rad of it), and
//!   with a motion model as tight as the odometry a near miss never moves closer. The
//!   injected particles then stand for p(x | z_t) alone, the rest for the filter's
//!   posterior; the next frames weigh both. `proposals: 0` is AMCL's.

use serde::{Deserialize, Serialize};

/// α_slow and α_fast (the classic AMCL values; 0 and 0 turn recovery off).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RecoveryParams {
    pub alpha_slow: f64,
    pub alpha_fast: f64,
    /// The largest share of a resampling drawn from the global hypotheses.
    pub max_share: f64,
    /// Uniform global hypotheses scored by the frame's likelihood when the filter injects;
    /// the injected particles are drawn from them by that likelihood (sensor resetting,
    /// Lenser & Veloso 2000). 0: drawn uniformly, as AMCL.
    pub proposals: usize,
}

impl Default for RecoveryParams {
    fn default() -> Self {
        RecoveryParams {
            alpha_slow: 0.001,
            alpha_fast: 0.1,
            max_share: 0.5,
            proposals: 100_000,
        }
    }
}

impl std::fmt::Display for RecoveryParams {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "α_slow = {}, α_fast = {}, at most {:.0}% injected, ",
            self.alpha_slow,
            self.alpha_fast,
            self.max_share * 100.0
        )?;
        match self.proposals {
            0 => write!(f, "drawn uniformly (AMCL)"),
            m => write!(
                f,
                "drawn by the frame's likelihood from {m} uniform global hypotheses (sensor resetting)"
            ),
        }
    }
}

/// The two running averages.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Recovery {
    /// The bias-corrected averages (0 before the first update).
    pub w_slow: f64,
    pub w_fast: f64,
    /// The raw exponential averages, started at 0, and the updates since the last restart.
    ema_slow: f64,
    ema_fast: f64,
    updates: u32,
}

impl Recovery {
    /// Feed one update's mean likelihood (ignored unless finite and ≥ 0).
    pub fn observe(&mut self, params: &RecoveryParams, w_avg: f64) {
        if !w_avg.is_finite() || w_avg < 0.0 {
            return;
        }
        self.updates = self.updates.saturating_add(1);
        self.ema_slow += params.alpha_slow * (w_avg - self.ema_slow);
        self.ema_fast += params.alpha_fast * (w_avg - self.ema_fast);
        let debias = |ema: f64, alpha: f64| {
            let c = 1.0 - (1.0 - alpha).powi(self.updates as i32);
            if c > 0.0 { ema / c } else { 0.0 }
        };
        self.w_slow = debias(self.ema_slow, params.alpha_slow);
        self.w_fast = debias(self.ema_fast, params.alpha_fast);
    }

    /// The share of the next resampling to draw from the global hypotheses.
    pub fn injection_share(&self, params: &RecoveryParams) -> f64 {
        if params.alpha_slow <= 0.0 || params.alpha_fast <= 0.0 || self.w_slow <= 0.0 {
            return 0.0;
        }
        (1.0 - self.w_fast / self.w_slow).clamp(0.0, params.max_share.clamp(0.0, 1.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_collapse_of_the_likelihood_asks_for_injection() {
        let p = RecoveryParams::default();
        let mut r = Recovery::default();
        // A global start (low likelihood), then a converged filter.
        r.observe(&p, 0.01);
        for _ in 0..9 {
            r.observe(&p, 0.9);
        }
        assert!((r.w_slow - (0.01 + 9.0 * 0.9) / 10.0).abs() < 0.01, "{r:?}");
        assert_eq!(r.injection_share(&p), 0.0, "{r:?}");
        r.observe(&p, 0.1);
        // w_fast falls below the mean so far at once: inject, more with every bad frame,
        // at most half.
        let first = r.injection_share(&p);
        assert!(first > 0.0, "{r:?}");
        for _ in 0..4 {
            r.observe(&p, 0.1);
        }
        let later = r.injection_share(&p);
        assert!(later > first && later <= 0.5, "{first} {later} {r:?}");
        let off = RecoveryParams {
            alpha_slow: 0.0,
            alpha_fast: 0.0,
            ..p
        };
        let mut r = Recovery::default();
        r.observe(&off, 1.0);
        r.observe(&off, 0.0);
        assert_eq!(r.injection_share(&off), 0.0);
    }
}
