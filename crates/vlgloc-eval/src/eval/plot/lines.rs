//! A value per frame, one line per series (tracking: the error against the frame index).

use super::figure::{DrawResult, Figure, Plot};
use super::style::{
    Axis, GRID, Swatch, anchored, legend, legend_width, series_colour, text, tick_step,
};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

#[derive(Clone, Debug, PartialEq)]
pub(super) struct Lines {
    pub(super) title: String,
    x_label: String,
    y_label: String,
    /// Per series, (x, y) points in order; y beyond `y_max` is drawn at the top edge.
    series: Vec<(String, Vec<(f64, f64)>)>,
    y_max: f64,
}

const CHART: (u32, u32) = (620, 400);

/// Lines through `series`' points, y from 0 to `y_max` (clipped there).
pub fn lines(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
    y_max: f64,
) -> Figure {
    Figure::from(Plot::Lines(Lines {
        title: title.to_string(),
        x_label: x_label.to_string(),
        y_label: y_label.to_string(),
        series: series.to_vec(),
        y_max: y_max.max(1e-9),
    }))
}

impl Lines {
    fn names(&self) -> Vec<String> {
        self.series.iter().map(|s| s.0.clone()).collect()
    }

    pub(super) fn size(&self) -> (u32, u32) {
        (CHART.0 + legend_width(&self.names(), 160), CHART.1)
    }

    fn x_max(&self) -> f64 {
        self.series
            .iter()
            .flat_map(|s| s.1.iter().map(|p| p.0))
            .filter(|x| x.is_finite())
            .fold(1.0, f64::max)
    }

    pub(super) fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> DrawResult<(), DB> {
        let (w, _) = self.size();
        root.draw(&Text::new(
            self.title.clone(),
            (w as i32 / 2, 12),
            anchored(text(16.0), HPos::Center, VPos::Top),
        ))?;
        let (chart_area, legend_area) = root.split_horizontally(CHART.0);
        let x_max = self.x_max();
        let (x0, y0, y1) = (0.0, -0.02 * self.y_max, self.y_max * 1.02);
        let mut chart = ChartBuilder::on(&chart_area)
            .margin_top(46)
            .margin_right(16)
            .margin_left(8)
            .margin_bottom(6)
            .x_label_area_size(50)
            .y_label_area_size(56)
            .build_cartesian_2d(
                Axis::stepped(x0, x_max, tick_step(x_max, 8)),
                Axis::stepped(y0, y1, tick_step(self.y_max, 6)),
            )?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .bold_line_style(GRID)
            .light_line_style(TRANSPARENT)
            .label_style(text(11.0))
            .axis_desc_style(text(12.0))
            .x_desc(self.x_label.as_str())
            .y_desc(self.y_label.as_str())
            .draw()?;
        for (k, (_, pts)) in self.series.iter().enumerate() {
            let clipped = pts
                .iter()
                .filter(|p| p.0.is_finite() && p.1.is_finite())
                .map(|&(x, y)| (x, y.min(self.y_max)));
            chart.draw_series(LineSeries::new(clipped, series_colour(k).stroke_width(2)))?;
        }
        chart.draw_series(std::iter::once(Rectangle::new(
            [(x0, y0), (x_max, y1)],
            BLACK.stroke_width(1),
        )))?;
        legend(&legend_area, (4, 66), &self.names(), Swatch::Line)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_figure_draws_as_svg() {
        let f = lines(
            "t",
            "frame",
            "m",
            &[("a".into(), vec![(0.0, 5.0), (1.0, 0.2), (2.0, f64::NAN)])],
            2.0,
        );
        let svg = f.to_svg().unwrap();
        assert!(svg.contains("<svg") && svg.contains("frame"));
    }
}
