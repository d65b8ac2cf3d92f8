//! The empirical CDF of an error, one curve per method.

use super::figure::{DrawResult, Figure, Plot};
use super::style::{
    Axis, GRID, Swatch, draw_title, legend, legend_width, series_colour, text, tick_step,
};
use plotters::coord::Shift;
use plotters::prelude::*;

#[derive(Clone, Debug, PartialEq)]
pub(super) struct Cdf {
    pub(super) title: String,
    x_label: String,
    series: Vec<(String, Vec<f64>)>,
    x_max: f64,
}

/// Width of the chart, left of the legend, and the figure's height.
const CHART: (u32, u32) = (560, 440);

/// Empirical CDF of `values` per series, x from 0 to `x_max` (values beyond are off the
/// right edge, so the curve ends below 1).
pub fn cdf(title: &str, x_label: &str, series: &[(String, Vec<f64>)], x_max: f64) -> Figure {
    Figure::from(Plot::Cdf(Cdf {
        title: title.to_string(),
        x_label: x_label.to_string(),
        series: series.to_vec(),
        x_max: x_max.max(1e-9),
    }))
}

impl Cdf {
    fn names(&self) -> Vec<String> {
        self.series.iter().map(|s| s.0.clone()).collect()
    }

    pub(super) fn size(&self) -> (u32, u32) {
        (CHART.0 + legend_width(&self.names(), 160), CHART.1)
    }

    /// The staircase of one series in data coordinates, from (0, 0) to the right edge.
    fn steps(&self, values: &[f64]) -> Vec<(f64, f64)> {
        let mut s: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
        s.sort_by(f64::total_cmp);
        let n = values.len().max(1) as f64;
        let within: Vec<f64> = s.into_iter().filter(|x| *x <= self.x_max).collect();
        let mut pts = vec![(0.0, 0.0)];
        for (i, &x) in within.iter().enumerate() {
            pts.push((x, i as f64 / n));
            pts.push((x, (i + 1) as f64 / n));
        }
        pts.push((self.x_max, within.len() as f64 / n));
        pts
    }

    pub(super) fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> DrawResult<(), DB> {
        let (w, _) = self.size();
        draw_title(root, &self.title, w)?;
        let (chart_area, legend_area) = root.split_horizontally(CHART.0);
        let xs = tick_step(self.x_max, 6);
        // A little room around the data, so curves along the edges stay visible.
        let (x0, y0, y1) = (-0.01 * self.x_max, -0.02, 1.04);
        let mut chart = ChartBuilder::on(&chart_area)
            .margin_top(46)
            .margin_right(16)
            .margin_left(8)
            .margin_bottom(6)
            .x_label_area_size(50)
            .y_label_area_size(56)
            .build_cartesian_2d(
                Axis::stepped(x0, self.x_max, xs),
                Axis::stepped(y0, y1, 0.2),
            )?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .bold_line_style(GRID)
            .light_line_style(TRANSPARENT)
            .label_style(text(11.0))
            .axis_desc_style(text(12.0))
            .x_desc(self.x_label.as_str())
            .y_desc("fraction of frames")
            .draw()?;
        for (k, (_, values)) in self.series.iter().enumerate() {
            chart.draw_series(LineSeries::new(
                self.steps(values),
                series_colour(k).stroke_width(2),
            ))?;
        }
        chart.draw_series(std::iter::once(Rectangle::new(
            [(x0, y0), (self.x_max, y1)],
            BLACK.stroke_width(1),
        )))?;
        legend(&legend_area, (4, 66), &self.names(), Swatch::Line)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_staircase_ends_below_one_when_values_are_off_the_edge() {
        let Plot::Cdf(c) = cdf("t", "x", &[("a".into(), vec![0.5, 0.1, 2.0])], 1.0).plot else {
            unreachable!()
        };
        let pts = c.steps(&c.series[0].1);
        assert_eq!(pts.first(), Some(&(0.0, 0.0)));
        assert_eq!(pts[1..3], [(0.1, 0.0), (0.1, 1.0 / 3.0)]);
        assert_eq!(pts.last(), Some(&(1.0, 2.0 / 3.0)));
    }
}
