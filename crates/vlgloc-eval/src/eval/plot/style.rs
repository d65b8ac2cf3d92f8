//! What every figure shares: the method colours, the embedded font and text sizes, round
//! tick positions and the legend beside a chart.

use super::figure::DrawResult;
use plotters::coord::Shift;
use plotters::coord::ranged1d::{KeyPointHint, NoDefaultFormatting, Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::ops::Range;

pub type Rgb = [u8; 3];

/// Colours of the methods, in the order MCL, CBGL, VO, VS, then others.
pub const PALETTE: [Rgb; 8] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [127, 127, 127],
];

/// The font family the figures name. An SVG viewer uses the first of these it has; the
/// bitmap backend draws every text with the embedded DejaVu Sans registered under this name
/// (and measures text with it for both backends), so no system font is needed.
pub(super) const FAMILY: &str = "DejaVu Sans, Helvetica, Arial, sans-serif";

/// DejaVu Sans subset to Latin-1, Greek and a few symbols (`assets/fonts/README.md`).
pub(super) const FONT_TTF: &[u8] =
    include_bytes!("../../../../../assets/fonts/DejaVuSans-Plot.ttf");

/// Register the embedded font with plotters (once per process).
pub(super) fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let ok = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT_TTF).is_ok();
        assert!(ok, "the embedded plot font parses");
    });
}

/// Black text whose em is `px` pixels (the SVG `font-size`; plotters sizes text by its
/// line height, 1.24 em).
pub(super) fn text(px: f64) -> TextStyle<'static> {
    TextStyle::from((FAMILY, px * 1.24).into_font()).color(&BLACK)
}

/// `style` anchored at `h` horizontally and `v` vertically.
pub(super) fn anchored(style: TextStyle<'static>, h: HPos, v: VPos) -> TextStyle<'static> {
    style.pos(Pos::new(h, v))
}

/// A figure's title, centred at the top of an area `width_px` wide.
pub(super) fn draw_title<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    width_px: u32,
) -> DrawResult<(), DB> {
    root.draw(&Text::new(
        title.to_string(),
        (width_px as i32 / 2, 12),
        anchored(text(16.0), HPos::Center, VPos::Top),
    ))
}

/// Width and height of `s` in pixels, measured with the embedded font as the PNG sets it
/// (an SVG viewer with DejaVu Sans sets it as wide).
pub(super) fn text_size(s: &str, style: &TextStyle) -> (u32, u32) {
    let em = style.font.get_size() / 1.24;
    (
        super::bitmap::text_width(s, em).ceil() as u32,
        em.round() as u32,
    )
}

pub(super) fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

/// The colour of series `k`.
pub(super) fn series_colour(k: usize) -> RGBColor {
    rgb(PALETTE[k % PALETTE.len()])
}

/// Light gray of the horizontal grid lines.
pub(super) const GRID: RGBColor = RGBColor(225, 225, 225);

/// "Nice" tick step for a span: 1, 2 or 5 times a power of ten, about `target` ticks.
pub(super) fn tick_step(span: f64, target: usize) -> f64 {
    let raw = span / target.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let nice = if norm < 1.5 {
        1.0
    } else if norm < 3.5 {
        2.0
    } else if norm < 7.5 {
        5.0
    } else {
        10.0
    };
    nice * mag
}

/// The multiples of `step` in `[min, max]`.
fn ticks(min: f64, max: f64, step: f64) -> Vec<f64> {
    let first = (min / step - 1e-9).ceil() as i64;
    let last = (max / step + 1e-9).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// A tick label with as many decimals as the step needs.
fn fmt_tick(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    // No "-0" for a tick at zero.
    let v = if v.abs() < step * 1e-6 { 0.0 } else { v };
    format!("{v:.decimals$}")
}

/// A linear axis with ticks at chosen values and a label for each.
pub(super) struct Axis {
    linear: RangedCoordf64,
    ticks: Vec<(f64, String)>,
}

impl Axis {
    /// Ticks at the multiples of `step` in `[min, max]`, labelled with the decimals the step
    /// needs.
    pub(super) fn stepped(min: f64, max: f64, step: f64) -> Axis {
        let ticks = ticks(min, max, step)
            .into_iter()
            .map(|v| (v, fmt_tick(v, step)))
            .collect();
        Axis::labelled(min, max, ticks)
    }

    /// Ticks at the given values with the given labels.
    pub(super) fn labelled(min: f64, max: f64, ticks: Vec<(f64, String)>) -> Axis {
        Axis {
            linear: (min..max).into(),
            ticks,
        }
    }
}

impl Ranged for Axis {
    type FormatOption = NoDefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        self.linear.map(value, limit)
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        // Only major ticks (and grid lines); no minor ones.
        if hint.weight().allow_light_points() {
            vec![]
        } else {
            self.ticks.iter().map(|t| t.0).collect()
        }
    }

    fn range(&self) -> Range<f64> {
        self.linear.range()
    }
}

impl ValueFormatter<f64> for Axis {
    fn format_ext(&self, value: &f64) -> String {
        self.ticks
            .iter()
            .min_by(|a, b| (a.0 - value).abs().total_cmp(&(b.0 - value).abs()))
            .map(|t| t.1.clone())
            .unwrap_or_default()
    }
}

/// How a legend entry shows its series.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Swatch {
    /// A short thick line, for curves.
    Line,
    /// A filled block, for bars.
    Block,
}

const LEGEND_TEXT_PX: f64 = 12.0;
const LEGEND_ROW_PX: i32 = 20;
const LEGEND_SWATCH_PX: i32 = 18;

/// The width a legend of `names` needs, at least `min`.
pub(super) fn legend_width(names: &[String], min: u32) -> u32 {
    let style = text(LEGEND_TEXT_PX);
    let widest = names
        .iter()
        .map(|n| text_size(n, &style).0)
        .max()
        .unwrap_or(0);
    (widest + LEGEND_SWATCH_PX as u32 + 26).max(min)
}

/// The legend, one row per name in the series colours, starting at `(x, y)` of `area`.
pub(super) fn legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (x, y): (i32, i32),
    names: &[String],
    swatch: Swatch,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let style = anchored(text(LEGEND_TEXT_PX), HPos::Left, VPos::Center);
    for (k, name) in names.iter().enumerate() {
        let yy = y + LEGEND_ROW_PX * k as i32;
        let colour = series_colour(k);
        match swatch {
            Swatch::Line => area.draw(&PathElement::new(
                vec![(x, yy), (x + LEGEND_SWATCH_PX, yy)],
                colour.stroke_width(3),
            ))?,
            Swatch::Block => area.draw(&Rectangle::new(
                [(x, yy - 6), (x + LEGEND_SWATCH_PX, yy + 6)],
                colour.filled(),
            ))?,
        }
        area.draw(&Text::new(
            name.clone(),
            (x + LEGEND_SWATCH_PX + 8, yy),
            style.clone(),
        ))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round() {
        assert_eq!(tick_step(10.0, 5), 2.0);
        assert_eq!(tick_step(0.9, 5), 0.2);
        assert_eq!(fmt_tick(0.4, 0.2), "0.4");
        assert_eq!(fmt_tick(-1e-17, 0.2), "0.0");
        assert_eq!(ticks(0.0, 1.0, 0.2).len(), 6);
        assert_eq!(ticks(-0.3, 2.1, 1.0), vec![0.0, 1.0, 2.0]);
    }

    #[test]
    fn the_embedded_font_measures_text() {
        let (w, h) = text_size("translational error, mean ± std", &text(16.0));
        assert!((200..320).contains(&w) && h > 10, "{w} × {h}");
        // Wider glyphs are wider: a real proportional font, not a fixed-width bitmap.
        assert!(text_size("WWW", &text(12.0)).0 > text_size("iii", &text(12.0)).0 * 2);
    }
}
