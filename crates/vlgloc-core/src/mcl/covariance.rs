//! The uncertainty of a pose estimate: a 3×3 covariance over (x, y, θ) in m², m·rad, rad².
//!
//! Two sources: the hypotheses of the chosen mode weighted by likelihood ([`Covariance::of_weighted`],
//! θ residuals wrapped around the mode's centre) and, after refinement, the inverse of the
//! scan likelihood's Gauss–Newton information ([`Covariance::from_information`]). Both are
//! floored by the sampling resolution of the global step ([`Covariance::sampling_floor`]),
//! below which a sampled answer cannot be sure.

use crate::geometry::{Pose2, wrap_angle};
use serde::{Serialize, Serializer};

/// Standard deviations of the ellipse an answer reports and displays (3: the ellipsoid the
/// calibration checks).
pub const ELLIPSE_SIGMAS: f64 = 3.0;

/// A symmetric positive semi-definite 3×3 covariance over (x, y, θ), rows x, y, θ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Covariance(pub [[f64; 3]; 3]);

impl Serialize for Covariance {
    /// As a row-major 3×3 array of arrays: `[[xx, xy, xθ], [yx, yy, yθ], [θx, θy, θθ]]`.
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.0.serialize(s)
    }
}

/// An ellipse in the x–y plane: semi-axes in metres, the major axis' angle from +x.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Ellipse {
    pub semi_major_m: f64,
    pub semi_minor_m: f64,
    pub angle_rad: f64,
}

impl Covariance {
    pub const ZERO: Covariance = Covariance([[0.0; 3]; 3]);

    pub fn diagonal(xx: f64, yy: f64, tt: f64) -> Covariance {
        Covariance([[xx, 0.0, 0.0], [0.0, yy, 0.0], [0.0, 0.0, tt]])
    }

    /// The weighted covariance of `poses` around `centre` (θ residuals wrapped), weights ≥ 0.
    /// Zero when the weights vanish.
    pub fn of_weighted(poses: impl IntoIterator<Item = (Pose2, f64)>, centre: Pose2) -> Covariance {
        let mut m = [[0.0; 3]; 3];
        let mut w_total = 0.0;
        for (p, w) in poses {
            let r = residual(&p, &centre);
            for (i, row) in m.iter_mut().enumerate() {
                for (j, v) in row.iter_mut().enumerate() {
                    *v += w * r[i] * r[j];
                }
            }
            w_total += w;
        }
        if w_total <= 0.0 {
            return Covariance::ZERO;
        }
        for row in &mut m {
            for v in row {
                *v /= w_total;
            }
        }
        Covariance(m)
    }

    /// The second moment about `about` of a mixture of components (weight ≥ 0, centre,
    /// covariance): Σ w_k (C_k + d_k d_kᵀ) / Σ w_k with d_k = centre_k − `about` (θ wrapped).
    /// The law of total covariance, taken about the answer instead of the mixture's mean:
    /// what the error of answering `about` may be when the truth can lie in any component.
    /// Zero when the weights vanish.
    pub fn of_mixture(
        components: impl IntoIterator<Item = (f64, Pose2, Covariance)>,
        about: Pose2,
    ) -> Covariance {
        let mut m = Covariance::ZERO;
        let mut w_total = 0.0;
        for (w, centre, c) in components {
            let offset = Covariance::of_offset(residual(&centre, &about));
            m = m.plus(&c.plus(&offset).scaled(w));
            w_total += w;
        }
        if w_total <= 0.0 {
            return Covariance::ZERO;
        }
        m.scaled(1.0 / w_total)
    }

    /// The inverse of an information (negative Hessian) matrix, symmetrised; `None` when it
    /// is singular.
    pub fn from_information(h: [[f64; 3]; 3]) -> Option<Covariance> {
        let mut m = invert3(h)?;
        for (i, j) in [(0, 1), (0, 2), (1, 2)] {
            let v = 0.5 * (m[i][j] + m[j][i]);
            m[i][j] = v;
            m[j][i] = v;
        }
        Some(Covariance(m))
    }

    /// The information matrix Σ⁻¹; `None` when singular.
    pub fn information(&self) -> Option<[[f64; 3]; 3]> {
        invert3(self.0)
    }

    /// The covariance of the sampling lattice of `hypotheses` uniform poses over `area_m2`
    /// of free space: the variance of a uniform cell of side δ in x and y and δ/`metres_per_rad`
    /// in θ, where δ²·δ/`metres_per_rad` is the volume each hypothesis stands for.
    pub fn sampling_floor(area_m2: f64, hypotheses: usize, metres_per_rad: f64) -> Covariance {
        if hypotheses == 0 || area_m2.is_nan() || area_m2 <= 0.0 {
            return Covariance::ZERO;
        }
        let volume = area_m2 * std::f64::consts::TAU / hypotheses as f64;
        let delta = (volume * metres_per_rad).cbrt();
        let dt = delta / metres_per_rad;
        Covariance::diagonal(delta * delta / 12.0, delta * delta / 12.0, dt * dt / 12.0)
    }

    /// b·bᵀ of an offset b = (dx, dy, dθ): the spread of an error that may reach b.
    pub fn of_offset(b: [f64; 3]) -> Covariance {
        Covariance(b.map(|bi| b.map(|bj| bi * bj)))
    }

    /// Element-wise sum (independent contributions).
    pub fn plus(&self, other: &Covariance) -> Covariance {
        let mut m = self.0;
        for (i, row) in m.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v += other.0[i][j];
            }
        }
        Covariance(m)
    }

    /// Scaled by `k` (e.g. a calibration factor on the variances).
    pub fn scaled(&self, k: f64) -> Covariance {
        let mut m = self.0;
        m.iter_mut().flatten().for_each(|v| *v *= k);
        Covariance(m)
    }

    /// Squared Mahalanobis distance of `truth` from `estimate`; infinite when the
    /// covariance is singular. θ lives on a circle, so the residual's heading is taken as
    /// the nearest of its turns, δθ + 2πk for k ∈ {−1, 0, 1}, to the ellipsoid: a heading
    /// error of π is as much −π as +π, and an answer whose covariance spans a twin turned
    /// half a turn (whose offset wrapped to −3.10 rad while the truth's wrapped to +3.14)
    /// holds that twin. For a covariance much tighter than a turn only k = 0 matters.
    pub fn mahalanobis2(&self, estimate: &Pose2, truth: &Pose2) -> f64 {
        let r = residual(truth, estimate);
        match self.information() {
            Some(inv) => [-1.0, 0.0, 1.0]
                .map(|k: f64| {
                    let r = [r[0], r[1], r[2] + k * std::f64::consts::TAU];
                    (0..3)
                        .map(|i| (0..3).map(|j| r[i] * inv[i][j] * r[j]).sum::<f64>())
                        .sum::<f64>()
                        .max(0.0)
                })
                .into_iter()
                .fold(f64::INFINITY, f64::min),
            None => f64::INFINITY,
        }
    }

    /// Whether `truth` lies inside the `k`-σ ellipsoid around `estimate`.
    pub fn contains(&self, estimate: &Pose2, truth: &Pose2, k: f64) -> bool {
        self.mahalanobis2(estimate, truth) <= k * k
    }

    /// Standard deviations of x, y and θ.
    pub fn std_devs(&self) -> [f64; 3] {
        [0, 1, 2].map(|i| self.0[i][i].max(0.0).sqrt())
    }

    /// The `k`-σ ellipse of the x–y marginal.
    pub fn ellipse_xy(&self, k: f64) -> Ellipse {
        let (a, b, c) = (self.0[0][0], self.0[0][1], self.0[1][1]);
        let mean = 0.5 * (a + c);
        let d = (0.25 * (a - c) * (a - c) + b * b).sqrt();
        let (l1, l2) = ((mean + d).max(0.0), (mean - d).max(0.0));
        let angle = 0.5 * (2.0 * b).atan2(a - c);
        Ellipse {
            semi_major_m: k * l1.sqrt(),
            semi_minor_m: k * l2.sqrt(),
            angle_rad: angle,
        }
    }

    pub fn is_finite(&self) -> bool {
        self.0.iter().flatten().all(|v| v.is_finite())
    }

    /// The determinant: the squared volume of the 1-σ ellipsoid, up to a constant.
    pub fn determinant(&self) -> f64 {
        nalgebra::Matrix3::from_fn(|i, j| self.0[i][j]).determinant()
    }
}

/// (p − centre) with θ wrapped into (−π, π].
fn residual(p: &Pose2, centre: &Pose2) -> [f64; 3] {
    [
        p.x - centre.x,
        p.y - centre.y,
        wrap_angle(p.theta - centre.theta),
    ]
}

/// The inverse of a 3×3 matrix (nalgebra's); `None` when (numerically) singular relative
/// to its largest entry.
pub fn invert3(m: [[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let a = nalgebra::Matrix3::from_fn(|i, j| m[i][j]);
    let (scale, det) = (a.amax(), a.determinant());
    if !det.is_finite() || scale == 0.0 || det.abs() <= 1e-15 * scale.powi(3) {
        return None;
    }
    let inv = a.try_inverse()?;
    Some(std::array::from_fn(|i| {
        std::array::from_fn(|j| inv[(i, j)])
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_heading_error_of_half_a_turn_is_measured_on_the_circle() {
        // A covariance spanning a twin turned by −3.10 rad (x, y and θ correlated): the
        // truth at that twin, whose heading residual wraps to +3.14 instead, is inside.
        let answer = Pose2::new(0.0, 0.0, 0.0);
        let d = [2.0, 1.0, -3.10];
        let cov =
            Covariance::diagonal(1e-4, 1e-4, 1e-4).plus(&Covariance::of_offset(d).scaled(0.5));
        let twin = Pose2::new(2.0, 1.0, std::f64::consts::PI - 1e-4);
        assert!(wrap_angle(twin.theta - answer.theta) > 3.0);
        assert!(
            cov.mahalanobis2(&answer, &twin) < 9.0,
            "{}",
            cov.mahalanobis2(&answer, &twin)
        );
        assert!(cov.contains(&answer, &Pose2::new(2.0, 1.0, -3.10), 3.0));
        // Nothing changes for a tight covariance: the other turns are far away.
        let tight = Covariance::diagonal(0.01, 0.01, 0.01);
        let near = Pose2::new(0.1, 0.0, 0.1);
        assert!((tight.mahalanobis2(&answer, &near) - 2.0).abs() < 1e-9);
        assert!(!tight.contains(&answer, &Pose2::new(0.0, 0.0, 3.1), 3.0));
        assert!((Covariance::diagonal(2.0, 3.0, 4.0).determinant() - 24.0).abs() < 1e-12);
    }

    #[test]
    fn weighted_covariance_wraps_headings() {
        let c = Pose2::new(0.0, 0.0, std::f64::consts::PI);
        let poses = [
            (Pose2::new(1.0, 0.0, 3.04), 1.0),
            (Pose2::new(-1.0, 0.0, -3.04), 1.0),
        ];
        let cov = Covariance::of_weighted(poses, c);
        assert!((cov.0[0][0] - 1.0).abs() < 1e-12);
        assert!(cov.0[1][1].abs() < 1e-12);
        let dt = std::f64::consts::PI - 3.04;
        assert!((cov.0[2][2] - dt * dt).abs() < 1e-9, "{:?}", cov);
        // x and θ move together: +x with −Δθ... (3.04 − π < 0 at x = +1).
        assert!(cov.0[0][2] < 0.0 && (cov.0[0][2] - cov.0[2][0]).abs() < 1e-15);
    }

    #[test]
    fn inverse_of_information_and_mahalanobis() {
        let h = [[4.0, 1.0, 0.0], [1.0, 3.0, 0.5], [0.0, 0.5, 2.0]];
        let cov = Covariance::from_information(h).unwrap();
        let back = cov.information().unwrap();
        for i in 0..3 {
            for j in 0..3 {
                assert!((back[i][j] - h[i][j]).abs() < 1e-12);
            }
        }
        let est = Pose2::new(0.0, 0.0, 0.0);
        let truth = Pose2::new(0.5, 0.0, 0.0);
        // r = (0.5, 0, 0): r' H r = 4 · 0.25 = 1.
        assert!((cov.mahalanobis2(&est, &truth) - 1.0).abs() < 1e-12);
        assert!(cov.contains(&est, &truth, 1.0));
        assert!(!cov.contains(&est, &Pose2::new(2.0, 0.0, 0.0), 3.0));
        assert!(
            Covariance::from_information([[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
                .is_none()
        );
        assert_eq!(Covariance::ZERO.mahalanobis2(&est, &truth), f64::INFINITY);
    }

    #[test]
    fn a_mixture_about_the_answer_covers_the_other_modes() {
        let answer = Pose2::new(0.0, 0.0, 0.0);
        let own = Covariance::diagonal(0.01, 0.01, 0.001);
        let twin = Pose2::new(4.0, 0.0, std::f64::consts::PI);
        let mix = Covariance::of_mixture([(0.6, answer, own), (0.4, twin, own)], answer);
        // 0.6·0.01 + 0.4·(0.01 + 16) along x; π² · 0.4 + 0.001 in θ.
        assert!((mix.0[0][0] - (0.01 + 0.4 * 16.0)).abs() < 1e-12, "{mix:?}");
        assert!((mix.0[1][1] - 0.01).abs() < 1e-12);
        let pi2 = std::f64::consts::PI.powi(2);
        assert!((mix.0[2][2] - (0.001 + 0.4 * pi2)).abs() < 1e-9);
        // The twin is inside the answer's 3-σ ellipsoid under the mixture, not under its own.
        assert!(mix.contains(&answer, &twin, 3.0));
        assert!(!own.contains(&answer, &twin, 3.0));
        // One component is that component's covariance; no weight, no covariance.
        assert_eq!(Covariance::of_mixture([(2.0, answer, own)], answer), own);
        assert_eq!(
            Covariance::of_mixture([(0.0, twin, own)], answer),
            Covariance::ZERO
        );
    }

    #[test]
    fn ellipse_axes_follow_the_eigenvectors() {
        // Variance 4 along 45°, 1 across it.
        let (l1, l2) = (4.0, 1.0);
        let a = 0.5 * (l1 + l2);
        let b = 0.5 * (l1 - l2);
        let cov = Covariance([[a, b, 0.0], [b, a, 0.0], [0.0, 0.0, 1.0]]);
        let e = cov.ellipse_xy(3.0);
        assert!((e.semi_major_m - 6.0).abs() < 1e-12);
        assert!((e.semi_minor_m - 3.0).abs() < 1e-12);
        assert!((e.angle_rad - std::f64::consts::FRAC_PI_4).abs() < 1e-12);
    }

    #[test]
    fn sampling_floor_shrinks_with_more_hypotheses() {
        let a = Covariance::sampling_floor(100.0, 1_000, 5.0);
        let b = Covariance::sampling_floor(100.0, 1_000_000, 5.0);
        assert!((a.0[0][0] / b.0[0][0] - 100.0).abs() < 1e-6);
        // δ_x = 5 δ_θ.
        assert!((a.0[0][0] / a.0[2][2] - 25.0).abs() < 1e-9);
        assert_eq!(Covariance::sampling_floor(0.0, 10, 5.0), Covariance::ZERO);
    }
}
