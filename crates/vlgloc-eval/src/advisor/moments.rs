//! [`Moments`]: the sums a set of poses is summarised by, so sets merge by addition: its
//! size, mean position, circular-mean heading and positional spread — what the paper's
//! vision-only estimator (the average of the tied hypotheses) needs.

use vlgloc_core::geometry::{Pose2f, wrap_angle};

/// Sums over a set of poses.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Moments {
    pub n: f64,
    sx: f64,
    sy: f64,
    /// Σ (x² + y²).
    sr2: f64,
    sc: f64,
    ss: f64,
}

impl Moments {
    pub fn of(p: Pose2f) -> Moments {
        let (x, y, t) = (p.x as f64, p.y as f64, p.theta as f64);
        Moments {
            n: 1.0,
            sx: x,
            sy: y,
            sr2: x * x + y * y,
            sc: t.cos(),
            ss: t.sin(),
        }
    }

    pub fn add(&mut self, o: &Moments) {
        self.n += o.n;
        self.sx += o.sx;
        self.sy += o.sy;
        self.sr2 += o.sr2;
        self.sc += o.sc;
        self.ss += o.ss;
    }

    pub fn is_empty(&self) -> bool {
        self.n == 0.0
    }

    /// Mean position (NaN for an empty set).
    pub fn mean(&self) -> [f64; 2] {
        [self.sx / self.n, self.sy / self.n]
    }

    /// Circular mean heading, 0 when undefined (as [`vlgloc_core::geometry::mean_pose`]).
    pub fn heading(&self) -> f64 {
        if self.sc.abs() < 1e-12 * self.n && self.ss.abs() < 1e-12 * self.n {
            0.0
        } else {
            self.ss.atan2(self.sc)
        }
    }

    /// RMS distance of the positions from their mean, metres.
    pub fn spread_m(&self) -> f64 {
        let [mx, my] = self.mean();
        (self.sr2 / self.n - mx * mx - my * my).max(0.0).sqrt()
    }

    /// Translation and rotation error of the mean pose as an estimate of `truth`.
    pub fn error_of_mean(&self, truth: Pose2f) -> (f64, f64) {
        let [mx, my] = self.mean();
        let (dx, dy) = (mx - truth.x as f64, my - truth.y as f64);
        (
            (dx * dx + dy * dy).sqrt(),
            wrap_angle(self.heading() - truth.theta as f64).abs(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f32, y: f32, theta: f32) -> Pose2f {
        Pose2f { x, y, theta }
    }

    #[test]
    fn merged_sums_give_the_mean_pose_and_spread() {
        let mut m = Moments::of(p(0.0, 0.0, 3.1));
        m.add(&Moments::of(p(2.0, 0.0, -3.1)));
        assert_eq!(m.mean(), [1.0, 0.0]);
        assert!((m.spread_m() - 1.0).abs() < 1e-12);
        assert!(wrap_angle(m.heading() - std::f64::consts::PI).abs() < 1e-3);
        let (e, r) = m.error_of_mean(p(1.0, 3.0, 3.0));
        assert!((e - 3.0).abs() < 1e-9 && r < 0.2, "{e} {r}");
        assert_eq!(Moments::default().heading(), 0.0);
    }
}
