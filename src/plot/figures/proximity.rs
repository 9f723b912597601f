//! How close the drone came: its separation from the nearest other drone and its clearance from
//! the nearest wall or box against time, with contact (a gap of 0) and the near-miss threshold.

use super::time_panel::time_range;
use crate::plot::layout::{self, Area, DrawResult, Figure, Input, Sample};
use crate::plot::quantities::{Gap, Trace};
use crate::plot::style;
use plotters::coord::Shift;
use plotters::prelude::*;
use safeflight_mission::proximity::DEFAULT_NEAR_MISS_M;
use std::ops::Range;

/// One panel per logged gap (the separation only with other drones); drawn only when the log
/// has the drone's `/<drone>/proximity` record.
pub struct Proximity<'a>(pub &'a Input<'a>);

impl Proximity<'_> {
    /// Whether there is anything to draw.
    pub fn available(input: &Input<'_>) -> bool {
        input.drone.gap(Gap::Clearance).is_some() || input.drone.gap(Gap::Separation).is_some()
    }
}

/// The smallest finite value of a trace and its time.
fn minimum(t: &Trace<'_>) -> Option<(f64, f64)> {
    t.time_s.iter().zip(t.values).filter(|(_, v)| v.is_finite()).fold(None, |best, (t, v)| match best {
        Some((_, b)) if b <= *v => best,
        _ => Some((*t, *v)),
    })
}

impl Figure for Proximity<'_> {
    fn size(&self) -> (u32, u32) {
        (1300, 900)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let input = self.0;
        let (plots, legend_area) =
            layout::page(root, &input.title("separation and clearance (sphere gaps)"))?;
        let x = time_range(input);
        let panels: Vec<(Gap, &str)> = [
            (Gap::Separation, "separation: gap to the nearest other drone"),
            (Gap::Clearance, "clearance: gap to the nearest wall or box"),
        ]
        .into_iter()
        .filter(|(g, _)| input.drone.gap(*g).is_some())
        .collect();
        let areas = plots.split_evenly((panels.len().max(1), 1));
        let mut entries = input.run_entries(2);
        for (i, ((gap, caption), area)) in panels.iter().zip(&areas).enumerate() {
            let own = input.drone.gap(*gap).expect("filtered above");
            let other = input.overlay.and_then(|o| o.gap(*gap));
            draw_gap(area, input, &x, caption, &own, other.as_ref(), i + 1 == panels.len())?;
            if let Some((t, v)) = minimum(&own) {
                let what = if *gap == Gap::Separation { "separation" } else { "clearance" };
                entries
                    .push((Sample::Dot(input.run_look().color), format!("min {what} {v:.3} m at {t:.2} s")));
            }
        }
        entries.push((Sample::Line(style::BOUND, 2), "contact (gap 0)".to_owned()));
        entries.push((
            Sample::Dashed(style::TERMINAL, 2),
            format!("near miss below {DEFAULT_NEAR_MISS_M} m (default)"),
        ));
        layout::legend(&legend_area, &entries)
    }
}

/// One gap against time on `area`: the contact line, the threshold, the run and its overlay,
/// the run's minimum as a dot.
fn draw_gap<DB: DrawingBackend>(
    area: &Area<DB>,
    input: &Input<'_>,
    x: &Range<f64>,
    caption: &str,
    own: &Trace<'_>,
    other: Option<&Trace<'_>>,
    time_axis: bool,
) -> DrawResult<DB> {
    let values = own.values.iter().chain(other.iter().flat_map(|o| o.values)).copied();
    let (lo, hi) = style::span(values.chain([0.0, DEFAULT_NEAR_MISS_M])).unwrap_or((0.0, 1.0));
    let y = style::padded((lo, hi), 0.06, 1e-3);
    let mut chart = ChartBuilder::on(area)
        .margin(8)
        .margin_right(20)
        .caption(caption, style::caption_font())
        .x_label_area_size(if time_axis { 50 } else { 28 })
        .y_label_area_size(80)
        .build_cartesian_2d(x.clone(), y.clone())?;
    let (xt, yt) = (style::ticks(x), style::ticks(&y));
    let mut mesh = chart.configure_mesh();
    style::house_mesh(&mut mesh);
    mesh.y_desc("gap [m]").x_label_formatter(&xt).y_label_formatter(&yt).y_labels(6);
    if time_axis {
        mesh.x_desc("time [s]");
    }
    mesh.draw()?;
    let (x0, x1) = (x.start, x.end);
    chart.draw_series([Rectangle::new([(x0, y.start), (x1, 0.0)], style::UNSAFE_FILL.filled())])?;
    chart.draw_series(LineSeries::new([(x0, 0.0), (x1, 0.0)], style::solid(style::BOUND, 2)))?;
    let threshold = [(x0, DEFAULT_NEAR_MISS_M), (x1, DEFAULT_NEAR_MISS_M)];
    chart.draw_series(DashedLineSeries::new(threshold, 12, 6, style::solid(style::TERMINAL, 2)))?;
    let plot = chart.plotting_area();
    for run in style::line_runs(own.time_s, own.values, x, &y) {
        layout::draw_line(plot, &run, input.run_look(), 2)?;
    }
    if let Some(o) = other {
        for run in style::line_runs(o.time_s, o.values, x, &y) {
            layout::draw_line(plot, &run, input.overlay_look(), 2)?;
        }
    }
    if let Some(p) = minimum(own) {
        plot.draw(&Circle::new(p, 5, input.run_look().color.filled()))?;
    }
    Ok(())
}
