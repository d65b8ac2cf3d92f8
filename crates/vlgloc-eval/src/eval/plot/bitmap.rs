//! The bitmap backend for PNG figures: plotters' `BitMapBackend` with text set here by
//! `ab_glyph` at sub-pixel positions with side bearings and kerning (plotters' own ab_glyph
//! text snaps every glyph to whole pixels and drops its left side bearing, so letters
//! crowd or gap). Text is anchored as the SVG backend anchors it, so both match.

use super::style::FONT_TTF;
use ab_glyph::{Font, FontRef, PxScale, ScaleFont, point};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingErrorKind,
};
use std::collections::HashMap;

fn font() -> FontRef<'static> {
    FontRef::try_from_slice(FONT_TTF).expect("the embedded plot font parses")
}

/// The scale at which `font`'s em is `em` pixels.
fn scale_for_em(font: &FontRef, em: f32) -> PxScale {
    PxScale::from(em * font.height_unscaled() / font.units_per_em().unwrap_or(2048.0))
}

/// Coverage of `text` set with an em of `em` pixels, pen starting at (0, 0) on the
/// baseline (y down), and the advance width.
fn typeset(text: &str, em: f32) -> (HashMap<(i32, i32), f32>, f32) {
    let font = font();
    let scale = scale_for_em(&font, em);
    let scaled = font.as_scaled(scale);
    let mut coverage: HashMap<(i32, i32), f32> = HashMap::new();
    let (mut x, mut prev) = (0f32, None);
    for ch in text.chars() {
        let id = scaled.glyph_id(ch);
        if let Some(p) = prev {
            x += scaled.kern(p, id);
        }
        let glyph = id.with_scale_and_position(scale, point(x, 0.0));
        if let Some(outline) = scaled.outline_glyph(glyph) {
            let b = outline.px_bounds();
            outline.draw(|gx, gy, c| {
                let at = (b.min.x as i32 + gx as i32, b.min.y as i32 + gy as i32);
                let v = coverage.entry(at).or_default();
                *v = (*v + c).min(1.0);
            });
        }
        x += scaled.h_advance(id);
        prev = Some(id);
    }
    (coverage, x)
}

/// The advance width of `text` in pixels at an em of `em` pixels.
pub(super) fn text_width(text: &str, em: f64) -> f64 {
    typeset(text, em as f32).1 as f64
}

/// Where the baseline lies below an anchor point, in em: the SVG backend's `dy` (0.76 em
/// for top, 0.5 ex for centre, −0.5 ex for bottom; DejaVu's ex is 0.55 em).
fn baseline_em(v: VPos) -> f32 {
    match v {
        VPos::Top => 0.76,
        VPos::Center => 0.27,
        VPos::Bottom => -0.27,
    }
}

/// `BitMapBackend` with our text.
pub(super) struct Bitmap<'a>(pub(super) BitMapBackend<'a>);

type Failure<'a> = DrawingErrorKind<<BitMapBackend<'a> as DrawingBackend>::ErrorType>;

impl<'a> DrawingBackend for Bitmap<'a> {
    type ErrorType = <BitMapBackend<'a> as DrawingBackend>::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.0.get_size()
    }

    fn ensure_prepared(&mut self) -> Result<(), Failure<'a>> {
        self.0.ensure_prepared()
    }

    fn present(&mut self) -> Result<(), Failure<'a>> {
        self.0.present()
    }

    fn draw_pixel(&mut self, point: BackendCoord, color: BackendColor) -> Result<(), Failure<'a>> {
        self.0.draw_pixel(point, color)
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), Failure<'a>> {
        self.0.draw_line(from, to, style)
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), Failure<'a>> {
        self.0.draw_rect(upper_left, bottom_right, style, fill)
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), Failure<'a>> {
        self.0.draw_path(path, style)
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), Failure<'a>> {
        self.0.draw_circle(center, radius, style, fill)
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), Failure<'a>> {
        self.0.fill_polygon(vert, style)
    }

    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        size: (u32, u32),
        src: &[u8],
    ) -> Result<(), Failure<'a>> {
        self.0.blit_bitmap(pos, size, src)
    }

    fn estimate_text_size<S: BackendTextStyle>(
        &self,
        text: &str,
        style: &S,
    ) -> Result<(u32, u32), Failure<'a>> {
        let em = style.size() / 1.24;
        Ok((text_width(text, em).ceil() as u32, em.round() as u32))
    }

    fn draw_text<S: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> Result<(), Failure<'a>> {
        let colour = style.color();
        if colour.alpha == 0.0 {
            return Ok(());
        }
        let em = (style.size() / 1.24) as f32;
        let (coverage, width) = typeset(text, em);
        let anchor = style.anchor();
        let dx = match anchor.h_pos {
            HPos::Left => 0.0,
            HPos::Center => -width / 2.0,
            HPos::Right => -width,
        }
        .round() as i32;
        let dy = (baseline_em(anchor.v_pos) * em).round() as i32;
        let transform = style.transform();
        let (w, h) = self.get_size();
        for ((x, y), c) in coverage {
            let (x, y) = transform.transform(x + dx, y + dy);
            let (x, y) = (pos.0 + x, pos.1 + y);
            if x >= 0 && y >= 0 && x < w as i32 && y < h as i32 && c > 0.0 {
                self.0.draw_pixel(
                    (x, y),
                    BackendColor {
                        alpha: colour.alpha * c as f64,
                        rgb: colour.rgb,
                    },
                )?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_proportional_and_kerned() {
        let w = |s: &str| text_width(s, 12.0);
        assert!(w("WWW") > 2.0 * w("iii"));
        // DejaVu Sans: "x [m]" at 12 px is about 30 px wide.
        assert!((25.0..36.0).contains(&w("x [m]")), "{}", w("x [m]"));
        // Unicode beyond ASCII is in the font.
        let (cov, _) = typeset("±×²θ", 12.0);
        assert!(cov.len() > 40);
    }
}
