//! The odometry motion model: AMCL's differential-drive model (nav2
//! `DifferentialMotionModel`, Thrun et al., *Probabilistic Robotics*, Table 5.6).
//!
//! The increment between two odometry poses is split into a rotation δ_rot1 towards the
//! direction of travel, a translation δ_trans and a final rotation δ_rot2. Each particle
//! moves by a noisy copy of them:
//!
//! ```text
//! δ̂_rot1  = δ_rot1  − N(0, α1·δ_rot1² + α2·δ_trans²)
//! δ̂_trans = δ_trans − N(0, α3·δ_trans² + α4·(δ_rot1² + δ_rot2²))
//! δ̂_rot2  = δ_rot2  − N(0, α1·δ_rot2² + α2·δ_trans²)
//! ```
//!
//! α1 is the rotation noise from rotation, α2 the rotation noise from translation, α3 the
//! translation noise from translation and α4 the translation noise from rotation, each 0.2 by
//! default (nav2's `alpha1`…`alpha4`). As in nav2, the rotations that enter the noise are
//! taken modulo π (min(|δ|, |π − δ|)), so driving backwards is not mistaken for a half turn.
//! Below 1 cm of translation δ_rot1 is 0 (the heading of a tiny step is noise).
//!
//! A frame without odometry is predicted with [`Motion::Unknown`]: no displacement, and
//! Gaussian noise of σ = speed × Δt in position and turn rate × Δt in heading (with floors),
//! which covers any motion the robot can make in that time.

use crate::geometry::{Pose2, Pose2f, wrap_angle, wrap_angle_near};
use crate::{Error, Result};
use rand::{Rng, RngExt};
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// AMCL's four noise parameters (nav2 names in brackets, accepted as aliases in JSON).
/// They are variances per squared increment: σ_trans² = α3·δ_trans² + α4·(δ_rot1² + δ_rot2²).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MotionNoise {
    /// Rotation noise from rotation (`alpha1`).
    #[serde(alias = "alpha1")]
    pub rot_from_rot: f64,
    /// Rotation noise from translation (`alpha2`).
    #[serde(alias = "alpha2")]
    pub rot_from_trans: f64,
    /// Translation noise from translation (`alpha3`).
    #[serde(alias = "alpha3")]
    pub trans_from_trans: f64,
    /// Translation noise from rotation (`alpha4`).
    #[serde(alias = "alpha4")]
    pub trans_from_rot: f64,
}

impl Default for MotionNoise {
    fn default() -> Self {
        MotionNoise {
            rot_from_rot: 0.2,
            rot_from_trans: 0.2,
            trans_from_trans: 0.2,
            trans_from_rot: 0.2,
        }
    }
}

impl MotionNoise {
    /// From nav2's `alpha1`…`alpha4`, in that order.
    pub fn from_alphas([a1, a2, a3, a4]: [f64; 4]) -> MotionNoise {
        MotionNoise {
            rot_from_rot: a1,
            rot_from_trans: a2,
            trans_from_trans: a3,
            trans_from_rot: a4,
        }
    }

    /// nav2's `alpha1`…`alpha4`.
    pub fn alphas(&self) -> [f64; 4] {
        [
            self.rot_from_rot,
            self.rot_from_trans,
            self.trans_from_trans,
            self.trans_from_rot,
        ]
    }

    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("rot_from_rot", self.rot_from_rot),
            ("rot_from_trans", self.rot_from_trans),
            ("trans_from_trans", self.trans_from_trans),
            ("trans_from_rot", self.trans_from_rot),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::invalid(format!(
                    "motion noise `{name}` must be a finite number ≥ 0, got {v}"
                )));
            }
        }
        Ok(())
    }
}

/// `A1,A2,A3,A4`: nav2's `alpha1`…`alpha4` (the command line's `--odom-alpha`).
impl std::str::FromStr for MotionNoise {
    type Err = Error;

    fn from_str(s: &str) -> Result<MotionNoise> {
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        let alphas: [f64; 4] = parts
            .iter()
            .map(|p| p.parse::<f64>())
            .collect::<std::result::Result<Vec<f64>, _>>()
            .ok()
            .and_then(|v| v.try_into().ok())
            .ok_or_else(|| {
                Error::invalid(format!(
                    "motion noise {s:?}: expected four numbers A1,A2,A3,A4 (nav2's alpha1…alpha4)"
                ))
            })?;
        let noise = MotionNoise::from_alphas(alphas);
        noise.validate()?;
        Ok(noise)
    }
}

impl std::fmt::Display for MotionNoise {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let [a1, a2, a3, a4] = self.alphas();
        write!(f, "α1–α4 = {a1}, {a2}, {a3}, {a4}")
    }
}

/// How fast the robot may move when its odometry is missing: the spread of the prediction.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct UnknownMotion {
    pub speed_mps: f64,
    pub turn_rate_rps: f64,
    /// Floors of σ (position, heading), whatever Δt.
    pub min_sigma_m: f64,
    pub min_sigma_rad: f64,
}

impl Default for UnknownMotion {
    fn default() -> Self {
        UnknownMotion {
            speed_mps: 1.0,
            turn_rate_rps: 1.0,
            min_sigma_m: 0.2,
            min_sigma_rad: 0.2,
        }
    }
}

/// The odometry increment between two frames, decomposed as the model needs it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct OdometryDelta {
    pub rot1: f64,
    pub trans: f64,
    pub rot2: f64,
}

impl OdometryDelta {
    /// From the odometry poses of the previous and the current frame (any odometry frame:
    /// only the increment counts). Non-finite poses are an error naming `what`.
    pub fn between(previous: &Pose2, current: &Pose2, what: &str) -> Result<OdometryDelta> {
        for (name, p) in [("previous", previous), ("current", current)] {
            if !p.is_finite() {
                return Err(Error::invalid(format!(
                    "{what}: the {name} odometry is not finite ({}, {}, {})",
                    p.x, p.y, p.theta
                )));
            }
        }
        let (dx, dy) = (current.x - previous.x, current.y - previous.y);
        let trans = dx.hypot(dy);
        let rot1 = if trans < 0.01 {
            0.0
        } else {
            wrap_angle(dy.atan2(dx) - previous.theta)
        };
        let rot2 = wrap_angle(current.theta - previous.theta - rot1);
        let d = OdometryDelta { rot1, trans, rot2 };
        if !(d.rot1.is_finite() && d.trans.is_finite() && d.rot2.is_finite()) {
            return Err(Error::invalid(format!(
                "{what}: the odometry increment is not finite"
            )));
        }
        Ok(d)
    }

    /// A delta given directly (robot frame); every component must be finite.
    pub fn new(rot1: f64, trans: f64, rot2: f64, what: &str) -> Result<OdometryDelta> {
        if !(rot1.is_finite() && trans.is_finite() && rot2.is_finite()) {
            return Err(Error::invalid(format!(
                "{what}: odometry delta ({rot1}, {trans}, {rot2}) is not finite"
            )));
        }
        Ok(OdometryDelta { rot1, trans, rot2 })
    }

    /// The increment as a pose in the previous robot frame.
    pub fn as_pose(&self) -> Pose2 {
        Pose2::new(
            self.trans * self.rot1.cos(),
            self.trans * self.rot1.sin(),
            wrap_angle(self.rot1 + self.rot2),
        )
    }
}

/// What the prediction of one frame knows about the motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Motion {
    /// The first frame, or no time passed: particles stay.
    None,
    Odometry(OdometryDelta),
    /// No odometry for `dt_s` seconds.
    Unknown {
        dt_s: f64,
    },
}

/// Rotation as it enters the noise: modulo π, so reversing is not a half turn.
fn noise_angle(a: f64) -> f64 {
    wrap_angle(a)
        .abs()
        .min(wrap_angle(a - std::f64::consts::PI).abs())
}

/// A standard normal variate (rand_distr's ziggurat).
#[inline]
pub fn standard_normal(rng: &mut impl Rng) -> f64 {
    rng.sample(StandardNormal)
}

/// One frame's motion ready to apply to many particles: the noise spreads depend on the
/// motion only, so they are computed once ([`MotionSampler::new`]) and each particle costs
/// three normal draws and one rotation ([`MotionSampler::sample`]).
#[derive(Clone, Copy, Debug)]
pub enum MotionSampler {
    Stay,
    Odometry {
        delta: OdometryDelta,
        /// σ of δ_rot1, δ_trans and δ_rot2.
        sigma: [f64; 3],
    },
    Unknown {
        sigma_m: f64,
        sigma_rad: f64,
    },
}

impl MotionSampler {
    pub fn new(motion: &Motion, noise: &MotionNoise, unknown: &UnknownMotion) -> MotionSampler {
        match *motion {
            Motion::None => MotionSampler::Stay,
            Motion::Odometry(d) => {
                let (r1, r2) = (noise_angle(d.rot1), noise_angle(d.rot2));
                let t2 = d.trans * d.trans;
                let s_rot1 = (noise.rot_from_rot * r1 * r1 + noise.rot_from_trans * t2).sqrt();
                let s_trans = (noise.trans_from_trans * t2
                    + noise.trans_from_rot * (r1 * r1 + r2 * r2))
                    .sqrt();
                let s_rot2 = (noise.rot_from_rot * r2 * r2 + noise.rot_from_trans * t2).sqrt();
                MotionSampler::Odometry {
                    delta: d,
                    sigma: [s_rot1, s_trans, s_rot2],
                }
            }
            Motion::Unknown { dt_s } => MotionSampler::Unknown {
                sigma_m: (unknown.speed_mps * dt_s).max(unknown.min_sigma_m),
                sigma_rad: (unknown.turn_rate_rps * dt_s).max(unknown.min_sigma_rad),
            },
        }
    }

    /// Move one particle by a noisy copy of the motion.
    #[inline]
    pub fn sample(&self, pose: Pose2f, rng: &mut impl Rng) -> Pose2f {
        let p = Pose2::from(pose);
        let moved = match *self {
            MotionSampler::Stay => return pose,
            MotionSampler::Odometry { delta: d, sigma } => {
                let rot1 = d.rot1 - sigma[0] * standard_normal(rng);
                let trans = d.trans - sigma[1] * standard_normal(rng);
                let rot2 = d.rot2 - sigma[2] * standard_normal(rng);
                let heading = p.theta + rot1;
                let (sin, cos) = heading.sin_cos();
                Pose2::new(
                    p.x + trans * cos,
                    p.y + trans * sin,
                    wrap_angle_near(heading + rot2),
                )
            }
            MotionSampler::Unknown { sigma_m, sigma_rad } => Pose2::new(
                p.x + sigma_m * standard_normal(rng),
                p.y + sigma_m * standard_normal(rng),
                wrap_angle_near(p.theta + sigma_rad * standard_normal(rng)),
            ),
        };
        moved.into()
    }
}

/// Move one particle by a noisy copy of `motion` (one particle's [`MotionSampler`]).
pub fn sample_motion(
    pose: Pose2f,
    motion: &Motion,
    noise: &MotionNoise,
    unknown: &UnknownMotion,
    rng: &mut impl Rng,
) -> Pose2f {
    MotionSampler::new(motion, noise, unknown).sample(pose, rng)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn delta_recovers_the_increment_in_the_robot_frame() {
        let a = Pose2::new(1.0, 2.0, 0.5);
        let step = Pose2::new(0.8, 0.3, -0.4);
        let b = a.compose(&step);
        let d = OdometryDelta::between(&a, &b, "t").unwrap();
        let back = d.as_pose();
        assert!((back.x - step.x).abs() < 1e-12, "{back:?}");
        assert!((back.y - step.y).abs() < 1e-12, "{back:?}");
        assert!(wrap_angle(back.theta - step.theta).abs() < 1e-12);
    }

    #[test]
    fn noiseless_motion_applies_the_increment_exactly() {
        let a = Pose2::new(1.0, 2.0, 0.5);
        let step = Pose2::new(0.8, 0.3, -0.4);
        let d = OdometryDelta::between(&a, &a.compose(&step), "t").unwrap();
        let zero = MotionNoise {
            rot_from_rot: 0.0,
            rot_from_trans: 0.0,
            trans_from_trans: 0.0,
            trans_from_rot: 0.0,
        };
        let start = Pose2::new(-3.0, 4.0, 2.0);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let moved: Pose2 = sample_motion(
            start.into(),
            &Motion::Odometry(d),
            &zero,
            &UnknownMotion::default(),
            &mut rng,
        )
        .into();
        let want = start.compose(&step);
        assert!(moved.distance_m(&want) < 1e-5, "{moved:?} vs {want:?}");
    }

    #[test]
    fn motion_noise_parses_four_alphas_and_names_what_is_wrong() {
        let n: MotionNoise = "0.01, 0.002,0.03,0".parse().unwrap();
        assert_eq!(n.alphas(), [0.01, 0.002, 0.03, 0.0]);
        for bad in ["0.1,0.1,0.1", "0.1,0.1,0.1,0.1,0.1", "a,0.1,0.1,0.1", ""] {
            let e = bad.parse::<MotionNoise>().unwrap_err().to_string();
            assert!(e.contains("four numbers"), "{bad:?}: {e}");
        }
        let e = "0.1,-0.1,0.1,0.1"
            .parse::<MotionNoise>()
            .unwrap_err()
            .to_string();
        assert!(e.contains("rot_from_trans"), "{e}");
        let n: MotionNoise =
            serde_json::from_str(r#"{"alpha1": 0.1, "alpha2": 0.2, "alpha3": 0.3, "alpha4": 0.4}"#)
                .unwrap();
        assert_eq!(n.alphas(), [0.1, 0.2, 0.3, 0.4]);
    }

    #[test]
    fn the_spread_grows_with_the_noise_parameters() {
        let d = OdometryDelta::new(0.0, 1.0, 0.0, "t").unwrap();
        let spread = |alpha: f64| {
            let noise = MotionNoise {
                trans_from_trans: alpha,
                rot_from_trans: 0.0,
                ..MotionNoise::default()
            };
            let mut rng = ChaCha8Rng::seed_from_u64(3);
            let xs: Vec<f64> = (0..20_000)
                .map(|_| {
                    sample_motion(
                        Pose2f::default(),
                        &Motion::Odometry(d),
                        &noise,
                        &UnknownMotion::default(),
                        &mut rng,
                    )
                    .x as f64
                })
                .collect();
            let mean = xs.iter().sum::<f64>() / xs.len() as f64;
            let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64;
            (mean, var)
        };
        // σ_trans² = α3·1² for a straight metre: 0.2 → 0.2, 0.05 → 0.05 (within sampling
        // error). Rotation from translation is off here: with nav2's 0.2 the heading of a
        // metre's step has σ = 0.45 rad, and x = trans·cos(rot1) shrinks by e^(−0.1).
        let (m1, v1) = spread(0.2);
        let (_, v2) = spread(0.05);
        assert!((m1 - 1.0).abs() < 0.05, "{m1}");
        assert!((v1 - 0.2).abs() < 0.02, "{v1}");
        assert!((v2 - 0.05).abs() < 0.01, "{v2}");
    }

    #[test]
    fn non_finite_odometry_is_an_error_naming_the_frame() {
        let a = Pose2::new(0.0, 0.0, 0.0);
        let e = OdometryDelta::between(&a, &Pose2::new(f64::NAN, 0.0, 0.0), "frame 000007")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("frame 000007") && e.contains("not finite"),
            "{e}"
        );
        assert!(OdometryDelta::new(0.0, f64::INFINITY, 0.0, "x").is_err());
    }
}
