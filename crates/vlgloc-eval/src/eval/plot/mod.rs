//! Plots for the evaluation, drawn with plotters as SVG and as PNG from one description;
//! text is set in the embedded DejaVu Sans, so no system fonts are needed.
//!
//! - [`cdf`]: the empirical CDF of an error per method;
//! - [`lines`]: a value per frame, one line per series (tracking errors);
//! - [`grouped_bars`]: mean ± std per method and environment, like the paper's table;
//! - [`map_figure`], [`dataset_overview`]: an occupancy grid with footprints and a
//!   trajectory.
//!
//! [`Figure`] writes any of them (`figure`), PNGs through a bitmap backend that sets text
//! with `ab_glyph` (`bitmap`); colours, the font, ticks and legends are shared (`style`).

mod bars;
mod bitmap;
mod cdf;
mod figure;
mod lines;
mod map;
mod style;

pub use bars::grouped_bars;
pub use cdf::cdf;
pub use figure::Figure;
pub use lines::lines;
pub use map::{dataset_overview, map_figure};
pub use style::{PALETTE, Rgb};
