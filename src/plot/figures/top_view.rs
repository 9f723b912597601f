//! Fig. 6: the trajectory from the top, with the walls, the room, the zones the plant, the
//! filter and the planner keep the drone's centre out of around every obstacle, the vehicle at
//! true size along its trajectory, and the filter's corridor planes.

use super::position::{P3, bounds, draw_paths, legend_entries, paths, top};
use crate::plot::DroneLimits;
use crate::plot::data::SceneBox;
use crate::plot::layout::{self, DrawResult, Figure, Input, Sample};
use crate::plot::marks;
use crate::plot::style;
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
        // The zones around every wall where the drone's centre must not be, widest first: the
        // planner's radius, the filter's, the vehicle's (closer is a collision).
        let limits = input.opts.drones.get(&input.drone.name);
        if let Some(l) = limits {
            let zones =
                [(l.planner_m, PLANNER_ZONE), (l.filter_m, FILTER_ZONE), (Some(l.vehicle_m), CONTACT_ZONE)];
            for (r, color) in zones {
                let Some(r) = r else { continue };
                chart.draw_series(
                    input
                        .run
                        .scene
                        .obstacles
                        .iter()
                        .map(|b| Polygon::new(grown_outline(b, r), color.filled())),
                )?;
            }
        }
        chart.draw_series(input.run.scene.obstacles.iter().map(|b| {
            let (lo, hi) = (b.min(), b.max());
            Rectangle::new([(lo[0], lo[1]), (hi[0], hi[1])], style::WALL.filled())
        }))?;
        for corridor in &input.drone.corridors {
            chart.draw_series(corridor.points.chunks_exact(2).map(|s| {
                PathElement::new(vec![(s[0][0], s[0][1]), (s[1][0], s[1][1])], style::solid(FILTER, 2))
            }))?;
        }
        let p = paths(input.drone);
        let xy = |q: &P3| (q[0], q[1]);
        draw_paths(chart.plotting_area(), &p, xy)?;
        let plot = chart.plotting_area();
        let (times, positions) = input.drone.positions();
        let duration = times.last().copied().unwrap_or(1.0) - times.first().copied().unwrap_or(0.0);
        let every = marks::arrow_every_s(duration);
        let flat: Vec<(f64, f64)> = positions.iter().map(xy).collect();
        if let Some(l) = limits {
            // The vehicle at true size (equal aspect), every `every` s and at the end.
            let mut next = times.first().copied().unwrap_or(0.0);
            let at_size = times.iter().zip(&flat).filter(|(t, _)| {
                let due = **t >= next;
                if due {
                    next += every;
                }
                due
            });
            let discs: Vec<(f64, f64)> = at_size.map(|(_, q)| *q).chain(flat.last().copied()).collect();
            let color = input.run_look().color;
            for q in &discs {
                plot.draw(&Polygon::new(marks::circle(*q, l.vehicle_m), color.mix(0.25)))?;
                plot.draw(&PathElement::new(marks::circle(*q, l.vehicle_m), style::solid(color, 1)))?;
            }
        }
        if let Some(o) = input.overlay {
            let (ot, op) = o.positions();
            let pts: Vec<_> = style::decimate(&top(&op), span).into_iter().map(|[a, b]| (a, b)).collect();
            layout::draw_line(plot, &pts, input.overlay_look(), 2)?;
            let all: Vec<_> = op.iter().map(xy).collect();
            marks::draw_arrows(plot, &ot, &all, every, input.overlay_look().color)?;
        }
        let flown: Vec<(f64, f64)> =
            style::decimate(&top(&positions), span).into_iter().map(|[a, b]| (a, b)).collect();
        layout::draw_line(plot, &flown, input.run_look(), 3)?;
        marks::draw_arrows(plot, &times, &flat, every, input.run_look().color)?;
        if let (Some(&first), Some(&last)) = (flat.first(), flat.last()) {
            marks::draw_ends(plot, first, last)?;
        }
        let mut entries = legend_entries(input, &p);
        entries.extend(limit_entries(limits, input, every));
        layout::legend(&legend_area, &entries)
    }
}

/// Fill of the zone within the vehicle's radius of a wall (a collision).
const CONTACT_ZONE: RGBColor = RGBColor(232, 170, 140);
/// Fill of the zone within the filter's radius.
const FILTER_ZONE: RGBColor = RGBColor(190, 228, 195);
/// Fill of the zone within the planner's radius.
const PLANNER_ZONE: RGBColor = RGBColor(228, 228, 228);

/// Legend entries of the zones, the vehicle discs and the corridor.
fn limit_entries(l: Option<&DroneLimits>, input: &Input<'_>, every: f64) -> Vec<(Sample, String)> {
    let mut e = Vec::new();
    if let Some(l) = l {
        e.push((Sample::Dot(input.run_look().color), format!("vehicle, radius {} m,", l.vehicle_m)));
        e.push((Sample::Text, format!("every {every} s; arrows: time")));
        if !input.run.scene.obstacles.is_empty() {
            e.push((Sample::Text, "centre of the drone kept out of:".to_owned()));
            e.push((Sample::Box(CONTACT_ZONE), format!("{} m: contact (collision)", l.vehicle_m)));
            if let Some(r) = l.filter_m {
                e.push((Sample::Box(FILTER_ZONE), format!("{r:.3} m: filter radius")));
            }
            if let Some(r) = l.planner_m {
                e.push((Sample::Box(PLANNER_ZONE), format!("{r:.3} m: planner radius")));
            }
        }
    }
    if !input.drone.corridors.is_empty() {
        e.push((
            Sample::Line(FILTER, 2),
            format!("filter corridor planes (every {} s)", crate::plot::CORRIDOR_SAMPLE_S),
        ));
    }
    e.push((Sample::Text, "ring: start, square: end".to_owned()));
    e
}
