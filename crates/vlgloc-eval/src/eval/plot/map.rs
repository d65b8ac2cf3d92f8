//! Map figures: the occupancy grid (free white, occupied black, unknown gray) with the
//! footprints (filled, optionally labelled) and a trajectory, on axes in metres.

use super::figure::{DrawResult, Figure, Plot, Target, encode_png};
use super::style::{Axis, PALETTE, anchored, draw_title, rgb, text, text_size, tick_step};
use image::GrayImage;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};
use vlgloc_core::map::{FootprintMap, OccupancyGrid};

#[derive(Clone, Debug, PartialEq)]
struct Shape {
    label: String,
    colour: [u8; 3],
    /// Exterior rings in metres.
    rings: Vec<Vec<[f64; 2]>>,
    /// The bounding box in metres, min and max corner: its label goes inside when it fits,
    /// else just below or above.
    bbox: [[f64; 2]; 2],
}

#[derive(Clone, Debug, PartialEq)]
pub(super) struct MapPlot {
    pub(super) title: String,
    /// One gray level per grid cell, top row first.
    raster: GrayImage,
    min: [f64; 2],
    max: [f64; 2],
    shapes: Vec<Shape>,
    trajectory: Vec<[f64; 2]>,
    label_footprints: bool,
    note: String,
    layout: Layout,
}

/// Pixel layout: the figure's size and the plot rectangle, which keeps the map's aspect.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Layout {
    size: (u32, u32),
    /// Left, top, width, height of the plot area.
    plot: (i32, i32, u32, u32),
}

const TITLE_H: i32 = 42;
const Y_AXIS: i32 = 50;
const X_AXIS: i32 = 44;
const NOTE_H: i32 = 26;
const MARGIN: i32 = 12;
/// The map is scaled to fit this box.
const MAP_BOX: (f64, f64) = (640.0, 520.0);
const LABEL_PX: f64 = 10.0;
const TRAJECTORY: [u8; 3] = [214, 39, 40];

impl Layout {
    fn new(title: &str, extent: (f64, f64)) -> Layout {
        let scale = (MAP_BOX.0 / extent.0).min(MAP_BOX.1 / extent.1);
        let (pw, ph) = (
            (extent.0 * scale).round().max(1.0) as i32,
            (extent.1 * scale).round().max(1.0) as i32,
        );
        let needed = MARGIN + Y_AXIS + pw + MARGIN;
        let title_w = text_size(title, &text(16.0)).0 as i32 + 2 * MARGIN;
        let width = needed.max(title_w);
        let left = MARGIN + (width - needed) / 2 + Y_AXIS;
        Layout {
            size: (width as u32, (TITLE_H + ph + X_AXIS + NOTE_H) as u32),
            plot: (left, TITLE_H, pw as u32, ph as u32),
        }
    }
}

/// The occupancy grid (free white, occupied black, unknown gray) with footprints (filled,
/// labeled) and a trajectory.
pub fn map_figure(
    title: &str,
    grid: &OccupancyGrid,
    footprints: &FootprintMap,
    trajectory: &[[f64; 2]],
    label_footprints: bool,
) -> Figure {
    let ext = grid.extent();
    let mut raster = GrayImage::new(grid.width as u32, grid.height as u32);
    for (y, row) in (0..grid.height).rev().enumerate() {
        for col in 0..grid.width {
            let v = grid.cells[grid.index(col, row)];
            let gray = if OccupancyGrid::is_occupied_value(v) {
                40
            } else if OccupancyGrid::is_free_value(v) {
                255
            } else {
                205
            };
            raster.put_pixel(col as u32, y as u32, image::Luma([gray]));
        }
    }
    let labels = footprints.labels();
    let shapes = footprints
        .footprints
        .iter()
        .map(|fp| {
            let k = labels.binary_search(&fp.label).unwrap_or(0);
            let bb = fp.aabb();
            Shape {
                label: fp.label.clone(),
                colour: PALETTE[k % PALETTE.len()],
                rings: fp.polygons.iter().map(|p| p.exterior.clone()).collect(),
                bbox: [bb.min, bb.max],
            }
        })
        .collect();
    Figure::from(Plot::Map(MapPlot {
        title: title.to_string(),
        raster,
        min: ext.min,
        max: ext.max,
        shapes,
        trajectory: trajectory.to_vec(),
        label_footprints,
        note: format!(
            "{:.1} m × {:.1} m, {} cm cells",
            ext.width(),
            ext.height(),
            (grid.resolution_m * 100.0).round()
        ),
        layout: Layout::new(title, (ext.width(), ext.height())),
    }))
}

/// A dataset's overview: its map, footprints (labelled for simulated worlds) and the
/// trajectory of its frames' ground truth.
pub fn dataset_overview(ds: &vlgloc_sim::dataset::format::Dataset) -> vlgloc_core::Result<Figure> {
    use vlgloc_sim::dataset::format::Source;
    let map = vlgloc_core::map::MapDir::load(&ds.require_map()?)?;
    let grid = map.occupancy.as_ref().ok_or_else(|| {
        vlgloc_core::Error::invalid(format!(
            "{}: the dataset's map has no occupancy grid",
            ds.dir.display()
        ))
    })?;
    let path: Vec<[f64; 2]> = ds
        .frames
        .iter()
        .filter_map(|f| f.ground_truth.map(|g| [g.x, g.y]))
        .collect();
    let (title, labelled) = match &ds.info.source {
        Source::Sim { env, .. } => (
            format!("{} ({env}): map, footprints, trajectory", env.title()),
            true,
        ),
        Source::Carmen { .. } => (
            format!("{}: map by mapping with known poses, trajectory", ds.name()),
            false,
        ),
        Source::Rosbag { .. } => (
            format!("{}: map, footprints, ground-truth trajectory", ds.name()),
            true,
        ),
    };
    Ok(map_figure(&title, grid, &map.footprints, &path, labelled))
}

/// A label's box in pixels: left, top, right, bottom.
type PxBox = (i32, i32, i32, i32);

fn overlaps(a: &PxBox, b: &PxBox) -> bool {
    a.0 < b.2 && b.0 < a.2 && a.1 < b.3 && b.1 < a.3
}

impl MapPlot {
    pub(super) fn size(&self) -> (u32, u32) {
        self.layout.size
    }

    /// The grid as an SVG `<image>` over the plot area (pixelated, PNG inside).
    pub(super) fn svg_raster(&self) -> String {
        use base64::Engine;
        let png = encode_png(&self.raster).expect("a gray image encodes to memory");
        let (x, y, w, h) = self.layout.plot;
        format!(
            "<image x=\"{x}\" y=\"{y}\" width=\"{w}\" height=\"{h}\" preserveAspectRatio=\"none\" style=\"image-rendering:pixelated\" href=\"data:image/png;base64,{}\"/>\n",
            base64::engine::general_purpose::STANDARD.encode(png)
        )
    }

    /// The grid scaled to the plot area (nearest cell), as RGB.
    fn scaled_raster(&self) -> Vec<u8> {
        let (_, _, w, h) = self.layout.plot;
        let (gw, gh) = self.raster.dimensions();
        let mut rgb = Vec::with_capacity(w as usize * h as usize * 3);
        for py in 0..h {
            let sy = (((py as f64 + 0.5) / h as f64 * gh as f64) as u32).min(gh - 1);
            for px in 0..w {
                let sx = (((px as f64 + 0.5) / w as f64 * gw as f64) as u32).min(gw - 1);
                let v = self.raster.get_pixel(sx, sy).0[0];
                rgb.extend_from_slice(&[v, v, v]);
            }
        }
        rgb
    }

    pub(super) fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        target: Target,
    ) -> DrawResult<(), DB> {
        let (w, h) = self.layout.size;
        let (x0, y0, pw, ph) = self.layout.plot;
        draw_title(root, &self.title, w)?;
        if target == Target::Bitmap && self.raster.width() > 0 && self.raster.height() > 0 {
            let grid = BitMapElement::with_owned_buffer((x0, y0), (pw, ph), self.scaled_raster())
                .expect("the buffer holds the plot area");
            root.draw(&grid)?;
        }
        let chart_area = root
            .clone()
            .shrink((x0 - Y_AXIS, y0), (pw as i32 + Y_AXIS, ph as i32 + X_AXIS));
        let step = tick_step(
            (self.max[0] - self.min[0]).max(self.max[1] - self.min[1]),
            8,
        );
        let mut chart = ChartBuilder::on(&chart_area)
            .x_label_area_size(X_AXIS)
            .y_label_area_size(Y_AXIS)
            .build_cartesian_2d(
                Axis::stepped(self.min[0], self.max[0], step),
                Axis::stepped(self.min[1], self.max[1], step),
            )?;
        chart
            .configure_mesh()
            .disable_mesh()
            .label_style(text(11.0))
            .axis_desc_style(text(12.0))
            .x_desc("x [m]")
            .y_desc("y [m]")
            .draw()?;
        chart.draw_series(std::iter::once(Rectangle::new(
            [(self.min[0], self.min[1]), (self.max[0], self.max[1])],
            BLACK.stroke_width(1),
        )))?;
        for s in &self.shapes {
            let colour = rgb(s.colour);
            for ring in &s.rings {
                let pts: Vec<(f64, f64)> = ring.iter().map(|p| (p[0], p[1])).collect();
                chart.draw_series(std::iter::once(Polygon::new(
                    pts.clone(),
                    colour.mix(0.45).filled(),
                )))?;
                let mut closed = pts;
                closed.extend(closed.first().copied());
                chart.draw_series(std::iter::once(PathElement::new(
                    closed,
                    colour.stroke_width(1),
                )))?;
            }
        }
        if self.trajectory.len() > 1 {
            chart.draw_series(std::iter::once(PathElement::new(
                self.trajectory
                    .iter()
                    .map(|p| (p[0], p[1]))
                    .collect::<Vec<_>>(),
                rgb(TRAJECTORY).stroke_width(1),
            )))?;
        }
        if self.label_footprints {
            let plot_box = (x0, y0, x0 + pw as i32, y0 + ph as i32);
            let at = |p: [f64; 2]| chart.backend_coord(&(p[0], p[1]));
            for (b, label) in self.place_labels(at, plot_box) {
                root.draw(&Rectangle::new(
                    [(b.0, b.1), (b.2, b.3)],
                    WHITE.mix(0.75).filled(),
                ))?;
                root.draw(&Text::new(
                    label.to_string(),
                    ((b.0 + b.2) / 2, (b.1 + b.3) / 2),
                    anchored(text(LABEL_PX), HPos::Center, VPos::Center),
                ))?;
            }
        }
        root.draw(&Text::new(
            self.note.clone(),
            (x0, h as i32 - NOTE_H / 2),
            anchored(text(11.0), HPos::Left, VPos::Center),
        ))?;
        Ok(())
    }

    /// Label boxes that do not overlap: each label at its footprint's centre when it fits
    /// inside the footprint (else just below or above it, so it does not hide a small one),
    /// then further up or down, kept inside the plot; a label whose every place overlaps
    /// another is dropped when the same text is already shown close by, else drawn at its
    /// first place.
    fn place_labels(&self, at: impl Fn([f64; 2]) -> (i32, i32), plot: PxBox) -> Vec<(PxBox, &str)> {
        let style = text(LABEL_PX);
        let mut placed: Vec<(PxBox, &str)> = vec![];
        for s in &self.shapes {
            if s.label.is_empty() {
                continue;
            }
            let (tw, th) = text_size(&s.label, &style);
            let (bw, bh) = (tw as i32 + 4, th as i32 + 2);
            let [min, max] = s.bbox;
            let (cx, cy) = at([(min[0] + max[0]) / 2.0, (min[1] + max[1]) / 2.0]);
            let ((x0, y0), (x1, y1)) = (at(min), at(max));
            let (fw, fh) = ((x1 - x0).abs(), (y1 - y0).abs());
            let beside = fh / 2 + bh / 2 + 1;
            let offsets = if bw <= fw && bh <= fh {
                [0, -bh, bh, -2 * bh, 2 * bh]
            } else {
                [beside, -beside, 0, beside + bh, -beside - bh]
            };
            let boxed = |dy: i32| {
                let left = (cx - bw / 2).clamp(plot.0, (plot.2 - bw).max(plot.0));
                let top = (cy + dy - bh / 2).clamp(plot.1, (plot.3 - bh).max(plot.1));
                (left, top, left + bw, top + bh)
            };
            let candidates = offsets.map(boxed);
            let free = candidates
                .iter()
                .find(|c| placed.iter().all(|(p, _)| !overlaps(c, p)));
            match free {
                Some(b) => placed.push((*b, &s.label)),
                None => {
                    let near = (
                        candidates[0].0 - 2 * bw,
                        candidates[0].1 - 3 * bh,
                        candidates[0].2 + 2 * bw,
                        candidates[0].3 + 3 * bh,
                    );
                    let shown = placed
                        .iter()
                        .any(|(p, l)| *l == s.label && overlaps(&near, p));
                    if !shown {
                        placed.push((candidates[0], &s.label));
                    }
                }
            }
        }
        placed
    }
}
