//! Tracking: a particle filter over the likelihoods of the global step, in the manner of
//! nav2's AMCL — the odometry motion model ([`motion`]), the weighted particle set
//! ([`particles`]), low-variance resampling ([`resample`]), the KLD-sampling count
//! ([`kld`]), recovery from a kidnap by AMCL's α_slow/α_fast injection of global hypotheses, drawn by the
//! frame's likelihood (sensor resetting; [`recovery`]) and the
//! filter that ties them ([`filter`]). The frame-by-frame session over a map, which scores
//! the particles under the vision, scan or fused likelihood, is
//! [`crate::localizer::tracker`].

pub mod filter;
pub mod kld;
pub mod motion;
pub mod particles;
pub mod recovery;
pub mod resample;

pub use filter::{FilterParams, Hold, ParticleFilter, ResampleStats, Scorer, UpdateStats};
pub use kld::KldParams;
pub use motion::{Motion, MotionNoise, OdometryDelta, UnknownMotion};
pub use particles::ParticleSet;
pub use recovery::{Recovery, RecoveryParams};
