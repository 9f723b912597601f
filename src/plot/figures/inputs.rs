//! The motor inputs: the controller's u_des and the applied u_safe per motor against time.

use crate::plot::layout::{self, DrawResult, Figure, Input, Sample};
use crate::plot::style::{self, DASH};
use plotters::coord::Shift;
use plotters::prelude::*;

/// Four panels, one per motor, u_des and u_safe.
pub struct Inputs<'a>(pub &'a Input<'a>);

const MOTORS: [&str; 4] = ["f1", "f2", "f3", "f4"];

impl Figure for Inputs<'_> {
    fn size(&self) -> (u32, u32) {
        (1400, 1100)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let input = self.0;
        let d = input.drone;
        let (plots, legend_area) = layout::page(root, &input.title("motor thrusts, desired and applied"))?;
        let times = style::union(
            style::span(d.u_des.time_s.iter().copied()),
            style::span(d.u_safe.time_s.iter().copied()),
        );
        let x = style::padded(times.unwrap_or((0.0, 1.0)), 0.0, 1e-3);
        let values = |m: &str| {
            let des = d.u_des.column(m).unwrap_or(&[]);
            let safe = d.u_safe.column(m).unwrap_or(&[]);
            des.iter().chain(safe).copied().collect::<Vec<f64>>()
        };
        // One thrust scale for all panels: the motors are compared at a glance.
        let all: Vec<f64> = MOTORS.iter().flat_map(|m| values(m)).collect();
        let y = style::padded(style::span(all).unwrap_or((0.0, 0.1)), 0.05, 1e-3);
        let panels = plots.split_evenly((4, 1));
        for (i, (panel, motor)) in panels.iter().zip(MOTORS).enumerate() {
            let last = i == MOTORS.len() - 1;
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
            mesh.y_desc(format!("{motor} [N]")).x_label_formatter(&xt).y_label_formatter(&yt).y_labels(5);
            if last {
                mesh.x_desc("time [s]");
            }
            mesh.draw()?;
            let color = style::MOTORS[i];
            if let Some(safe) = d.u_safe.column(motor) {
                for run in style::line_runs(&d.u_safe.time_s, safe, &x, &y) {
                    chart.draw_series(style::segments(&run, style::solid(color, 2)))?;
                }
            }
            if let Some(des) = d.u_des.column(motor) {
                for run in style::line_runs(&d.u_des.time_s, des, &x, &y) {
                    chart.draw_series(DashedLineSeries::new(run, DASH.0, DASH.1, style::solid(BLACK, 1)))?;
                }
            }
        }
        let mut entries: Vec<(Sample, String)> = (0..4)
            .map(|i| (Sample::Line(style::MOTORS[i], 2), format!("u_safe f{} (applied)", i + 1)))
            .collect();
        entries.push((Sample::Dashed(BLACK, 1), "u_des (LQR)".to_owned()));
        layout::legend(&legend_area, &entries)
    }
}
