//! Fig. 6: the trajectory from the top, with the walls, the room, the clearances the plant, the
//! filter and the planner keep around every obstacle, and the filter's corridor planes.

use super::position::{P3, bounds, legend_entries, paths, positions, top};
use crate::plot::DroneClearances;
use crate::plot::data::SceneBox;
use crate::plot::layout::{self, DrawResult, Figure, Input, Sample};
use crate::plot::style::{self, DASH};
use plotters::coord::Shift;
use plotters::prelude::*;

/// The top view (x-y) of the trajectory, the walls and the room.
pub struct TopView<'a>(pub &'a Input<'a>);

/// Colour of the filter's radius and corridor.
const FILTER: RGBColor = RGBColor(40, 160, 80);

/// The outline (x-y) of a box grown by `r` \[m\]: a rectangle with rounded corners.
fn grown_outline(b: &SceneBox, r: f64) -> Vec<(f64, f64)> {
    let (lo, hi) = (b.min(), b.max());
    let corners = [(hi[0], hi[1], 0.0), (lo[0], hi[1], 0.5), (lo[0], lo[1], 1.0), (hi[0], lo[1], 1.5)];
    let mut out = Vec::with_capacity(4 * 9 + 1);
    for (cx, cy, start) in corners {
        for k in 0..=8 {
            let a = std::f64::consts::PI * (start + 0.5 * k as f64 / 8.0);
            out.push((cx + r * a.cos(), cy + r * a.sin()));
        }
    }
    out.push(out[0]);
    out
}

impl Figure for TopView<'_> {
    fn size(&self) -> (u32, u32) {
        (1300, 950)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let input = self.0;
        let (area, legend_area) = layout::page(root, &input.title("position, top view"))?;
        let [x, y, _] = bounds(input);
        let (w, h) = area.dim_in_pixel();
        let (x_label, y_label, margin) = (55, 80, 15);
        let (x, y) = style::equal_aspect(
            x,
            y,
            w.saturating_sub(y_label + 2 * margin),
            h.saturating_sub(x_label + 2 * margin),
        );
        let (xt, yt) = (style::ticks(&x), style::ticks(&y));
        let span = [x.end - x.start, y.end - y.start];
        let mut chart = ChartBuilder::on(&area)
            .margin(margin)
            .x_label_area_size(x_label)
            .y_label_area_size(y_label)
            .build_cartesian_2d(x, y)?;
        style::house_mesh(&mut chart.configure_mesh())
            .x_desc("x [m]")
            .y_desc("y [m]")
            .x_label_formatter(&xt)
            .y_label_formatter(&yt)
            .draw()?;
        if let Some((lo, hi)) = input.run.scene.room {
            let outline =
                vec![(lo[0], lo[1]), (hi[0], lo[1]), (hi[0], hi[1]), (lo[0], hi[1]), (lo[0], lo[1])];
            chart.draw_series([PathElement::new(outline, style::solid(style::ROOM, 2))])?;
        }
        chart.draw_series(input.run.scene.obstacles.iter().map(|b| {
            let (lo, hi) = (b.min(), b.max());
            Rectangle::new([(lo[0], lo[1]), (hi[0], hi[1])], style::WALL.mix(0.85).filled())
        }))?;
        let clearances = input.opts.clearances.get(&input.drone.name);
        if let Some(c) = clearances {
            for b in &input.run.scene.obstacles {
                chart.draw_series([PathElement::new(
                    grown_outline(b, c.vehicle_m),
                    style::solid(style::WALL, 1),
                )])?;
                if let Some(r) = c.filter_m {
                    chart.draw_series([PathElement::new(grown_outline(b, r), style::solid(FILTER, 1))])?;
                }
                if let Some(r) = c.planner_m {
                    let pts = grown_outline(b, r);
                    chart.draw_series(DashedLineSeries::new(pts, 4, 4, style::solid(style::EARLIER, 1)))?;
                }
            }
        }
        for corridor in &input.drone.corridors {
            chart.draw_series(corridor.points.chunks_exact(2).map(|s| {
                PathElement::new(vec![(s[0][0], s[0][1]), (s[1][0], s[1][1])], style::solid(FILTER, 2))
            }))?;
        }
        let p = paths(input.drone);
        let xy = |q: &P3| (q[0], q[1]);
        for earlier in p.earlier {
            let pts: Vec<_> = earlier.points.iter().map(xy).collect();
            chart.draw_series(DashedLineSeries::new(pts, 6, 5, style::solid(style::EARLIER, 1)))?;
        }
        if let Some(latest) = &p.latest {
            let pts: Vec<_> = latest.iter().map(xy).collect();
            chart.draw_series(DashedLineSeries::new(pts, DASH.0, DASH.1, style::solid(style::PLANNED, 2)))?;
        }
        let flown: Vec<(f64, f64)> = style::decimate(&top(&positions(&input.drone.state)), span)
            .into_iter()
            .map(|[a, b]| (a, b))
            .collect();
        chart.draw_series(style::segments(&flown, style::solid(style::FLOWN, 3)))?;
        if let Some(o) = input.overlay {
            let pts: Vec<_> =
                style::decimate(&top(&positions(&o.state)), span).into_iter().map(|[a, b]| (a, b)).collect();
            chart.draw_series(DashedLineSeries::new(pts, DASH.0, DASH.1, style::solid(style::OVERLAY, 2)))?;
        }
        if let (Some(&first), Some(&last)) = (flown.first(), flown.last()) {
            chart.draw_series([Circle::new(first, 6, BLACK.filled())])?;
            chart.draw_series([Cross::new(last, 8, BLACK.stroke_width(3))])?;
        }
        let mut entries = legend_entries(input, &p);
        entries.extend(clearance_entries(clearances, input));
        layout::legend(&legend_area, &entries)
    }
}

/// Legend entries of the clearance outlines and the corridor.
fn clearance_entries(c: Option<&DroneClearances>, input: &Input<'_>) -> Vec<(Sample, String)> {
    let mut e = Vec::new();
    if let Some(c) = c.filter(|_| !input.run.scene.obstacles.is_empty()) {
        e.push((Sample::Line(style::WALL, 1), format!("vehicle radius {} m (contact)", c.vehicle_m)));
        if let Some(r) = c.filter_m {
            e.push((Sample::Line(FILTER, 1), format!("filter radius {r:.3} m")));
        }
        if let Some(r) = c.planner_m {
            e.push((Sample::Dashed(style::EARLIER, 1), format!("planner radius {r:.3} m")));
        }
    }
    if !input.drone.corridors.is_empty() {
        e.push((
            Sample::Line(FILTER, 2),
            format!("filter corridor planes (every {} s)", crate::plot::CORRIDOR_SAMPLE_S),
        ));
    }
    e
}
