//! Fig. 5a,b: the velocity trajectory in the XY and XZ planes.

use crate::plot::data::DroneData;
use crate::plot::layout::{self, DrawResult, Figure, Input, Sample};
use crate::plot::marks;
use crate::plot::style::{self, DASH};
use plotters::coord::Shift;
use plotters::prelude::*;

/// Which velocity plane.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Plane {
    /// vx against vy.
    Xy,
    /// vx against vz.
    Xz,
}

impl Plane {
    /// Index of the vertical axis' velocity (vy 1, vz 2).
    fn axis(self) -> usize {
        match self {
            Plane::Xy => 1,
            Plane::Xz => 2,
        }
    }

    fn vertical(self) -> &'static str {
        match self {
            Plane::Xy => "vy",
            Plane::Xz => "vz",
        }
    }
}

/// Arrowheads along each velocity trajectory.
const ARROWS: usize = 14;

/// The velocity trajectory of one drone in one plane.
pub struct Velocity<'a>(pub &'a Input<'a>, pub Plane);

/// `(vx, v)` of `d`'s state (or reference), in log order, where both are finite.
fn plane_points(d: &DroneData, plane: Plane, reference: bool) -> Vec<(f64, f64)> {
    let (h, v) = if reference {
        (d.reference_velocity(0), d.reference_velocity(plane.axis()))
    } else {
        (d.velocity(0), d.velocity(plane.axis()))
    };
    h.values
        .iter()
        .zip(v.values)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(a, b)| (*a, *b))
        .collect()
}

impl Figure for Velocity<'_> {
    fn size(&self) -> (u32, u32) {
        (1250, 900)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let (input, plane) = (self.0, self.1);
        let v = plane.vertical();
        let name = match plane {
            Plane::Xy => "velocity in the XY plane",
            Plane::Xz => "velocity in the XZ plane",
        };
        let (area, legend_area) = layout::page(root, &input.title(name))?;
        let (d, overlay) = (input.drone, input.overlay);
        let flown = plane_points(d, plane, false);
        let reference = plane_points(d, plane, true);
        let other = overlay.map(|o| plane_points(o, plane, false));
        let limits = input.opts.drones.get(&d.name);
        let speed = limits.and_then(|l| l.max_speed_mps);
        let terminal = input.opts.terminal_set.as_ref().filter(|_| d.filtered()).map(|t| t.speed_mps);
        let box_of = |b: [f64; 3]| (b[0], b[plane.axis()]);
        let c_box = input.opts.velocity_bounds_mps.map(box_of);
        let mut all: Vec<(f64, f64)> = flown.iter().chain(&reference).copied().collect();
        all.extend(other.iter().flat_map(|o| o.iter().copied()));
        let vertical_speed = if plane == Plane::Xy { 1.0 } else { 0.0 };
        all.extend(speed.map(|s| [(-s, -s * vertical_speed), (s, s * vertical_speed)]).into_iter().flatten());
        all.extend(c_box.map(|(a, b)| [(-a, -b), (a, b)]).into_iter().flatten());
        let x = style::padded(style::span(all.iter().map(|p| p.0)).unwrap_or((-0.1, 0.1)), 0.06, 0.02);
        let y = style::padded(style::span(all.iter().map(|p| p.1)).unwrap_or((-0.1, 0.1)), 0.06, 0.02);
        let (w, h) = area.dim_in_pixel();
        let (x, y) = style::equal_aspect(x, y, w.saturating_sub(85 + 40), h.saturating_sub(55 + 30));
        let (xt, yt) = (style::ticks(&x), style::ticks(&y));
        let mut chart = ChartBuilder::on(&area)
            .margin(15)
            .margin_right(25)
            .x_label_area_size(55)
            .y_label_area_size(85)
            .build_cartesian_2d(x.clone(), y.clone())?;
        style::house_mesh(&mut chart.configure_mesh())
            .x_desc("vx [m/s]")
            .y_desc(format!("{v} [m/s]"))
            .x_label_formatter(&xt)
            .y_label_formatter(&yt)
            .draw()?;
        let mut entries = input.run_entries(2);
        if let Some(s) = speed {
            let inside = |p: &(f64, f64)| if y.contains(&p.1) { *p } else { (f64::NAN, f64::NAN) };
            let ring: Vec<(f64, f64)> = marks::circle((0.0, 0.0), s).iter().map(inside).collect();
            let (rx, ry): (Vec<f64>, Vec<f64>) = ring.into_iter().unzip();
            for run in style::runs(&rx, &ry) {
                chart.draw_series(DashedLineSeries::new(run, 8, 5, style::solid(BLACK, 1)))?;
            }
            entries.push((Sample::Dashed(BLACK, 1), format!("speed limit of the reference {s} m/s")));
        }
        if let Some((a, b)) = c_box {
            let outline = vec![(-a, -b), (a, -b), (a, b), (-a, b), (-a, -b)];
            chart.draw_series([PathElement::new(outline, style::solid(style::BOUND, 2))])?;
            entries.push((Sample::Line(style::BOUND, 2), format!("velocity bound |vx| ≤ {a}, |{v}| ≤ {b}")));
        }
        if let Some(t) = terminal {
            let (a, b) = box_of(t);
            let outline = vec![(-a, -b), (a, -b), (a, b), (-a, b), (-a, -b)];
            chart.draw_series(DashedLineSeries::new(outline, 6, 4, style::solid(style::TERMINAL, 2)))?;
            entries.push((Sample::Dashed(style::TERMINAL, 2), format!("terminal set S_T (|v| ≤ {a} m/s)")));
        }
        for run in style::line_runs(
            &reference.iter().map(|p| p.0).collect::<Vec<_>>(),
            &reference.iter().map(|p| p.1).collect::<Vec<_>>(),
            &x,
            &y,
        ) {
            chart.draw_series(DashedLineSeries::new(
                run,
                DASH.0,
                DASH.1,
                style::PLANNED.mix(0.55).stroke_width(1),
            ))?;
        }
        entries.push((Sample::Dashed(RGBColor(110, 110, 110), 1), "reference (planned)".to_owned()));
        let plot = chart.plotting_area();
        let line = |pts: &[(f64, f64)]| {
            let (a, b): (Vec<f64>, Vec<f64>) = pts.iter().copied().unzip();
            style::line_runs(&a, &b, &x, &y).concat()
        };
        layout::draw_line(plot, &line(&flown), input.run_look(), 2)?;
        if let Some(op) = &other {
            layout::draw_line(plot, &line(op), input.overlay_look(), 2)?;
            marks::draw_arrows_along(plot, op, ARROWS, input.overlay_look().color)?;
        }
        marks::draw_arrows_along(plot, &flown, ARROWS, input.run_look().color)?;
        if let Some((_, t, norm)) = d.intervention() {
            let threshold = input.opts.intervention_threshold_n;
            let n = norm.iter().filter(|n| **n > threshold).count();
            entries.push((Sample::Text, format!("filter intervened on {n} of {} steps", t.len())));
        }
        if let (Some(&first), Some(&last)) = (flown.first(), flown.last()) {
            marks::draw_ends(chart.plotting_area(), first, last)?;
        }
        entries.push((Sample::Text, "arrows: direction of time".to_owned()));
        entries.push((Sample::Text, "ring: start, square: end".to_owned()));
        layout::legend(&legend_area, &entries)
    }
}
