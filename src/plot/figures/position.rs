//! Fig. 5c: the position trajectory in 3D with the walls (and what the top view shares).

use crate::plot::data::{DroneData, SceneBox, TimedPath};
use crate::plot::layout::{self, DrawResult, Figure, Input, Sample};
use crate::plot::style::{self, DASH};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::ops::Range;

/// The 3D position trajectory of one drone among the walls.
pub struct Position3d<'a>(pub &'a Input<'a>);

pub(super) type P3 = [f64; 3];

/// Positions `[x, y, z]` of a state or reference series, finite samples only.
pub(super) fn positions(s: &crate::plot::data::Series) -> Vec<P3> {
    let (Some(x), Some(y), Some(z)) = (s.column("x"), s.column("y"), s.column("z")) else {
        return Vec::new();
    };
    x.iter()
        .zip(y)
        .zip(z)
        .map(|((x, y), z)| [*x, *y, *z])
        .filter(|p| p.iter().all(|v| v.is_finite()))
        .collect()
}

/// The x-y part of `points`.
pub(super) fn top(points: &[P3]) -> Vec<[f64; 2]> {
    points.iter().map(|p| [p[0], p[1]]).collect()
}

/// The bounds of the scene: the room if drawn, else everything plotted, padded.
pub(super) fn bounds(input: &Input<'_>) -> [Range<f64>; 3] {
    let mut points: Vec<P3> = positions(&input.drone.state);
    points.extend(input.overlay.map(|o| positions(&o.state)).unwrap_or_default());
    points.extend(input.drone.planned_paths.iter().flat_map(|p| p.points.iter().copied()));
    if let Some((lo, hi)) = input.run.scene.room {
        points.extend([lo, hi]);
    } else {
        for o in &input.run.scene.obstacles {
            points.extend([o.min(), o.max()]);
        }
    }
    std::array::from_fn(|i| {
        let pad = if input.run.scene.room.is_some() { 0.02 } else { 0.08 };
        style::padded(style::span(points.iter().map(|p| p[i])).unwrap_or((-1.0, 1.0)), pad, 0.1)
    })
}

/// The planned paths to draw: the earlier ones and the latest, or the reference when the run
/// had no planner.
pub(super) struct Paths<'a> {
    pub earlier: &'a [TimedPath],
    pub latest: Option<Vec<P3>>,
    pub label: &'static str,
}

pub(super) fn paths(d: &DroneData) -> Paths<'_> {
    match d.planned_paths.split_last() {
        Some((last, earlier)) => {
            Paths { earlier, latest: Some(last.points.clone()), label: "RRT* path (latest)" }
        }
        None => {
            let r = positions(&d.reference);
            Paths { earlier: &[], latest: (!r.is_empty()).then_some(r), label: "reference (planned)" }
        }
    }
}

pub(super) fn legend_entries(input: &Input<'_>, p: &Paths<'_>) -> Vec<(Sample, String)> {
    let mut e = vec![(Sample::Line(style::FLOWN, 2), input.run_label())];
    if input.overlay.is_some() {
        e.push((Sample::Dashed(style::OVERLAY, 2), input.overlay_label()));
    }
    if p.latest.is_some() {
        e.push((Sample::Dashed(style::PLANNED, 2), p.label.to_owned()));
    }
    if !p.earlier.is_empty() {
        e.push((Sample::Dashed(style::EARLIER, 1), format!("earlier RRT* paths ({})", p.earlier.len())));
    }
    if !input.run.scene.obstacles.is_empty() {
        e.push((Sample::Box(style::WALL), "walls".to_owned()));
    }
    if input.run.scene.room.is_some() {
        e.push((Sample::Line(style::ROOM, 1), "room".to_owned()));
    }
    e.push((Sample::Dot(BLACK), "start (dot), end (cross)".to_owned()));
    e
}

/// The 12 edges of a box as pairs of corners.
fn box_edges(lo: P3, hi: P3) -> Vec<[P3; 2]> {
    let corner = |i: usize| -> P3 { std::array::from_fn(|k| if i & (1 << k) == 0 { lo[k] } else { hi[k] }) };
    let mut edges = Vec::with_capacity(12);
    for i in 0..8 {
        for bit in [1, 2, 4] {
            if i & bit == 0 {
                edges.push([corner(i), corner(i | bit)]);
            }
        }
    }
    edges
}

/// The 6 faces of a box as quadrilaterals.
fn box_faces(b: &SceneBox) -> Vec<[P3; 4]> {
    let (lo, hi) = (b.min(), b.max());
    let mut faces = Vec::with_capacity(6);
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        for side in [lo[axis], hi[axis]] {
            let at = |a: f64, b: f64| -> P3 {
                let mut p = [0.0; 3];
                p[axis] = side;
                p[u] = a;
                p[v] = b;
                p
            };
            faces.push([at(lo[u], lo[v]), at(hi[u], lo[v]), at(hi[u], hi[v]), at(lo[u], hi[v])]);
        }
    }
    faces
}

impl Figure for Position3d<'_> {
    fn size(&self) -> (u32, u32) {
        (1300, 950)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let input = self.0;
        let (area, legend_area) = layout::page(root, &input.title("3D position trajectory"))?;
        let [x, y, z] = bounds(input);
        let span = [x.end - x.start, y.end - y.start, z.end - z.start];
        // plotters' 3D y axis is vertical: plot (x, z, y).
        let v = |p: &P3| (p[0], p[2], p[1]);
        let mut chart =
            ChartBuilder::on(&area).margin(20).build_cartesian_3d(x.clone(), z.clone(), y.clone())?;
        chart.with_projection(|mut pb| {
            pb.yaw = 0.6;
            pb.pitch = 0.5;
            pb.scale = 0.85;
            pb.into_matrix()
        });
        chart
            .configure_axes()
            .label_style(style::label_font())
            .light_grid_style(BLACK.mix(0.05))
            .bold_grid_style(BLACK.mix(0.15))
            .max_light_lines(1)
            .x_formatter(&|x| format!("{x:.1}"))
            .y_formatter(&|x| format!("{x:.1}"))
            .z_formatter(&|x| format!("{x:.1}"))
            .draw()?;
        // Axis names at the ends of the axes' label rows.
        let (xm, ym) = (0.5 * (x.start + x.end), 0.5 * (y.start + y.end));
        let font = style::axis_font();
        chart.draw_series([
            Text::new("x [m]", (xm, z.start, y.end + 0.14 * (y.end - y.start)), font.clone()),
            Text::new("y [m]", (x.end + 0.12 * (x.end - x.start), z.start, ym), font.clone()),
            Text::new("z [m]", (x.start, z.end + 0.06 * (z.end - z.start), y.end), font.clone()),
        ])?;
        if let Some((lo, hi)) = input.run.scene.room {
            chart.draw_series(
                box_edges(lo, hi)
                    .into_iter()
                    .map(|e| PathElement::new(vec![v(&e[0]), v(&e[1])], style::ROOM.mix(0.6))),
            )?;
        }
        for b in &input.run.scene.obstacles {
            chart.draw_series(
                box_faces(b)
                    .into_iter()
                    .map(|f| Polygon::new(f.iter().map(v).collect::<Vec<_>>(), style::WALL.mix(0.12))),
            )?;
            chart.draw_series(
                box_edges(b.min(), b.max())
                    .into_iter()
                    .map(|e| PathElement::new(vec![v(&e[0]), v(&e[1])], style::solid(style::WALL, 1))),
            )?;
        }
        let p = paths(input.drone);
        for earlier in p.earlier {
            let pts: Vec<_> = earlier.points.iter().map(v).collect();
            chart.draw_series(DashedLineSeries::new(pts, 6, 5, style::solid(style::EARLIER, 1)))?;
        }
        if let Some(latest) = &p.latest {
            let pts: Vec<_> = latest.iter().map(v).collect();
            chart.draw_series(DashedLineSeries::new(pts, DASH.0, DASH.1, style::solid(style::PLANNED, 2)))?;
        }
        let flown = style::decimate(&positions(&input.drone.state), span);
        let flown_3d: Vec<_> = flown.iter().map(v).collect();
        chart.draw_series(style::segments(&flown_3d, style::solid(style::FLOWN, 3)))?;
        if let Some(o) = input.overlay {
            let pts: Vec<_> = style::decimate(&positions(&o.state), span).iter().map(v).collect();
            chart.draw_series(DashedLineSeries::new(pts, DASH.0, DASH.1, style::solid(style::OVERLAY, 2)))?;
        }
        if let (Some(first), Some(last)) = (flown.first(), flown.last()) {
            chart.draw_series([Circle::new(v(first), 6, BLACK.filled())])?;
            chart.draw_series([Cross::new(v(last), 8, BLACK.stroke_width(3))])?;
        }
        layout::legend(&legend_area, &legend_entries(input, &p))
    }
}
