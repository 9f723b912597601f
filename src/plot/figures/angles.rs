//! Fig. 4: roll, pitch and yaw against time with the safe set, the bounds and the filter's
//! interventions.

use crate::plot::layout::{self, DrawResult, Figure, Input, Sample};
use crate::plot::style::{self, DASH};
use plotters::coord::Shift;
use plotters::prelude::*;

/// The three angle panels of one drone.
pub struct Angles<'a>(pub &'a Input<'a>);

const AXES: [(&str, &str); 3] = [("roll", "φ"), ("pitch", "θ"), ("yaw", "ψ")];

impl Figure for Angles<'_> {
    fn size(&self) -> (u32, u32) {
        (1400, 1050)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let input = self.0;
        let (plots, legend_area) = layout::page(root, &input.title("attitude and the angle bounds"))?;
        let (d, overlay) = (input.drone, input.overlay);
        let times = style::union(
            style::span(d.state.time_s.iter().copied()),
            overlay.and_then(|o| style::span(o.state.time_s.iter().copied())),
        );
        let x = style::padded(times.unwrap_or((0.0, 1.0)), 0.0, 1e-3);
        let interventions = intervention_times(input);
        let max_norm = interventions.iter().map(|p| p.1).fold(f64::MIN_POSITIVE, f64::max);
        let period = layout::sample_period(&d.state.time_s);
        let panels = plots.split_evenly((3, 1));
        for (i, (panel, (name, symbol))) in panels.iter().zip(AXES).enumerate() {
            let bound = input.opts.bounds_rad[i];
            let own = d.state.column(name).unwrap_or(&[]);
            let other = overlay.and_then(|o| o.state.column(name)).unwrap_or(&[]);
            let extent = style::span(own.iter().chain(other).map(|v| v.abs())).map_or(0.0, |s| s.1);
            let half = (1.15 * extent).max(1.4 * bound).max(1e-3);
            let last = i == AXES.len() - 1;
            let mut chart = ChartBuilder::on(panel)
                .margin(8)
                .margin_right(20)
                .caption(
                    format!("{name} {symbol}   (safe set |{symbol}| ≤ {bound:.3} rad)"),
                    style::caption_font(),
                )
                .x_label_area_size(if last { 50 } else { 28 })
                .y_label_area_size(80)
                .build_cartesian_2d(x.clone(), -half..half)?;
            let (x0, x1) = (x.start, x.end);
            chart.draw_series([
                Rectangle::new([(x0, -bound), (x1, bound)], style::SAFE_FILL.filled()),
                Rectangle::new([(x0, bound), (x1, half)], style::UNSAFE_FILL.filled()),
                Rectangle::new([(x0, -half), (x1, -bound)], style::UNSAFE_FILL.filled()),
            ])?;
            let (xt, yt) = (style::ticks(&x), style::ticks(&(-half..half)));
            let mut mesh = chart.configure_mesh();
            style::house_mesh(&mut mesh);
            mesh.y_desc(format!("{name} [rad]")).x_label_formatter(&xt).y_label_formatter(&yt).y_labels(7);
            if last {
                mesh.x_desc("time [s]");
            }
            mesh.draw()?;
            // Interventions: bars along the bottom of the panel, their height the norm.
            chart.draw_series(interventions.iter().map(|&(t, n)| {
                let top = -half + half * (0.01 + 0.14 * n / max_norm);
                Rectangle::new(
                    [(t - 0.5 * period, -half), (t + 0.5 * period, top)],
                    style::INTERVENTION.filled(),
                )
            }))?;
            for b in [-bound, bound] {
                chart.draw_series(LineSeries::new([(x0, b), (x1, b)], style::solid(style::BOUND, 2)))?;
            }
            for run in style::line_runs(&d.state.time_s, own, &x, &(-half..half)) {
                chart.draw_series(style::segments(&run, style::solid(style::FLOWN, 2)))?;
            }
            if let Some(o) = overlay {
                for run in style::line_runs(&o.state.time_s, other, &x, &(-half..half)) {
                    chart.draw_series(DashedLineSeries::new(
                        run,
                        DASH.0,
                        DASH.1,
                        style::solid(style::OVERLAY, 2),
                    ))?;
                }
            }
        }
        let mut entries = vec![(Sample::Line(style::FLOWN, 2), input.run_label())];
        if overlay.is_some() {
            entries.push((Sample::Dashed(style::OVERLAY, 2), input.overlay_label()));
        }
        entries.extend([
            (Sample::Line(style::BOUND, 2), "bound of the safe set".to_owned()),
            (Sample::Box(style::SAFE_FILL), "safe states".to_owned()),
            (Sample::Box(style::UNSAFE_FILL), "constraint violated".to_owned()),
        ]);
        if let Some((_, t, _)) = d.intervention() {
            let n = interventions.len();
            entries.push((
                Sample::Box(style::INTERVENTION),
                format!("filter intervenes: {n} of {} steps", t.len()),
            ));
            entries.push((Sample::Text, format!("(bar height ∝ norm, max {max_norm:.3} N)")));
        }
        layout::legend(&legend_area, &entries)
    }
}

/// `(time \[s\], norm \[N\])` where the filter's intervention norm exceeds the threshold.
fn intervention_times(input: &Input<'_>) -> Vec<(f64, f64)> {
    let Some((_, t, norm)) = input.drone.intervention() else {
        return Vec::new();
    };
    let threshold = input.opts.intervention_threshold_n;
    t.iter().zip(norm).filter(|(t, n)| t.is_finite() && **n > threshold).map(|(t, n)| (*t, *n)).collect()
}
