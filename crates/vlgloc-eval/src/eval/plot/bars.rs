//! Mean ± std as grouped bars: one group per environment, one bar per method, like the
//! paper's table.

use super::figure::{DrawResult, Figure, Plot};
use super::style::{
    Axis, GRID, Swatch, draw_title, legend, legend_width, series_colour, text, tick_step,
};
use plotters::coord::Shift;
use plotters::prelude::*;

#[derive(Clone, Debug, PartialEq)]
pub(super) struct Bars {
    pub(super) title: String,
    y_label: String,
    groups: Vec<String>,
    series: Vec<String>,
    /// `values[s][g]`: (mean, std) of series `s` in group `g`.
    values: Vec<Vec<(f64, f64)>>,
}

const HEIGHT: u32 = 440;

/// Mean ± std bars: one group per entry of `groups`, one bar per series in each group.
/// `values[s][g]` is `(mean, std)` of series `s` in group `g` (NaN: no bar).
pub fn grouped_bars(
    title: &str,
    y_label: &str,
    groups: &[String],
    series: &[String],
    values: &[Vec<(f64, f64)>],
) -> Figure {
    Figure::from(Plot::Bars(Bars {
        title: title.to_string(),
        y_label: y_label.to_string(),
        groups: groups.to_vec(),
        series: series.to_vec(),
        values: values.to_vec(),
    }))
}

impl Bars {
    /// Width of the chart, left of the legend: about 22 px per bar and 30 between groups.
    fn chart_width(&self) -> u32 {
        let per_group = self.series.len() as f64 * 22.0 + 30.0;
        (120.0 + self.groups.len() as f64 * per_group).max(560.0) as u32
    }

    pub(super) fn size(&self) -> (u32, u32) {
        (self.chart_width() + legend_width(&self.series, 140), HEIGHT)
    }

    /// The top of the highest error bar, plus 5 %.
    fn y_max(&self) -> f64 {
        self.values
            .iter()
            .flatten()
            .filter(|(m, _)| m.is_finite())
            .map(|(m, s)| m + if s.is_finite() { *s } else { 0.0 })
            .fold(0.0, f64::max)
            .max(1e-6)
            * 1.05
    }

    pub(super) fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> DrawResult<(), DB> {
        let (w, _) = self.size();
        draw_title(root, &self.title, w)?;
        let (chart_area, legend_area) = root.split_horizontally(self.chart_width());
        let n_groups = self.groups.len().max(1);
        let y_max = self.y_max();
        let ys = tick_step(y_max, 5);
        let names = (0..n_groups)
            .map(|g| {
                (
                    g as f64 + 0.5,
                    self.groups.get(g).cloned().unwrap_or_default(),
                )
            })
            .collect();
        let mut chart = ChartBuilder::on(&chart_area)
            .margin_top(46)
            .margin_right(16)
            .margin_left(8)
            .margin_bottom(20)
            .x_label_area_size(30)
            .y_label_area_size(56)
            .build_cartesian_2d(
                Axis::labelled(0.0, n_groups as f64, names),
                Axis::stepped(0.0, y_max, ys),
            )?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .bold_line_style(GRID)
            .light_line_style(TRANSPARENT)
            .label_style(text(11.0))
            .axis_desc_style(text(12.0))
            .y_desc(self.y_label.as_str())
            .draw()?;
        // Each group keeps 10 % free on either side; its bars share the rest.
        let bar_w = 0.8 / self.series.len().max(1) as f64;
        let gap = bar_w * 0.05;
        // Caps of the error bars: 8 px wide whatever the bar width.
        let px_per_unit = chart.plotting_area().dim_in_pixel().0 as f64 / n_groups as f64;
        let cap = (4.0 / px_per_unit).min(bar_w * 0.4);
        for (s, vals) in self.values.iter().enumerate() {
            let colour = series_colour(s);
            for (g, &(m, sd)) in vals.iter().enumerate().take(n_groups) {
                if !m.is_finite() {
                    continue;
                }
                let x0 = g as f64 + 0.1 + s as f64 * bar_w;
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(x0 + gap, 0.0), (x0 + bar_w - gap, m)],
                    colour.filled(),
                )))?;
                if sd.is_finite() && sd > 0.0 {
                    let cx = x0 + bar_w / 2.0;
                    let (lo, hi) = ((m - sd).max(0.0), m + sd);
                    chart.draw_series([
                        PathElement::new(vec![(cx, lo), (cx, hi)], BLACK.stroke_width(1)),
                        PathElement::new(
                            vec![(cx - cap, hi), (cx + cap, hi)],
                            BLACK.stroke_width(1),
                        ),
                    ])?;
                }
            }
        }
        chart.draw_series(std::iter::once(Rectangle::new(
            [(0.0, 0.0), (n_groups as f64, y_max)],
            BLACK.stroke_width(1),
        )))?;
        legend(&legend_area, (4, 66), &self.series, Swatch::Block)
    }
}
