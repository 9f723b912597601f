//! The safety filter's solve time per step, on a log scale, with its median.

use crate::plot::layout::{self, DrawResult, Figure, Input, Sample};
use crate::plot::style;
use plotters::coord::Shift;
use plotters::prelude::*;

/// Solve time against time; drawn only when the log has a filter channel with a solve field.
pub struct SolveTimes<'a>(pub &'a Input<'a>);

impl SolveTimes<'_> {
    /// Whether there is anything to draw.
    pub fn available(input: &Input<'_>) -> bool {
        input.drone.solve_time().is_some_and(|(_, _, v)| v.iter().any(|v| v.is_finite() && *v > 0.0))
    }
}

/// Unit of a field from its name's suffix (`solve_us` -> "µs").
fn unit(field: &str) -> &'static str {
    match field.rsplit('_').next() {
        Some("us") => "µs",
        Some("ms") => "ms",
        Some("ns") => "ns",
        Some("s") => "s",
        _ => "as logged",
    }
}

impl Figure for SolveTimes<'_> {
    fn size(&self) -> (u32, u32) {
        (1300, 750)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let input = self.0;
        let (area, legend_area) = layout::page(root, &input.title("safety-filter solve time per step"))?;
        let Some((field, t, values)) = input.drone.solve_time() else {
            return Ok(());
        };
        let points: Vec<(f64, f64)> = t
            .iter()
            .zip(values)
            .filter(|(t, v)| t.is_finite() && v.is_finite() && **v > 0.0)
            .map(|(t, v)| (*t, *v))
            .collect();
        let mut sorted: Vec<f64> = points.iter().map(|p| p.1).collect();
        sorted.sort_by(f64::total_cmp);
        let median = sorted.get(sorted.len() / 2).copied().unwrap_or(1.0);
        let (lo, hi) = (sorted.first().copied().unwrap_or(1.0), sorted.last().copied().unwrap_or(1.0));
        let x = style::padded(style::span(points.iter().map(|p| p.0)).unwrap_or((0.0, 1.0)), 0.01, 1e-3);
        let y = (lo / 1.5)..(hi * 1.5).max(lo * 10.0);
        let u = unit(field);
        let xt = style::ticks(&x);
        let mut chart = ChartBuilder::on(&area)
            .margin(15)
            .margin_right(25)
            .x_label_area_size(55)
            .y_label_area_size(90)
            .build_cartesian_2d(x.clone(), y.log_scale())?;
        chart
            .configure_mesh()
            .x_desc("time [s]")
            .y_desc(format!("solve time [{u}] (log scale)"))
            .axis_desc_style(style::axis_font())
            .label_style(style::label_font())
            .light_line_style(BLACK.mix(0.04))
            .bold_line_style(BLACK.mix(0.12))
            .x_label_formatter(&xt)
            .y_label_formatter(&style::log_ticks)
            .draw()?;
        chart.draw_series(points.iter().map(|&p| Circle::new(p, 2, style::FILTERED.mix(0.7).filled())))?;
        chart.draw_series(LineSeries::new(
            [(x.start, median), (x.end, median)],
            style::solid(style::BOUND, 2),
        ))?;
        let p90 = sorted.get(sorted.len() * 9 / 10).copied().unwrap_or(median);
        let entries = vec![
            (Sample::Dot(style::FILTERED), format!("{field}, {} steps", points.len())),
            (Sample::Line(style::BOUND, 2), format!("median {median:.1} {u}")),
            (Sample::Text, format!("p90 {p90:.1} {u}")),
            (Sample::Text, format!("max {hi:.1} {u}")),
            (Sample::Text, "(wall-clock: machine-dependent)".to_owned()),
        ];
        layout::legend(&legend_area, &entries)
    }
}
