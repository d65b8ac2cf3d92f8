//! A figure, drawn with plotters either as SVG text or into an RGB bitmap (encoded as PNG
//! with the `image` crate).

use super::bars::Bars;
use super::bitmap::Bitmap;
use super::cdf::Cdf;
use super::lines::Lines;
use super::map::MapPlot;
use super::style::register_font;
use image::RgbImage;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use vlgloc_core::{Error, Result};

/// What plotters answers when drawing on `DB` fails.
pub(super) type DrawResult<T, DB> =
    std::result::Result<T, DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// The kinds of figure.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Plot {
    Cdf(Cdf),
    Lines(Lines),
    Bars(Bars),
    Map(MapPlot),
}

/// One figure of the evaluation, `size()` pixels, written as SVG and PNG.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    pub(super) plot: Plot,
}

/// Where a figure draws: into SVG (raster layers are added to the text afterwards) or into
/// a bitmap (raster layers are drawn in place).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Target {
    Svg,
    Bitmap,
}

impl From<Plot> for Figure {
    fn from(plot: Plot) -> Figure {
        Figure { plot }
    }
}

impl Figure {
    /// Width and height in pixels.
    pub fn size(&self) -> (u32, u32) {
        match &self.plot {
            Plot::Cdf(c) => c.size(),
            Plot::Lines(l) => l.size(),
            Plot::Bars(b) => b.size(),
            Plot::Map(m) => m.size(),
        }
    }

    fn title(&self) -> &str {
        match &self.plot {
            Plot::Cdf(c) => &c.title,
            Plot::Lines(l) => &l.title,
            Plot::Bars(b) => &b.title,
            Plot::Map(m) => &m.title,
        }
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        target: Target,
    ) -> DrawResult<(), DB> {
        root.fill(&WHITE)?;
        match &self.plot {
            Plot::Cdf(c) => c.draw(root),
            Plot::Lines(l) => l.draw(root),
            Plot::Bars(b) => b.draw(root),
            Plot::Map(m) => m.draw(root, target),
        }
    }

    fn failed(&self, e: impl std::fmt::Display) -> Error {
        Error::invalid(format!("drawing the figure \"{}\": {e}", self.title()))
    }

    /// The figure as an SVG document.
    pub fn to_svg(&self) -> Result<String> {
        register_font();
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, self.size()).into_drawing_area();
            self.draw(&root, Target::Svg).map_err(|e| self.failed(e))?;
            root.present().map_err(|e| self.failed(e))?;
        }
        if let Plot::Map(m) = &self.plot {
            // The grid goes right above the white background, below everything plotters drew.
            let image = m.svg_raster();
            let at = after_background(&svg).ok_or_else(|| self.failed("no SVG background"))?;
            svg.insert_str(at, &image);
        }
        Ok(svg)
    }

    /// The figure as an RGB image.
    pub fn to_png(&self) -> Result<RgbImage> {
        register_font();
        let (w, h) = self.size();
        let mut buf = vec![255u8; w as usize * h as usize * 3];
        {
            let root = Bitmap(BitMapBackend::with_buffer(&mut buf, (w, h))).into_drawing_area();
            self.draw(&root, Target::Bitmap)
                .map_err(|e| self.failed(e))?;
            root.present().map_err(|e| self.failed(e))?;
        }
        Ok(RgbImage::from_raw(w, h, buf).expect("the buffer holds w × h RGB pixels"))
    }

    /// Write `<stem>.svg` and `<stem>.png`.
    pub fn write(&self, stem: &Path) -> Result<()> {
        self.write_svg(&stem.with_extension("svg"))?;
        self.write_png(&stem.with_extension("png"))
    }

    /// Write the SVG document to `path`.
    pub fn write_svg(&self, path: &Path) -> Result<()> {
        vlgloc_core::files::write_atomic(path, self.to_svg()?.as_bytes())
    }

    /// Write the PNG image to `path`.
    pub fn write_png(&self, path: &Path) -> Result<()> {
        let png = encode_png(&self.to_png()?)
            .map_err(|e| Error::invalid(format!("encoding {}: {e}", path.display())))?;
        vlgloc_core::files::write_atomic(path, &png)
    }
}

/// `img` as PNG, compressed hard (the figures are committed under `docs/`).
pub(super) fn encode_png<P, C>(img: &image::ImageBuffer<P, C>) -> image::ImageResult<Vec<u8>>
where
    P: image::PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
    C: std::ops::Deref<Target = [P::Subpixel]>,
{
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    let mut png = Vec::new();
    let encoder =
        PngEncoder::new_with_quality(&mut png, CompressionType::Best, FilterType::Adaptive);
    img.write_with_encoder(encoder)?;
    Ok(png)
}

/// The offset just past the `<svg …>` line and the background rectangle that follows it.
fn after_background(svg: &str) -> Option<usize> {
    let header = svg.find('\n')? + 1;
    let background = svg[header..].find('\n')? + header + 1;
    svg[header..].starts_with("<rect").then_some(background)
}

#[cfg(test)]
mod tests {
    use super::super::style::{FAMILY, PALETTE};
    use super::super::{cdf, grouped_bars, map_figure};
    use vlgloc_core::map::footprints::{Footprint, FootprintMap, Polygon};
    use vlgloc_core::map::occupancy::{FREE, OCCUPIED, OccupancyGrid};

    #[test]
    fn svg_and_png_agree_on_size() {
        let f = cdf(
            "t",
            "x",
            &[("a".into(), vec![0.1, 0.5, 2.0]), ("b".into(), vec![1.0])],
            1.0,
        );
        let svg = f.to_svg().unwrap();
        assert!(
            svg.starts_with("<svg") && svg.contains("<polyline"),
            "{svg}"
        );
        assert!(svg.contains(&format!("font-family=\"{FAMILY}\"")));
        let png = f.to_png().unwrap();
        assert_eq!(png.dimensions(), f.size());
        assert_eq!(f.size(), (720, 440));
        // The legend's first swatch is the first palette colour.
        assert_eq!(png.get_pixel(574, 66).0, PALETTE[0]);
        let bars = grouped_bars(
            "b",
            "y",
            &["g1".into(), "g2".into()],
            &["a".into(), "b".into()],
            &[
                vec![(1.0, 0.5), (2.0, f64::NAN)],
                vec![(f64::NAN, 0.0), (0.5, 0.1)],
            ],
        );
        assert_eq!(bars.to_png().unwrap().dimensions(), bars.size());
        assert!(bars.to_svg().unwrap().contains(">\ng2\n</text>"));
    }

    #[test]
    fn a_map_has_its_grid_under_the_footprints() {
        // 4 m × 2 m at 0.1 m, free with an occupied left half; one footprint on the right.
        let mut grid = OccupancyGrid::new_filled(40, 20, 0.1, [0.0, 0.0, 0.0], FREE);
        for row in 0..20 {
            for col in 0..20 {
                let i = grid.index(col, row);
                grid.cells[i] = OCCUPIED;
            }
        }
        let shelf = Footprint::new("s", "shelf", Polygon::rectangle([3.0, 0.5], [3.5, 1.5]));
        let f = map_figure("m", &grid, &FootprintMap::new(vec![shelf]), &[], true);
        let svg = f.to_svg().unwrap();
        assert_eq!(svg.matches("<image ").count(), 1);
        let image_at = svg.find("<image ").unwrap();
        assert!(image_at < svg.find("<polygon").unwrap());
        assert!(svg.contains(">\nshelf\n</text>"));
        let png = f.to_png().unwrap();
        assert_eq!(png.dimensions(), f.size());
        let (_, h) = f.size();
        // Occupied on the left, free in the middle of the right half, at mid height.
        let row = 42 + (h as i32 - 42 - 44 - 26) / 2;
        let dark = png.get_pixel(62 + 100, row as u32).0;
        assert!(dark.iter().all(|&v| v < 60), "{dark:?}");
        let light = png.get_pixel(62 + 450, row as u32).0;
        assert!(light.iter().all(|&v| v > 240), "{light:?}");
    }
}
