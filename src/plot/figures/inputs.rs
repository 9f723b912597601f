//! The motor inputs: the controller's u_des and the applied u_safe per motor against time,
//! within the motors' thrust bounds (the input set U).

use super::time_panel::time_range;
use crate::plot::layout::{self, DrawResult, Figure, Input, Look, Sample};
use crate::plot::quantities::Motor;
use crate::plot::style;
use plotters::coord::Shift;
use plotters::prelude::*;

/// Four panels, one per motor, u_des and u_safe.
pub struct Inputs<'a>(pub &'a Input<'a>);

impl Figure for Inputs<'_> {
    fn size(&self) -> (u32, u32) {
        (1400, 1100)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let input = self.0;
        let d = input.drone;
        let (plots, legend_area) = layout::page(root, &input.title("motor thrusts, desired and applied"))?;
        let x = time_range(input);
        let bounds = input.opts.drones.get(&d.name).and_then(|l| l.motor_thrust_n);
        // One thrust scale for all panels, bounds included: the motors are compared at a glance.
        let mut all: Vec<f64> = (0..4)
            .flat_map(|m| [Motor::Desired, Motor::Applied].map(|w| d.motor_thrust(m, w)))
            .flat_map(|t| t.values.iter().copied())
            .collect();
        all.extend(bounds.map(|(lo, hi)| [lo, hi]).into_iter().flatten());
        let y = style::padded(style::span(all).unwrap_or((0.0, 0.1)), 0.05, 1e-3);
        let desired = Look { color: style::BARE, dashed: true };
        let applied = Look { color: if d.filtered() { style::FILTERED } else { style::BARE }, dashed: false };
        for (i, panel) in plots.split_evenly((4, 1)).iter().enumerate() {
            let last = i == 3;
            let mut chart = ChartBuilder::on(panel)
                .margin(8)
                .margin_right(20)
                .caption(format!("motor {}", i + 1), style::caption_font())
                .x_label_area_size(if last { 50 } else { 28 })
                .y_label_area_size(85)
                .build_cartesian_2d(x.clone(), y.clone())?;
            let (xt, yt) = (style::ticks(&x), style::ticks(&y));
            let mut mesh = chart.configure_mesh();
            style::house_mesh(&mut mesh);
            mesh.y_desc(format!("f{} [N]", i + 1)).x_label_formatter(&xt).y_label_formatter(&yt).y_labels(5);
            if last {
                mesh.x_desc("time [s]");
            }
            mesh.draw()?;
            for b in bounds.map(|(lo, hi)| [lo, hi]).into_iter().flatten() {
                chart.draw_series(LineSeries::new(
                    [(x.start, b), (x.end, b)],
                    style::solid(style::BOUND, 2),
                ))?;
            }
            let plot = chart.plotting_area();
            let applied_trace = d.motor_thrust(i, Motor::Applied);
            for run in style::line_runs(applied_trace.time_s, applied_trace.values, &x, &y) {
                layout::draw_line(plot, &run, applied, 2)?;
            }
            let desired_trace = d.motor_thrust(i, Motor::Desired);
            for run in style::line_runs(desired_trace.time_s, desired_trace.values, &x, &y) {
                layout::draw_line(plot, &run, desired, 2)?;
            }
        }
        let mut entries = vec![
            (applied.sample(2), "u_safe (applied)".to_owned()),
            (desired.sample(2), "u_des (LQR)".to_owned()),
        ];
        if !d.filtered() {
            entries.push((Sample::Text, "no filter: u_safe = u_des".to_owned()));
        }
        if let Some((lo, hi)) = bounds {
            entries.push((Sample::Line(style::BOUND, 2), format!("motor bounds (U) {lo:.4}..{hi:.4} N")));
        }
        layout::legend(&legend_area, &entries)
    }
}
