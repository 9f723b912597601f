//! Fig. 5a,b: the velocity trajectory in the XY and XZ planes.

use crate::plot::data::DroneData;
use crate::plot::layout::{self, DrawResult, Figure, Input, Sample};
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
    fn vertical(self) -> &'static str {
        match self {
            Plane::Xy => "vy",
            Plane::Xz => "vz",
        }
    }
}

/// The velocity trajectory of one drone in one plane.
pub struct Velocity<'a>(pub &'a Input<'a>, pub Plane);

impl Figure for Velocity<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 850)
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
        let sets: Vec<(&[f64], &[f64])> = [Some(d), overlay]
            .into_iter()
            .flatten()
            .flat_map(|dd| [columns(&dd.state, v), columns(&dd.reference, v)])
            .collect();
        let xs = style::span(sets.iter().flat_map(|(a, _)| a.iter().copied()));
        let ys = style::span(sets.iter().flat_map(|(_, b)| b.iter().copied()));
        let x = style::padded(xs.unwrap_or((-0.1, 0.1)), 0.06, 0.02);
        let y = style::padded(ys.unwrap_or((-0.1, 0.1)), 0.06, 0.02);
        let (xt, yt) = (style::ticks(&x), style::ticks(&y));
        let diag = (x.end - x.start, y.end - y.start);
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
        let (rx, ry) = columns(&d.reference, v);
        for run in style::line_runs(rx, ry, &x, &y) {
            chart.draw_series(DashedLineSeries::new(
                run,
                DASH.0,
                DASH.1,
                style::PLANNED.mix(0.55).stroke_width(1),
            ))?;
        }
        let (sx, sy) = columns(&d.state, v);
        for run in style::line_runs(sx, sy, &x, &y) {
            chart.draw_series(style::segments(&run, style::solid(style::FLOWN, 2)))?;
        }
        if let Some(o) = overlay {
            let (ox, oy) = columns(&o.state, v);
            for run in style::line_runs(ox, oy, &x, &y) {
                chart.draw_series(DashedLineSeries::new(
                    run,
                    DASH.0,
                    DASH.1,
                    style::solid(style::OVERLAY, 2),
                ))?;
            }
        }
        let marked = intervention_points(input, d, v);
        chart.draw_series(
            spread(&marked, diag).into_iter().map(|p| Circle::new(p, 3, style::INTERVENTION.filled())),
        )?;
        let ends = style::runs(sx, sy).concat();
        if let (Some(&first), Some(&last)) = (ends.first(), ends.last()) {
            chart.draw_series([Circle::new(first, 6, BLACK.filled())])?;
            chart.draw_series([Cross::new(last, 8, BLACK.stroke_width(3))])?;
        }
        let mut entries = vec![(Sample::Line(style::FLOWN, 2), input.run_label())];
        if overlay.is_some() {
            entries.push((Sample::Dashed(style::OVERLAY, 2), input.overlay_label()));
        }
        entries.push((Sample::Dashed(RGBColor(110, 110, 110), 1), "reference (planned)".to_owned()));
        if d.intervention().is_some() {
            let n = d.intervention().map_or(0, |i| i.1.len());
            entries.push((
                Sample::Dot(style::INTERVENTION),
                format!("filter intervenes ({} of {n} steps)", marked.len()),
            ));
        }
        entries.push((Sample::Dot(BLACK), "start (dot), end (cross)".to_owned()));
        layout::legend(&legend_area, &entries)
    }
}

/// `(vx, v)` columns of a state or reference series (empty if absent).
fn columns<'s>(s: &'s crate::plot::data::Series, v: &str) -> (&'s [f64], &'s [f64]) {
    let (x, y) = (s.column("vx").unwrap_or(&[]), s.column(v).unwrap_or(&[]));
    let n = x.len().min(y.len());
    (&x[..n], &y[..n])
}

/// The drone's `(vx, v)` at the samples where the filter intervened.
fn intervention_points(input: &Input<'_>, d: &DroneData, v: &str) -> Vec<(f64, f64)> {
    let Some((_, t, norm)) = d.intervention() else {
        return Vec::new();
    };
    let threshold = input.opts.intervention_threshold_n;
    let (sx, sy) = columns(&d.state, v);
    let times: Vec<f64> = t.iter().zip(norm).filter(|(_, n)| **n > threshold).map(|(t, _)| *t).collect();
    // State and filter are logged at the same steps; match by time.
    let mut out = Vec::with_capacity(times.len());
    let mut j = 0;
    for t in times {
        while j < d.state.time_s.len() && d.state.time_s[j] < t - 1e-9 {
            j += 1;
        }
        if j < sx.len() && (d.state.time_s[j] - t).abs() < 1e-6 && sx[j].is_finite() && sy[j].is_finite() {
            out.push((sx[j], sy[j]));
        }
    }
    out
}

/// The points of `points` at least 2 % of the axes (`span` = widths of the x and y ranges) from
/// the previously kept one: markers that do not hide the line.
fn spread(points: &[(f64, f64)], span: (f64, f64)) -> Vec<(f64, f64)> {
    let mut kept: Vec<(f64, f64)> = Vec::new();
    for &p in points {
        let far = kept.last().is_none_or(|q| {
            let (dx, dy) = ((p.0 - q.0) / span.0, (p.1 - q.1) / span.1);
            dx * dx + dy * dy > 0.02 * 0.02
        });
        if far {
            kept.push(p);
        }
    }
    kept
}
