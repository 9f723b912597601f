//! Fig. 5c: the position trajectory in 3D with the walls (and what the top view shares).

use crate::plot::data::{DroneData, SceneBox, TimedPath};
use crate::plot::layout::{self, DrawResult, Figure, Input, Sample};
use crate::plot::marks;
use crate::plot::style::{self, DASH};
use plotters::coord::{CoordTranslate, Shift};
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use std::ops::Range;

/// The 3D position trajectory of one drone among the walls.
pub struct Position3d<'a>(pub &'a Input<'a>);

pub(super) type P3 = [f64; 3];

/// Positions `[x, y, z]` of a reference series, finite samples only.
pub(super) fn reference_positions(s: &crate::plot::data::Series) -> Vec<P3> {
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
    let mut points: Vec<P3> = input.drone.positions().1;
    points.extend(input.overlay.map(|o| o.positions().1).unwrap_or_default());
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

/// The planned paths to draw. Each is an adopted RRT* plan, from the reference where it was
/// adopted to the goal (the planner logs a path only when it replaces the trajectory).
pub(super) struct Paths<'a> {
    /// The first plan (from the start), drawn dotted.
    pub first: Option<&'a TimedPath>,
    /// The plans adopted between the first and the last, faint.
    pub between: &'a [TimedPath],
    /// The last plan adopted (the one the drone flew to the goal), or the reference without a
    /// planner.
    pub last: Option<Vec<P3>>,
    /// Legend label of `last`.
    pub label: String,
}

pub(super) fn paths(d: &DroneData) -> Paths<'_> {
    let plans = &d.planned_paths;
    match plans.len() {
        0 => {
            let r = reference_positions(&d.reference);
            Paths {
                first: None,
                between: &[],
                last: (!r.is_empty()).then_some(r),
                label: "reference (planned)".into(),
            }
        }
        1 => Paths {
            first: None,
            between: &[],
            last: Some(plans[0].points.clone()),
            label: format!("RRT* plan (t = {:.1} s)", plans[0].time_s),
        },
        n => Paths {
            first: Some(&plans[0]),
            between: &plans[1..n - 1],
            last: Some(plans[n - 1].points.clone()),
            label: format!("last plan, adopted at {:.1} s", plans[n - 1].time_s),
        },
    }
}

pub(super) fn legend_entries(input: &Input<'_>, p: &Paths<'_>) -> Vec<(Sample, String)> {
    let mut e = input.run_entries(3);
    if let Some(first) = p.first {
        e.push((Sample::Dashed(style::PLANNED, 1), format!("first RRT* plan (t = {:.1} s)", first.time_s)));
    }
    if !p.between.is_empty() {
        e.push((Sample::Dashed(style::EARLIER, 1), format!("{} plans adopted between", p.between.len())));
    }
    if p.last.is_some() {
        e.push((Sample::Dashed(style::PLANNED, 2), p.label.clone()));
        if p.first.is_some() {
            e.push((Sample::Text, "(each plan: reference → goal)".to_owned()));
        }
    }
    if !input.run.scene.obstacles.is_empty() {
        e.push((Sample::Box(style::WALL), "walls".to_owned()));
    }
    if input.run.scene.room.is_some() {
        e.push((Sample::Line(style::ROOM, 1), "room".to_owned()));
    }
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
            pb.yaw = 1.2;
            pb.pitch = 0.4;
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
        // Axis names beside the tick labels plotters draws at this view: x along the top right
        // edge, y along the front, z up the right.
        let (xm, ym, zm) = (0.5 * (x.start + x.end), 0.5 * (y.start + y.end), 0.5 * (z.start + z.end));
        let (dy, dz) = (y.end - y.start, z.end - z.start);
        let font = style::axis_font();
        chart.draw_series([
            Text::new("x [m]", (xm, z.end + 0.12 * dz, y.start - 0.12 * dy), font.clone()),
            Text::new("y [m]", (x.end + 0.12 * (x.end - x.start), z.start, ym), font.clone()),
            Text::new("z [m]", (x.end, zm, y.start - 0.13 * dy), font.clone()),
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
        // Depth cues (the view looks along the walls, not through them): the walls' footprints and the trajectory's shadow on the floor, and drop
        // lines from the trajectory to the floor every few seconds.
        let floor = z.start;
        let on_floor = |p: &P3| (p[0], floor, p[1]);
        for b in &input.run.scene.obstacles {
            let (lo, hi) = (b.min(), b.max());
            let foot = [[lo[0], lo[1], 0.0], [hi[0], lo[1], 0.0], [hi[0], hi[1], 0.0], [lo[0], hi[1], 0.0]];
            let foot: Vec<_> = foot.iter().map(on_floor).collect();
            chart.draw_series([Polygon::new(foot, style::WALL.mix(0.45))])?;
        }
        let (times, flown) = input.drone.positions();
        let shadow: Vec<_> = style::decimate(&flown, span).iter().map(on_floor).collect();
        chart.draw_series(style::segments(&shadow, style::solid(SHADOW, 2)))?;
        let duration = times.last().copied().unwrap_or(1.0) - times.first().copied().unwrap_or(0.0);
        let every = marks::arrow_every_s(duration);
        let mut next = times.first().copied().unwrap_or(0.0);
        for (t, q) in times.iter().zip(&flown) {
            if *t >= next {
                chart.draw_series([PathElement::new(vec![v(q), on_floor(q)], style::solid(SHADOW, 1))])?;
                next += every;
            }
        }
        let p = paths(input.drone);
        draw_paths(chart.plotting_area(), &p, v)?;
        let plot = chart.plotting_area();
        if let Some(o) = input.overlay {
            let (ot, op) = o.positions();
            let pts: Vec<_> = style::decimate(&op, span).iter().map(v).collect();
            layout::draw_line(plot, &pts, input.overlay_look(), 2)?;
            let all: Vec<_> = op.iter().map(v).collect();
            marks::draw_arrows(plot, &ot, &all, every, input.overlay_look().color)?;
        }
        let flown_3d: Vec<_> = style::decimate(&flown, span).iter().map(v).collect();
        layout::draw_line(plot, &flown_3d, input.run_look(), 3)?;
        let all: Vec<_> = flown.iter().map(v).collect();
        marks::draw_arrows(plot, &times, &all, every, input.run_look().color)?;
        if let (Some(first), Some(last)) = (flown.first(), flown.last()) {
            marks::draw_ends(plot, v(first), v(last))?;
        }
        let mut entries = legend_entries(input, &p);
        entries.push((Sample::Line(SHADOW, 2), "shadow on the floor; drop".to_owned()));
        entries.push((Sample::Text, format!("lines and arrows every {every} s")));
        entries.push((Sample::Text, "ring: start, square: end".to_owned()));
        layout::legend(&legend_area, &entries)
    }
}

/// Colour of the trajectory's shadow and drop lines in the 3D view.
const SHADOW: RGBColor = RGBColor(150, 150, 150);

/// Draws the plans of `p` (first dotted, those between faint, the last dashed) through `proj`.
pub(super) fn draw_paths<DB: DrawingBackend, CT: CoordTranslate>(
    area: &DrawingArea<DB, CT>,
    p: &Paths<'_>,
    proj: impl Fn(&P3) -> CT::From,
) -> DrawResult<DB>
where
    CT::From: Clone,
{
    for between in p.between {
        let pts: Vec<_> = between.points.iter().map(&proj).collect();
        area.draw(&DashedPathElement::new(pts, 6, 5, style::solid(style::EARLIER, 1)))?;
    }
    if let Some(first) = p.first {
        let pts: Vec<_> = first.points.iter().map(&proj).collect();
        area.draw(&DashedPathElement::new(pts, 3, 4, style::solid(style::PLANNED, 1)))?;
    }
    if let Some(last) = &p.last {
        let pts: Vec<_> = last.iter().map(&proj).collect();
        area.draw(&DashedPathElement::new(pts, DASH.0, DASH.1, style::solid(style::PLANNED, 2)))?;
    }
    Ok(())
}
