//! One panel of a quantity against time with its bound (the angle and body-rate figures): the
//! safe band shaded green, beyond it red, the bound as a line, the terminal set's bound dashed.

use crate::plot::layout::{self, Area, DrawResult, Input};
use crate::plot::quantities::Trace;
use crate::plot::style;
use plotters::prelude::*;
use std::ops::Range;

/// What one panel shows.
pub struct Panel<'a> {
    /// Caption above the panel.
    pub caption: String,
    /// Description of the y axis, with its unit.
    pub y_desc: String,
    /// The run's series and the overlay's.
    pub own: Trace<'a>,
    /// The overlay's series of the same field.
    pub other: Option<Trace<'a>>,
    /// |value| bound of the constraint set, if any.
    pub bound: Option<f64>,
    /// |value| bound of the terminal set, if any.
    pub terminal: Option<f64>,
    /// Whether the time axis is described under this panel.
    pub time_axis: bool,
}

/// The time axis of a figure: the run's and the overlay's state times.
pub fn time_range(input: &Input<'_>) -> Range<f64> {
    let span = |t: &[f64]| style::span(t.iter().copied());
    let times =
        style::union(span(&input.drone.state.time_s), input.overlay.and_then(|o| span(&o.state.time_s)));
    style::padded(times.unwrap_or((0.0, 1.0)), 0.0, 1e-3)
}

/// Draws `p` on `area` over the times `x`.
pub fn draw_panel<DB: DrawingBackend>(
    area: &Area<DB>,
    input: &Input<'_>,
    x: &Range<f64>,
    p: &Panel<'_>,
) -> DrawResult<DB> {
    let values = p.own.values.iter().chain(p.other.iter().flat_map(|o| o.values));
    let extent = style::span(values.map(|v| v.abs())).map_or(0.0, |s| s.1);
    let limit = p.bound.or(p.terminal).unwrap_or(0.0);
    let half = (1.15 * extent).max(1.4 * limit).max(1e-3);
    let y = -half..half;
    let mut chart = ChartBuilder::on(area)
        .margin(8)
        .margin_right(20)
        .caption(&p.caption, style::caption_font())
        .x_label_area_size(if p.time_axis { 50 } else { 28 })
        .y_label_area_size(80)
        .build_cartesian_2d(x.clone(), y.clone())?;
    let (x0, x1) = (x.start, x.end);
    if let Some(b) = p.bound {
        chart.draw_series([
            Rectangle::new([(x0, -b), (x1, b)], style::SAFE_FILL.filled()),
            Rectangle::new([(x0, b), (x1, half)], style::UNSAFE_FILL.filled()),
            Rectangle::new([(x0, -half), (x1, -b)], style::UNSAFE_FILL.filled()),
        ])?;
    }
    let (xt, yt) = (style::ticks(x), style::ticks(&y));
    let mut mesh = chart.configure_mesh();
    style::house_mesh(&mut mesh);
    mesh.y_desc(&p.y_desc).x_label_formatter(&xt).y_label_formatter(&yt).y_labels(7);
    if p.time_axis {
        mesh.x_desc("time [s]");
    }
    mesh.draw()?;
    for b in p.bound.map_or(vec![], |b| vec![-b, b]) {
        chart.draw_series(LineSeries::new([(x0, b), (x1, b)], style::solid(style::BOUND, 2)))?;
    }
    for t in p.terminal.map_or(vec![], |t| vec![-t, t]) {
        let line = style::solid(style::TERMINAL, 2);
        chart.draw_series(DashedLineSeries::new([(x0, t), (x1, t)], 12, 6, line))?;
    }
    let area = chart.plotting_area();
    for run in style::line_runs(p.own.time_s, p.own.values, x, &y) {
        layout::draw_line(area, &run, input.run_look(), 2)?;
    }
    if let Some(o) = &p.other {
        for run in style::line_runs(o.time_s, o.values, x, &y) {
            layout::draw_line(area, &run, input.overlay_look(), 2)?;
        }
    }
    Ok(())
}
