//! Planar poses and the small amount of angle arithmetic the method needs.

use serde::{Deserialize, Serialize};

/// A pose x = (x, y, θ) in the map frame: metres, x right, y up, θ in radians
/// counter-clockwise from +x.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct Pose2 {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
}

impl Pose2 {
    pub const fn new(x: f64, y: f64, theta: f64) -> Self {
        Pose2 { x, y, theta }
    }

    /// `self ∘ other`: `other` expressed in this pose's frame, returned in the parent frame.
    pub fn compose(&self, other: &Pose2) -> Pose2 {
        let (s, c) = self.theta.sin_cos();
        Pose2 {
            x: self.x + c * other.x - s * other.y,
            y: self.y + s * other.x + c * other.y,
            theta: wrap_angle(self.theta + other.theta),
        }
    }

    /// A point given in this pose's frame, returned in the parent frame.
    pub fn transform_point(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.theta.sin_cos();
        [self.x + c * p[0] - s * p[1], self.y + s * p[0] + c * p[1]]
    }

    pub fn distance_m(&self, other: &Pose2) -> f64 {
        (self.x - other.x).hypot(self.y - other.y)
    }

    /// The paper's e_trans = ‖(x̂, ŷ) − (x, y)‖ of this estimate against `truth`, metres.
    pub fn translation_error_m(&self, truth: &Pose2) -> f64 {
        self.distance_m(truth)
    }

    /// The paper's e_rot = |wrap(θ̂ − θ)| of this estimate against `truth`, radians in [0, π].
    pub fn rotation_error_rad(&self, truth: &Pose2) -> f64 {
        wrap_angle(self.theta - truth.theta).abs()
    }

    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.theta.is_finite()
    }

    pub fn to_isometry(&self) -> nalgebra::Isometry2<f64> {
        nalgebra::Isometry2::new(nalgebra::Vector2::new(self.x, self.y), self.theta)
    }
}

/// The heading of an orientation quaternion `[x, y, z, w]`: the angle of its x axis
/// projected on the ground plane (equal to the yaw of a yaw-only quaternion; well defined
/// under roll and pitch). The one conversion ROS poses and bags go through.
pub fn quaternion_heading([x, y, z, w]: [f64; 4]) -> f64 {
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

/// wrap(φ) = atan2(sin φ, cos φ), the paper's angle wrap into (−π, π].
pub fn wrap_angle(phi: f64) -> f64 {
    phi.sin().atan2(phi.cos())
}

/// φ wrapped into (−π, π] by adding or subtracting one turn: the sum or difference of
/// angles already wrapped, on a million particles, without [`wrap_angle`]'s atan2. Angles
/// more than a turn out are wrapped by [`wrap_angle`].
#[inline]
pub fn wrap_angle_near(phi: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    if phi > PI && phi < 3.0 * PI {
        phi - TAU
    } else if phi <= -PI && phi > -3.0 * PI {
        phi + TAU
    } else if phi.abs() <= PI {
        phi
    } else {
        wrap_angle(phi)
    }
}

/// Circular mean of angles with weights; `None` when the weighted resultant vanishes
/// (angles spread uniformly), where no mean direction exists.
pub fn circular_mean(angles_and_weights: impl IntoIterator<Item = (f64, f64)>) -> Option<f64> {
    let (mut s, mut c, mut w_total) = (0.0, 0.0, 0.0);
    for (a, w) in angles_and_weights {
        s += w * a.sin();
        c += w * a.cos();
        w_total += w;
    }
    if w_total <= 0.0 || (s * s + c * c).sqrt() < 1e-12 * w_total {
        return None;
    }
    Some(s.atan2(c))
}

/// Mean resultant length R̄ ∈ [0, 1] of the angles (1 = all equal, 0 = no preferred direction).
pub fn mean_resultant_length(angles: impl IntoIterator<Item = f64>) -> f64 {
    let (mut s, mut c, mut n) = (0.0, 0.0, 0usize);
    for a in angles {
        s += a.sin();
        c += a.cos();
        n += 1;
    }
    if n == 0 {
        return 0.0;
    }
    (s * s + c * c).sqrt() / n as f64
}

/// Weighted mean pose: positions averaged, θ by circular mean (0 when undefined).
pub fn mean_pose(poses: impl Iterator<Item = (Pose2, f64)> + Clone) -> Pose2 {
    let (mut x, mut y, mut w) = (0.0, 0.0, 0.0);
    for (p, wi) in poses.clone() {
        x += wi * p.x;
        y += wi * p.y;
        w += wi;
    }
    let theta = circular_mean(poses.map(|(p, wi)| (p.theta, wi))).unwrap_or(0.0);
    Pose2::new(x / w, y / w, theta)
}

/// Distance from `p` to the segment from `a` to `b` (to `a` when the segment is a point).
pub fn point_segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let e = [b[0] - a[0], b[1] - a[1]];
    let len2 = e[0] * e[0] + e[1] * e[1];
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * e[0] + (p[1] - a[1]) * e[1]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a[0] + t * e[0] - p[0]).hypot(a[1] + t * e[1] - p[1])
}

/// Axis-aligned bounding box in map metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    pub min: [f64; 2],
    pub max: [f64; 2],
}

impl Aabb {
    pub fn empty() -> Self {
        Aabb {
            min: [f64::INFINITY; 2],
            max: [f64::NEG_INFINITY; 2],
        }
    }

    /// The box of a set of points (empty for none).
    pub fn of_points(points: &[[f64; 2]]) -> Self {
        let mut bb = Aabb::empty();
        for p in points {
            bb.include(*p);
        }
        bb
    }

    pub fn include(&mut self, p: [f64; 2]) {
        for (k, v) in p.into_iter().enumerate() {
            self.min[k] = self.min[k].min(v);
            self.max[k] = self.max[k].max(v);
        }
    }

    pub fn union(&self, other: &Aabb) -> Aabb {
        let mut out = *self;
        out.include(other.min);
        out.include(other.max);
        out
    }

    pub fn is_empty(&self) -> bool {
        !(self.min[0] <= self.max[0] && self.min[1] <= self.max[1])
    }

    pub fn contains(&self, p: [f64; 2]) -> bool {
        p[0] >= self.min[0] && p[0] <= self.max[0] && p[1] >= self.min[1] && p[1] <= self.max[1]
    }

    pub fn width(&self) -> f64 {
        self.max[0] - self.min[0]
    }

    pub fn height(&self) -> f64 {
        self.max[1] - self.min[1]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn wrap_is_atan2_of_sin_cos() {
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-12);
        assert!((wrap_angle(2.0 * PI + 0.25) - 0.25).abs() < 1e-12);
    }

    #[test]
    fn the_near_wrap_agrees_with_the_paper_wrap() {
        for k in -4000..=4000 {
            let phi = k as f64 * 0.0025 * PI; // −10π … 10π
            let (a, b) = (wrap_angle_near(phi), wrap_angle(phi));
            assert!(a > -PI && a <= PI, "{phi} → {a}");
            // Equal up to rounding, except at ±π, which both may name.
            let d = (a - b).abs();
            assert!(
                d < 1e-12 || (d - 2.0 * PI).abs() < 1e-12,
                "{phi}: {a} vs {b}"
            );
        }
        assert_eq!(wrap_angle_near(0.5), 0.5);
        assert_eq!(wrap_angle_near(PI + 0.5), 0.5 - PI);
        assert!(wrap_angle_near(f64::NAN).is_nan());
    }

    #[test]
    fn circular_mean_across_the_cut() {
        let m = circular_mean([(PI - 0.1, 1.0), (-PI + 0.1, 1.0)]).unwrap();
        assert!((wrap_angle(m - PI)).abs() < 1e-9, "{m}");
        assert!(circular_mean([(0.0, 1.0), (PI, 1.0)]).is_none());
    }

    #[test]
    fn distance_to_a_segment_its_ends_and_a_point() {
        let (a, b) = ([0.0, 0.0], [2.0, 0.0]);
        assert_eq!(point_segment_distance([1.0, 0.5], a, b), 0.5);
        assert_eq!(point_segment_distance([3.0, 0.0], a, b), 1.0);
        assert_eq!(point_segment_distance([-3.0, 4.0], a, b), 5.0);
        assert_eq!(point_segment_distance([3.0, 4.0], a, a), 5.0);
    }

    #[test]
    fn compose_then_transform() {
        let a = Pose2::new(1.0, 2.0, PI / 2.0);
        let b = Pose2::new(1.0, 0.0, 0.0);
        let c = a.compose(&b);
        assert!((c.x - 1.0).abs() < 1e-12 && (c.y - 3.0).abs() < 1e-12);
        assert_eq!(a.transform_point([1.0, 0.0]), [c.x, c.y]);
    }
}

/// Compact f32 pose for hot loops (a million hypotheses take 12 MB).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Pose2f {
    pub x: f32,
    pub y: f32,
    pub theta: f32,
}

impl From<Pose2> for Pose2f {
    fn from(p: Pose2) -> Self {
        Pose2f {
            x: p.x as f32,
            y: p.y as f32,
            theta: p.theta as f32,
        }
    }
}

impl From<Pose2f> for Pose2 {
    fn from(p: Pose2f) -> Self {
        Pose2::new(p.x as f64, p.y as f64, p.theta as f64)
    }
}
