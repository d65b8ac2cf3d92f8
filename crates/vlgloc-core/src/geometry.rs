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

/// Boxes bucketed on a uniform grid, for "which boxes may contain this point" in a few
/// steps instead of a test of every box. A box is listed in every bucket it overlaps, grown
/// by a micrometre (and a billionth of its coordinates) so that point tests which round
/// at a box's edge still find it; callers test the candidates exactly.
#[derive(Clone, Debug, Default)]
pub struct BoxBuckets {
    origin: [f64; 2],
    inv_side: f64,
    cols: usize,
    rows: usize,
    /// Per bucket: where its boxes start in `items` (one more at the end).
    starts: Vec<u32>,
    /// Box indices, ascending within each bucket.
    items: Vec<u32>,
}

impl BoxBuckets {
    /// The buckets of `boxes` (empty or non-finite boxes are never candidates): about four
    /// buckets per box over the boxes' union.
    pub fn new(boxes: &[Aabb]) -> BoxBuckets {
        let finite = |b: &&Aabb| b.min.iter().chain(&b.max).all(|v| v.is_finite()) && !b.is_empty();
        let grown: Vec<Option<Aabb>> = boxes
            .iter()
            .map(|b| Some(b).filter(finite).map(grown_by_rounding_slack))
            .collect();
        let union = grown
            .iter()
            .flatten()
            .fold(Aabb::empty(), |u, b| u.union(b));
        if union.is_empty() {
            return BoxBuckets::default();
        }
        let n = grown.iter().flatten().count() as f64;
        let side = ((union.width() * union.height()) / (4.0 * n)).sqrt();
        let side = side
            .max(union.width().max(union.height()) / 4096.0)
            .max(1e-9);
        let cells = |len: f64| ((len / side).floor() as usize + 1).min(4096);
        let (cols, rows) = (cells(union.width()), cells(union.height()));
        let mut b = BoxBuckets {
            origin: union.min,
            inv_side: 1.0 / side,
            cols,
            rows,
            starts: vec![0; cols * rows + 1],
            items: vec![],
        };
        let spans: Vec<Option<[usize; 4]>> = grown.iter().map(|g| g.map(|g| b.span(&g))).collect();
        for [c0, c1, r0, r1] in spans.iter().flatten() {
            for r in *r0..=*r1 {
                for c in *c0..=*c1 {
                    b.starts[r * cols + c + 1] += 1;
                }
            }
        }
        for i in 0..cols * rows {
            b.starts[i + 1] += b.starts[i];
        }
        let mut fill = b.starts.clone();
        b.items = vec![0; b.starts[cols * rows] as usize];
        for (k, span) in spans.iter().enumerate() {
            let Some([c0, c1, r0, r1]) = *span else {
                continue;
            };
            for r in r0..=r1 {
                for c in c0..=c1 {
                    let at = &mut fill[r * cols + c];
                    b.items[*at as usize] = k as u32;
                    *at += 1;
                }
            }
        }
        b
    }

    /// Bucket columns and rows a box covers, clamped to the grid.
    fn span(&self, g: &Aabb) -> [usize; 4] {
        let at =
            |v: f64, o: f64, n: usize| (((v - o) * self.inv_side).max(0.0) as usize).min(n - 1);
        [
            at(g.min[0], self.origin[0], self.cols),
            at(g.max[0], self.origin[0], self.cols),
            at(g.min[1], self.origin[1], self.rows),
            at(g.max[1], self.origin[1], self.rows),
        ]
    }

    /// The boxes that may contain `p`, ascending; empty off the grid (or for NaN).
    pub fn candidates(&self, p: [f64; 2]) -> &[u32] {
        let (x, y) = (
            (p[0] - self.origin[0]) * self.inv_side,
            (p[1] - self.origin[1]) * self.inv_side,
        );
        if !(x >= 0.0 && y >= 0.0 && x < self.cols as f64 && y < self.rows as f64) {
            return &[];
        }
        let i = y as usize * self.cols + x as usize;
        &self.items[self.starts[i] as usize..self.starts[i + 1] as usize]
    }

    pub fn memory_bytes(&self) -> usize {
        (self.starts.len() + self.items.len()) * 4
    }
}

/// `b` grown by a micrometre plus a billionth of its largest coordinate: more than any
/// rounding of a point test at its edge.
fn grown_by_rounding_slack(b: &Aabb) -> Aabb {
    let scale = b
        .min
        .iter()
        .chain(&b.max)
        .fold(0.0f64, |m, v| m.max(v.abs()));
    let slack = 1e-6 + scale * 1e-9;
    Aabb {
        min: [b.min[0] - slack, b.min[1] - slack],
        max: [b.max[0] + slack, b.max[1] + slack],
    }
}
