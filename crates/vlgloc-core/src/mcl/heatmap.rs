//! The likelihood maximised over θ on an x–y grid, for display and PNG export.

use crate::geometry::{Aabb, Pose2f};
use crate::{Error, Result};
use serde::Serialize;
use std::path::Path;

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Heatmap {
    /// Map-frame position of the lower-left corner of cell (0, 0).
    pub origin: [f64; 2],
    pub cell_m: f64,
    pub cols: usize,
    pub rows: usize,
    /// max_θ log-likelihood per cell, row 0 at the bottom; −∞ where no hypothesis fell.
    #[serde(skip)]
    pub values: Vec<f64>,
}

impl Heatmap {
    pub fn max_over_theta(
        hypotheses: &[Pose2f],
        log_likelihood: &[f64],
        bounds: Aabb,
        cell_m: f64,
    ) -> Heatmap {
        let cols = ((bounds.width() / cell_m).ceil() as usize).max(1);
        let rows = ((bounds.height() / cell_m).ceil() as usize).max(1);
        let mut values = vec![f64::NEG_INFINITY; cols * rows];
        for (h, &v) in hypotheses.iter().zip(log_likelihood) {
            let c = ((h.x as f64 - bounds.min[0]) / cell_m).floor();
            let r = ((h.y as f64 - bounds.min[1]) / cell_m).floor();
            if c < 0.0 || r < 0.0 || c as usize >= cols || r as usize >= rows {
                continue;
            }
            let cell = &mut values[r as usize * cols + c as usize];
            if v > *cell {
                *cell = v;
            }
        }
        Heatmap {
            origin: bounds.min,
            cell_m,
            cols,
            rows,
            values,
        }
    }

    pub fn extent(&self) -> Aabb {
        Aabb {
            min: self.origin,
            max: [
                self.origin[0] + self.cols as f64 * self.cell_m,
                self.origin[1] + self.rows as f64 * self.cell_m,
            ],
        }
    }

    pub fn max_value(&self) -> f64 {
        self.values
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Relative likelihood exp(v − max) ∈ [0, 1] per cell, `None` where empty.
    pub fn relative(&self) -> Vec<Option<f64>> {
        let max = self.max_value();
        self.values
            .iter()
            .map(|&v| v.is_finite().then(|| (v - max).exp()))
            .collect()
    }

    /// RGBA pixels, top row first (image convention), relative likelihood through a
    /// perceptual colour ramp; cells without hypotheses transparent.
    pub fn to_rgba(&self) -> image::RgbaImage {
        let rel = self.relative();
        image::RgbaImage::from_fn(self.cols as u32, self.rows as u32, |x, y| {
            let row = self.rows - 1 - y as usize;
            match rel[row * self.cols + x as usize] {
                Some(t) => {
                    let [r, g, b] = colour_ramp(t);
                    image::Rgba([r, g, b, 255])
                }
                None => image::Rgba([0, 0, 0, 0]),
            }
        })
    }

    pub fn to_png_bytes(&self) -> Vec<u8> {
        let mut out = std::io::Cursor::new(Vec::new());
        self.to_rgba()
            .write_to(&mut out, image::ImageFormat::Png)
            .expect("PNG encodes to memory");
        out.into_inner()
    }

    pub fn write_png(&self, path: &Path) -> Result<()> {
        crate::files::write_atomic(path, &self.to_png_bytes())
    }
}

/// Dark blue → teal → yellow, piecewise linear through five stops close to viridis.
pub fn colour_ramp(t: f64) -> [u8; 3] {
    const STOPS: [[f64; 3]; 5] = [
        [68.0, 1.0, 84.0],
        [59.0, 82.0, 139.0],
        [33.0, 145.0, 140.0],
        [94.0, 201.0, 98.0],
        [253.0, 231.0, 37.0],
    ];
    let t = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let i = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - i as f64;
    let mix = |k: usize| (STOPS[i][k] + f * (STOPS[i + 1][k] - STOPS[i][k])).round() as u8;
    [mix(0), mix(1), mix(2)]
}

impl Heatmap {
    /// Error for an unusable heatmap cell size.
    pub fn check_cell(cell_m: f64) -> Result<()> {
        if cell_m.is_finite() && cell_m > 0.0 {
            Ok(())
        } else {
            Err(Error::invalid(format!(
                "heatmap cell size must be positive, got {cell_m}"
            )))
        }
    }

    /// Columns and rows of a heatmap of `cell_m` over `bounds`, refused (before anything
    /// is allocated) when they exceed `max_cells`.
    pub fn dimensions(bounds: Aabb, cell_m: f64, max_cells: usize) -> Result<(usize, usize)> {
        Heatmap::check_cell(cell_m)?;
        let (cols, rows) = Heatmap::cells_f64(bounds, cell_m);
        if cols * rows <= max_cells as f64 {
            return Ok((cols as usize, rows as usize));
        }
        Err(Error::invalid(format!(
            "heatmap_cell_m {cell_m} gives {cols:.0} × {rows:.0} cells over the {:.1} × {:.1} m map; at most {max_cells} are allowed (--max-heatmap-cells): use at least {:.4} m",
            bounds.width(),
            bounds.height(),
            Heatmap::smallest_cell(bounds, max_cells)
        )))
    }

    /// The smallest cell size whose heatmap over `bounds` has at most `max_cells` cells.
    pub fn smallest_cell(bounds: Aabb, max_cells: usize) -> f64 {
        let max = max_cells.max(1) as f64;
        let (w, h) = (bounds.width().max(0.0), bounds.height().max(0.0));
        let mut cell = ((w * h) / max).sqrt().max(w.max(h) / max).max(1e-9);
        // Rounding up to whole cells adds a row and a column: grow until it fits.
        for _ in 0..200 {
            let (c, r) = Heatmap::cells_f64(bounds, cell);
            if c * r <= max {
                break;
            }
            cell *= 1.02;
        }
        cell
    }

    fn cells_f64(bounds: Aabb, cell_m: f64) -> (f64, f64) {
        let cols = (bounds.width() / cell_m).ceil().max(1.0);
        let rows = (bounds.height() / cell_m).ceil().max(1.0);
        // NaN (from non-finite bounds) counts as too many.
        (
            if cols.is_nan() { f64::INFINITY } else { cols },
            if rows.is_nan() { f64::INFINITY } else { rows },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heatmap_sizes_are_bounded_before_allocating() {
        let bounds = Aabb {
            min: [0.0, 0.0],
            max: [10.0, 7.0],
        };
        assert_eq!(
            Heatmap::dimensions(bounds, 0.1, 4_000_000).unwrap(),
            (100, 70)
        );
        for cell in [1e-9, 1e-6, 1e-3] {
            let e = Heatmap::dimensions(bounds, cell, 4_000_000)
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("at most 4000000") && e.contains("--max-heatmap-cells"),
                "{e}"
            );
        }
        let c = Heatmap::smallest_cell(bounds, 4_000_000);
        assert!(Heatmap::dimensions(bounds, c, 4_000_000).is_ok());
        assert!(Heatmap::dimensions(bounds, c * 0.9, 4_000_000).is_err());
    }

    #[test]
    fn max_over_theta_and_png_orientation() {
        let hyps = vec![
            Pose2f {
                x: 0.05,
                y: 0.05,
                theta: 0.0,
            },
            Pose2f {
                x: 0.06,
                y: 0.04,
                theta: 1.0,
            },
            Pose2f {
                x: 0.95,
                y: 0.95,
                theta: 0.0,
            },
        ];
        let ll = vec![-3.0, -1.0, -2.0];
        let bounds = Aabb {
            min: [0.0, 0.0],
            max: [1.0, 1.0],
        };
        let h = Heatmap::max_over_theta(&hyps, &ll, bounds, 0.1);
        assert_eq!((h.cols, h.rows), (10, 10));
        assert_eq!(h.values[0], -1.0);
        assert_eq!(h.values[99], -2.0);
        let img = h.to_rgba();
        // Bottom-left cell (the maximum) is the bottom-left pixel, bright yellow.
        assert_eq!(img.get_pixel(0, 9).0, [253, 231, 37, 255]);
        assert_eq!(img.get_pixel(5, 5).0[3], 0);
    }
}
