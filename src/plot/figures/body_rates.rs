//! The body rates p, q, r against time: the other half of the paper's safe set ("in terms of
//! angles and angular velocities"), with the constraint set's rate bounds when the scenario has
//! them and the terminal set's rate bound when the run had a filter.

use super::time_panel::{Panel, draw_panel, time_range};
use crate::plot::layout::{self, DrawResult, Figure, Input, Sample};
use crate::plot::style;
use plotters::coord::Shift;
use plotters::prelude::*;

/// The three body-rate panels of one drone.
pub struct BodyRates<'a>(pub &'a Input<'a>);

const AXES: [(&str, &str); 3] = [("p", "roll rate"), ("q", "pitch rate"), ("r", "yaw rate")];

impl Figure for BodyRates<'_> {
    fn size(&self) -> (u32, u32) {
        (1400, 1050)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let input = self.0;
        let (plots, legend_area) = layout::page(root, &input.title("body rates and their bounds"))?;
        let (d, overlay) = (input.drone, input.overlay);
        let x = time_range(input);
        let opts = input.opts;
        let terminal = opts.terminal_set.as_ref().filter(|_| d.filtered());
        for (i, (panel, (name, what))) in plots.split_evenly((3, 1)).iter().zip(AXES).enumerate() {
            let bound = opts.body_rate_bounds_radps.map(|b| b[i]);
            let limits = match (bound, terminal) {
                (Some(b), _) => format!("   (constraint |{name}| ≤ {b:.2} rad/s)"),
                (None, Some(t)) => {
                    format!("   (no rate constraint; S_T: |{name}| ≤ {:.2} rad/s)", t.body_rate_radps[i])
                }
                (None, None) => "   (no rate constraint)".to_owned(),
            };
            let p = Panel {
                caption: format!("{what} {name}{limits}"),
                y_desc: format!("{name} [rad/s]"),
                own: d.body_rate(i),
                other: overlay.map(|o| o.body_rate(i)),
                bound,
                terminal: terminal.map(|t| t.body_rate_radps[i]),
                time_axis: i == 2,
            };
            draw_panel(panel, input, &x, &p)?;
        }
        let mut entries = input.run_entries(2);
        if opts.body_rate_bounds_radps.is_some() {
            entries.push((Sample::Line(style::BOUND, 2), "bound of the constraint set".to_owned()));
            entries.push((Sample::Box(style::SAFE_FILL), "safe states".to_owned()));
        }
        if terminal.is_some() {
            entries.push((Sample::Dashed(style::TERMINAL, 2), "terminal set S_T: the bound".to_owned()));
            entries.push((Sample::Text, "every plan meets at its end".to_owned()));
            entries.push((Sample::Text, "(not a bound on the flight)".to_owned()));
        }
        layout::legend(&legend_area, &entries)
    }
}
