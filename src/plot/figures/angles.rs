//! Fig. 4: roll, pitch and yaw against time with the safe set and the bounds, and under them,
//! once, the filter's intervention ‖u_safe − u_des‖ on a scale of its own.

use super::time_panel::{Panel, draw_panel, time_range};
use crate::plot::layout::{self, Area, DrawResult, Figure, Input, Sample};
use crate::plot::style;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::ops::Range;

/// The three angle panels of one drone and its intervention panel.
pub struct Angles<'a>(pub &'a Input<'a>);

const AXES: [(&str, &str); 3] = [("roll", "φ"), ("pitch", "θ"), ("yaw", "ψ")];

impl Figure for Angles<'_> {
    fn size(&self) -> (u32, u32) {
        (1400, 1200)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let input = self.0;
        let (plots, legend_area) =
            layout::page(root, &input.title("attitude, the angle bounds, the filter"))?;
        let (d, overlay) = (input.drone, input.overlay);
        let x = time_range(input);
        let has_filter = d.intervention().is_some();
        let (angle_area, filter_area) = if has_filter {
            let (_, h) = plots.dim_in_pixel();
            let (a, b) = plots.split_vertically(h * 3 / 4);
            (a, Some(b))
        } else {
            (plots, None)
        };
        for (i, (panel, (name, symbol))) in angle_area.split_evenly((3, 1)).iter().zip(AXES).enumerate() {
            let bound = input.opts.bounds_rad[i];
            let p = Panel {
                caption: format!("{name} {symbol}   (constraint |{symbol}| ≤ {bound:.3} rad)"),
                y_desc: format!("{name} [rad]"),
                own: d.attitude(i),
                other: overlay.map(|o| o.attitude(i)),
                bound: Some(bound),
                terminal: None,
                time_axis: i == 2 && filter_area.is_none(),
            };
            draw_panel(panel, input, &x, &p)?;
        }
        let mut entries = input.run_entries(2);
        entries.extend([
            (Sample::Line(style::BOUND, 2), "bound of the constraint set".to_owned()),
            (Sample::Box(style::SAFE_FILL), "safe states".to_owned()),
            (Sample::Box(style::UNSAFE_FILL), "constraint violated".to_owned()),
        ]);
        if let Some(area) = &filter_area {
            let (steps, total) = draw_interventions(area, input, &x)?;
            entries.push((Sample::Box(style::INTERVENTION), "filter intervention (bottom)".to_owned()));
            entries.push((Sample::Text, format!("on {steps} of {total} steps")));
        }
        layout::legend(&legend_area, &entries)
    }
}

/// The intervention norm per step as bars from zero; returns (steps intervened, steps).
fn draw_interventions<DB: DrawingBackend>(
    area: &Area<DB>,
    input: &Input<'_>,
    x: &Range<f64>,
) -> Result<(usize, usize), layout::DrawError<DB>> {
    let Some((field, t, norm)) = input.drone.intervention() else {
        return Ok((0, 0));
    };
    let threshold = input.opts.intervention_threshold_n;
    let bars: Vec<(f64, f64)> =
        t.iter().zip(norm).filter(|(t, n)| t.is_finite() && **n > threshold).map(|(t, n)| (*t, *n)).collect();
    let max = bars.iter().map(|b| b.1).fold(0.0, f64::max);
    let y = 0.0..(1.1 * max).max(1e-4);
    let mut chart = ChartBuilder::on(area)
        .margin(8)
        .margin_right(20)
        .caption(
            format!("safety-filter intervention ‖u_safe − u_des‖ (log field {field})"),
            style::caption_font(),
        )
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(x.clone(), y.clone())?;
    let (xt, yt) = (style::ticks(x), style::ticks(&y));
    let mut mesh = chart.configure_mesh();
    style::house_mesh(&mut mesh);
    mesh.y_desc("intervention [N]")
        .x_desc("time [s]")
        .x_label_formatter(&xt)
        .y_label_formatter(&yt)
        .y_labels(4);
    mesh.draw()?;
    let half = 0.5 * layout::sample_period(t);
    chart.draw_series(
        bars.iter()
            .map(|&(t, n)| Rectangle::new([(t - half, 0.0), (t + half, n)], style::INTERVENTION.filled())),
    )?;
    Ok((bars.len(), t.len()))
}
