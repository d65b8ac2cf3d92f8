//! The localizability layer as an image: per grid position the expected error averaged over
//! its headings, coloured through [`LEGEND`] (green where the robot finds itself, red where
//! it is lost), transparent outside the free space. The legend travels with the answer so
//! the editor draws the same stops.

use super::grid::PoseGrid;
use super::localizability::PoseValue;
use serde::Serialize;
use vlgloc_core::geometry::Aabb;

/// One stop of the colour ramp.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LegendStop {
    pub error_m: f64,
    pub color: &'static str,
    rgb: [u8; 3],
}

const fn stop(error_m: f64, color: &'static str, rgb: [u8; 3]) -> LegendStop {
    LegendStop {
        error_m,
        color,
        rgb,
    }
}

/// Expected error → colour, piecewise linear between the stops, clamped beyond the last.
pub const LEGEND: [LegendStop; 4] = [
    stop(0.0, "#16a34a", [22, 163, 74]),
    stop(0.5, "#eab308", [234, 179, 8]),
    stop(1.0, "#f97316", [249, 115, 22]),
    stop(2.0, "#dc2626", [220, 38, 38]),
];
const ALPHA: u8 = 190;

/// The colour of an expected error.
pub fn color_of(error_m: f64) -> [u8; 3] {
    let last = LEGEND[LEGEND.len() - 1];
    if error_m.is_nan() || error_m >= last.error_m {
        return last.rgb;
    }
    for w in LEGEND.windows(2) {
        if error_m <= w[1].error_m {
            let t = ((error_m - w[0].error_m) / (w[1].error_m - w[0].error_m)).clamp(0.0, 1.0);
            let (a, b) = (w[0].rgb, w[1].rgb);
            return std::array::from_fn(|i| {
                (a[i] as f64 + t * (b[i] as f64 - a[i] as f64)).round() as u8
            });
        }
    }
    last.rgb
}

/// Per grid position (in `grid.positions` order), the expected error averaged over headings.
pub fn per_position(grid: &PoseGrid, values: &[PoseValue]) -> Vec<f64> {
    let h = grid.headings.len();
    (0..grid.positions.len())
        .map(|p| {
            values[p * h..(p + 1) * h]
                .iter()
                .map(|v| v.expected_error_m as f64)
                .sum::<f64>()
                / h as f64
        })
        .collect()
}

/// The map-frame extent the image covers.
pub fn extent(grid: &PoseGrid) -> Aabb {
    Aabb {
        min: grid.origin,
        max: [
            grid.origin[0] + grid.cols as f64 * grid.step_m,
            grid.origin[1] + grid.rows as f64 * grid.step_m,
        ],
    }
}

/// RGBA pixels, one per lattice cell, top row first (image convention); a position not
/// computed yet ([`PoseValue::UNKNOWN`]) stays transparent.
pub fn to_rgba(grid: &PoseGrid, values: &[PoseValue]) -> image::RgbaImage {
    let mut img = image::RgbaImage::new(grid.cols as u32, grid.rows as u32);
    for (e, &cell) in per_position(grid, values).iter().zip(&grid.cells) {
        if e.is_nan() {
            continue;
        }
        let (c, r) = (cell as usize % grid.cols, cell as usize / grid.cols);
        let [red, green, blue] = color_of(*e);
        img.put_pixel(
            c as u32,
            (grid.rows - 1 - r) as u32,
            image::Rgba([red, green, blue, ALPHA]),
        );
    }
    img
}

/// [`to_rgba`] as PNG.
pub fn to_png(grid: &PoseGrid, values: &[PoseValue]) -> vlgloc_core::Result<Vec<u8>> {
    let mut out = std::io::Cursor::new(Vec::new());
    to_rgba(grid, values)
        .write_to(&mut out, image::ImageFormat::Png)
        .map_err(|e| vlgloc_core::Error::invalid(format!("PNG encoding: {e}")))?;
    Ok(out.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ramp_passes_through_its_stops() {
        for s in LEGEND {
            assert_eq!(color_of(s.error_m), s.rgb);
        }
        assert_eq!(color_of(9.0), LEGEND[3].rgb);
        assert_eq!(color_of(f64::NAN), LEGEND[3].rgb);
        assert_eq!(color_of(0.25), [128, 171, 41]);
    }
}
