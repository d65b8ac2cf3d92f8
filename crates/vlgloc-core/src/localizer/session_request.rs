//! [`SessionRequest`]: what a client may ask of a tracking session — the body of the
//! server's `POST /api/maps/{name}/sessions` and the flags of `vlgloc track` — and its one
//! conversion into the tracker's [`TrackingOptions`]
//! ([`SessionRequest::tracking_options`]), which fills in the defaults and refuses a bad
//! value naming its field. Both front ends build a request and convert it, so they cannot
//! drift apart; the caps of a server (`--max-session-particles`, `--max-hypotheses`,
//! `--max-names`) stay the server's.
//!
//! Field names are those clients send; unknown ones are refused, named
//! (`deny_unknown_fields`), and `null` means absent.

use super::tracker::{START_SIGMA, TrackingOptions, VisionLikelihood, start_covariance};
use crate::geometry::Pose2;
use crate::likelihood::Objective;
use crate::likelihood::extent::ExtentParams;
use crate::mcl::covariance::Covariance;
use crate::mcl::particle_filter::MotionNoise;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// Particles of a session unless the request says otherwise (`particles`).
pub const DEFAULT_PARTICLES: usize = 100_000;
/// The fewest particles once converged unless the request says otherwise
/// (`min_particles`; at most `particles`).
pub const DEFAULT_MIN_PARTICLES: usize = 2_000;

/// What a client may ask of a tracking session. Every field is optional; the defaults are
/// those of [`SessionRequest::tracking_options`].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SessionRequest {
    /// The likelihood, by the method's name: `"vo"` (vision), `"vs"` (vision + scan) or
    /// `"mcl"` (scan) ([`Objective::method_name`]). Default: `vs` on a map with an
    /// occupancy grid, `vo` without.
    #[serde(with = "method_name", skip_serializing_if = "Option::is_none")]
    pub method: Option<Objective>,
    /// Particles at the start, and the most KLD-sampling may use. Default
    /// [`DEFAULT_PARTICLES`].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub particles: Option<usize>,
    /// The fewest particles once converged. Default [`DEFAULT_MIN_PARTICLES`], or
    /// `particles` when fewer.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_particles: Option<usize>,
    /// The filter's seed. Default 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// α of the vision likelihood σ(α(S − μ_S)). Default: the global step's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub alpha: Option<f64>,
    /// λ of the fused likelihood. Default: tracking's
    /// ([`super::tracker::TRACKING_LAMBDA`]), not the global step's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lambda: Option<f64>,
    /// How many times another mode must outweigh the tracked one to take the estimate.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mode_switch_ratio: Option<f64>,
    /// The odometry motion model's noise (nav2's `alpha1`…`alpha4` accepted). Default:
    /// nav2's 0.2 each.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub motion_noise: Option<MotionNoise>,
    /// The extent likelihood's parameters. Default: the global step's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub extent: Option<ExtentParams>,
    /// Uniform hypotheses a lost filter scores to draw its injected ones from (0: drawn
    /// uniformly, as AMCL). Default: 100,000.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recovery_proposals: Option<usize>,
    /// How the vision term weighs the label sets. Default: `detection` for `vo`, `score`
    /// with the scan.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vision_likelihood: Option<VisionLikelihood>,
    /// The camera model's temperature T. Default
    /// [`super::tracker::DETECTION_TEMPERATURE`].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub detection_temperature: Option<f64>,
    /// Labels removed from the detections. Default: none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exclude_labels: Option<Vec<String>>,
    /// Start around a pose instead of over the whole map. Default: the global hypotheses.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start: Option<SessionStart>,
}

/// A session's start: `{"pose": {x, y, theta}, "covariance": [9 numbers]}`, the covariance
/// optional (nav2's initial one, [`START_SIGMA`], as `vlgloc track --start`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SessionStart {
    /// `{x, y, theta}` or `[x, y, theta]`; a number may also come as `null` or a string
    /// (`"NaN"`), which the conversion then refuses as not finite.
    pub pose: Pose2,
    /// 3×3 over x, y, θ, row-major.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub covariance: Option<Vec<f64>>,
}

/// [`SessionStart`]'s members, read from an object only (a derived struct would also take
/// `[pose, covariance]`).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StartMembers {
    #[serde(deserialize_with = "lenient::pose")]
    pose: Pose2,
    #[serde(default)]
    covariance: Option<Vec<f64>>,
}

impl<'de> Deserialize<'de> for SessionStart {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        use serde::de::{MapAccess, Visitor, value::MapAccessDeserializer};
        struct Members;
        impl<'de> Visitor<'de> for Members {
            type Value = SessionStart;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(
                    "{\"pose\": {\"x\", \"y\", \"theta\"}, \"covariance\": [9 numbers] (optional)}",
                )
            }
            fn visit_map<A: MapAccess<'de>>(
                self,
                map: A,
            ) -> std::result::Result<SessionStart, A::Error> {
                let m = StartMembers::deserialize(MapAccessDeserializer::new(map))?;
                Ok(SessionStart {
                    pose: m.pose,
                    covariance: m.covariance,
                })
            }
        }
        d.deserialize_map(Members)
    }
}

impl SessionStart {
    /// Around `pose`, with `covariance` or nav2's initial one.
    pub fn new(pose: Pose2, covariance: Option<Covariance>) -> SessionStart {
        SessionStart {
            pose,
            covariance: covariance.map(|c| c.0.iter().flatten().copied().collect()),
        }
    }

    /// The pose and covariance the filter starts from; errors name the field.
    pub fn resolve(&self) -> Result<(Pose2, Covariance)> {
        let p = self.pose;
        if !p.is_finite() {
            return Err(Error::invalid(format!(
                "field `start.pose`: ({}, {}, {}) is not finite",
                p.x, p.y, p.theta
            )));
        }
        crate::limits::caps::check_position("start.pose", p.x, p.y).map_err(Error::invalid)?;
        let Some(c) = &self.covariance else {
            return Ok((p, start_covariance(START_SIGMA)));
        };
        let m: &[f64; 9] = c.as_slice().try_into().map_err(|_| {
            Error::invalid(format!(
                "field `start.covariance`: {} numbers; expected 9 (3×3 over x, y, θ, row-major)",
                c.len()
            ))
        })?;
        Ok((
            p,
            Covariance([[m[0], m[1], m[2]], [m[3], m[4], m[5]], [m[6], m[7], m[8]]]),
        ))
    }
}

impl SessionRequest {
    /// The tracker's options: the defaults filled in (the method's from `has_grid`, whether
    /// the map has an occupancy grid), then checked; an error names the field.
    pub fn tracking_options(&self, has_grid: bool) -> Result<TrackingOptions> {
        let objective = self.method.unwrap_or(if has_grid {
            Objective::Fused
        } else {
            Objective::Vision
        });
        let particles = self.particles.unwrap_or(DEFAULT_PARTICLES);
        if particles == 0 {
            return Err(Error::invalid(
                "field `particles`: 0; it must be at least 1",
            ));
        }
        let min_particles = self
            .min_particles
            .unwrap_or(DEFAULT_MIN_PARTICLES.min(particles));
        if min_particles == 0 || min_particles > particles {
            return Err(Error::invalid(format!(
                "field `min_particles`: {min_particles}; it must be 1..=particles ({particles})"
            )));
        }
        if let Some(e) = &self.extent {
            e.validate()
                .map_err(|e| Error::invalid(format!("field `extent`: {e}")))?;
        }
        if let Some(n) = &self.motion_noise {
            n.validate()
                .map_err(|e| Error::invalid(format!("field `motion_noise`: {e}")))?;
        }
        let start = self.start.as_ref().map(SessionStart::resolve).transpose()?;
        let d = TrackingOptions::default();
        let mut options = TrackingOptions {
            objective,
            seed: self.seed.unwrap_or(d.seed),
            alpha: self.alpha.unwrap_or(d.alpha),
            lambda: self.lambda.unwrap_or(d.lambda),
            mode_switch_ratio: self.mode_switch_ratio.unwrap_or(d.mode_switch_ratio),
            extent: self.extent.unwrap_or(d.extent),
            vision_likelihood: self.vision_likelihood,
            detection_temperature: self
                .detection_temperature
                .unwrap_or(d.detection_temperature),
            exclude_labels: self.exclude_labels.clone().unwrap_or_default(),
            start,
            ..d
        };
        let filter = &mut options.filter;
        filter.initial_particles = particles;
        filter.max_particles = particles;
        filter.min_particles = min_particles;
        filter.motion = self.motion_noise.unwrap_or(filter.motion);
        filter.recovery.proposals = self.recovery_proposals.unwrap_or(filter.recovery.proposals);
        options.validate()?;
        Ok(options)
    }
}

/// `method` as the method's name (`vo`, `vs`, `mcl`), not the objective's.
mod method_name {
    use crate::likelihood::Objective;
    use serde::{Deserialize, Deserializer, Serialize, Serializer, de};

    pub fn serialize<S: Serializer>(m: &Option<Objective>, s: S) -> Result<S::Ok, S::Error> {
        m.map(Objective::method_name).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Objective>, D::Error> {
        let Some(name) = Option::<String>::deserialize(d)? else {
            return Ok(None);
        };
        Objective::from_method_name(&name).map(Some).ok_or_else(|| {
            de::Error::custom(format!(
                "{:?}; expected \"vo\" (vision), \"vs\" (vision + scan) or \"mcl\" (scan)",
                name.chars().take(32).collect::<String>()
            ))
        })
    }
}

/// A pose as clients send one: `{"x", "y", "theta"}` or `[x, y, theta]`, each a number,
/// `null` or a string that parses as one (`"NaN"`, `"inf"`); non-finite values are kept for
/// the caller to refuse, saying where.
mod lenient {
    use crate::geometry::Pose2;
    use serde::de::{self, Deserializer, MapAccess, SeqAccess, Unexpected, Visitor};
    use std::fmt;

    const FIELDS: &[&str] = &["x", "y", "theta"];

    pub fn pose<'de, D: Deserializer<'de>>(d: D) -> Result<Pose2, D::Error> {
        d.deserialize_any(PoseVisitor)
    }

    struct PoseVisitor;

    impl<'de> Visitor<'de> for PoseVisitor {
        type Value = Pose2;

        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str("{\"x\", \"y\", \"theta\"} or [x, y, theta]")
        }

        fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Pose2, A::Error> {
            let mut v: [Option<f64>; 3] = [None; 3];
            while let Some(key) = map.next_key::<String>()? {
                let Some(i) = FIELDS.iter().position(|f| *f == key) else {
                    let shown: String = key.chars().take(32).collect();
                    return Err(de::Error::unknown_field(&shown, FIELDS));
                };
                if v[i].is_some() {
                    return Err(de::Error::duplicate_field(FIELDS[i]));
                }
                v[i] = Some(map.next_value::<Number>()?.0);
            }
            let [x, y, theta] = v;
            Ok(Pose2::new(
                x.ok_or_else(|| de::Error::missing_field("x"))?,
                y.ok_or_else(|| de::Error::missing_field("y"))?,
                theta.ok_or_else(|| de::Error::missing_field("theta"))?,
            ))
        }

        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Pose2, A::Error> {
            let mut v = [0.0; 3];
            for (i, slot) in v.iter_mut().enumerate() {
                *slot = seq
                    .next_element::<Number>()?
                    .ok_or_else(|| de::Error::invalid_length(i, &self))?
                    .0;
            }
            if seq.next_element::<de::IgnoredAny>()?.is_some() {
                return Err(de::Error::invalid_length(4, &self));
            }
            Ok(Pose2::new(v[0], v[1], v[2]))
        }
    }

    /// A number, `null` (NaN) or a string that parses as a number.
    struct Number(f64);

    impl<'de> de::Deserialize<'de> for Number {
        fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Number, D::Error> {
            d.deserialize_any(NumberVisitor)
        }
    }

    struct NumberVisitor;

    impl Visitor<'_> for NumberVisitor {
        type Value = Number;

        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str("a number (or null, or a string such as \"NaN\")")
        }

        fn visit_f64<E: de::Error>(self, v: f64) -> Result<Number, E> {
            Ok(Number(v))
        }

        fn visit_i64<E: de::Error>(self, v: i64) -> Result<Number, E> {
            Ok(Number(v as f64))
        }

        fn visit_u64<E: de::Error>(self, v: u64) -> Result<Number, E> {
            Ok(Number(v as f64))
        }

        fn visit_unit<E: de::Error>(self) -> Result<Number, E> {
            Ok(Number(f64::NAN))
        }

        fn visit_none<E: de::Error>(self) -> Result<Number, E> {
            Ok(Number(f64::NAN))
        }

        fn visit_str<E: de::Error>(self, s: &str) -> Result<Number, E> {
            s.trim().parse().map(Number).map_err(|_| {
                let shown: String = s.chars().take(32).collect();
                de::Error::invalid_value(Unexpected::Str(&shown), &self)
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(json: &str) -> std::result::Result<SessionRequest, String> {
        serde_json::from_str(json).map_err(|e| e.to_string())
    }

    #[test]
    fn an_unknown_field_is_refused_naming_it() {
        let e = parse(r#"{"particles": 1000, "particle": 1000}"#).unwrap_err();
        assert!(e.contains("unknown field `particle`"), "{e}");
        // The message lists what a client may send.
        assert!(
            e.contains("`min_particles`") && e.contains("`start`"),
            "{e}"
        );
        let e = parse(r#"{"start": {"pose": [1, 2, 0], "sigma": 1}}"#).unwrap_err();
        assert!(e.contains("unknown field `sigma`"), "{e}");
        let e = parse(r#"{"start": {"pose": {"x": 1, "y": 2, "z": 0}}}"#).unwrap_err();
        assert!(e.contains("unknown field `z`"), "{e}");
        // A start is an object, not a list of its members.
        let e = parse(r#"{"start": [[1, 2, 0]]}"#).unwrap_err();
        assert!(e.contains(r#"expected {"pose""#), "{e}");
    }

    #[test]
    fn the_defaults_are_the_servers() {
        // An empty request is the tracker's defaults, with the session's particle counts.
        let o = parse("{}").unwrap().tracking_options(true).unwrap();
        let mut expected = TrackingOptions::default();
        expected.filter.initial_particles = DEFAULT_PARTICLES;
        expected.filter.max_particles = DEFAULT_PARTICLES;
        expected.filter.min_particles = DEFAULT_MIN_PARTICLES;
        assert_eq!(o, expected);
        assert_eq!(o.objective, Objective::Fused);
        let vision = parse(r#"{"particles": 500, "method": null}"#)
            .unwrap()
            .tracking_options(false)
            .unwrap();
        assert_eq!(vision.objective, Objective::Vision);
        assert_eq!(vision.filter.min_particles, 500, "at most `particles`");
    }

    #[test]
    fn methods_and_starts_are_read_as_clients_send_them() {
        let r =
            parse(r#"{"method": "mcl", "start": {"pose": {"x": 1, "y": "2.5", "theta": null}}}"#)
                .unwrap();
        assert_eq!(r.method, Some(Objective::Scan));
        let e = r.tracking_options(true).unwrap_err().to_string();
        assert!(
            e.contains("field `start.pose`") && e.contains("not finite"),
            "{e}"
        );
        let r = parse(r#"{"start": {"pose": [1, 2, 0.5]}}"#).unwrap();
        let (pose, cov) = r.tracking_options(true).unwrap().start.unwrap();
        assert_eq!(pose, Pose2::new(1.0, 2.0, 0.5));
        assert_eq!(cov, start_covariance(START_SIGMA));
        let e = parse(r#"{"method": "sv"}"#).unwrap_err();
        assert!(e.contains("\"sv\"; expected \"vo\""), "{e}");
        // What a request serialises to reads back the same.
        let r = SessionRequest {
            method: Some(Objective::Vision),
            start: Some(SessionStart::new(
                Pose2::new(1.0, 2.0, 0.5),
                Some(Covariance::diagonal(0.25, 0.5, 0.125)),
            )),
            ..Default::default()
        };
        let text = serde_json::to_string(&r).unwrap();
        assert!(text.contains(r#""method":"vo""#), "{text}");
        assert_eq!(parse(&text).unwrap(), r);
    }

    #[test]
    fn a_start_f32_cannot_hold_to_1_mm_is_refused() {
        for y in ["1e30", "1e7", "-10000.5"] {
            let json = format!(r#"{{"start": {{"pose": {{"x": 1, "y": {y}, "theta": 0}}}}}}"#);
            let e = parse(&json)
                .unwrap()
                .tracking_options(true)
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("field `start.pose.y`") && e.contains("±10000 m"),
                "{y}: {e}"
            );
        }
        let r = parse(r#"{"start": {"pose": [-10000, 10000, 0]}}"#).unwrap();
        assert!(
            r.tracking_options(true).is_ok(),
            "the bound itself is allowed"
        );
    }

    #[test]
    fn bad_values_name_their_field() {
        for (json, field) in [
            (r#"{"particles": 0}"#, "field `particles`"),
            (
                r#"{"particles": 100, "min_particles": 101}"#,
                "field `min_particles`",
            ),
            (r#"{"extent": {"rays_per_label": 0}}"#, "field `extent`"),
            (
                r#"{"motion_noise": {"alpha1": -1}}"#,
                "field `motion_noise`",
            ),
            (
                r#"{"start": {"pose": [0, 0, 0], "covariance": [1, 0, 1]}}"#,
                "field `start.covariance`",
            ),
            (r#"{"alpha": -1}"#, "alpha"),
            (r#"{"detection_temperature": 0}"#, "detection_temperature"),
        ] {
            let e = parse(json)
                .unwrap()
                .tracking_options(true)
                .unwrap_err()
                .to_string();
            assert!(e.contains(field), "{json}: {e}");
        }
    }
}
