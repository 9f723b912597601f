//! Marks drawn on a trajectory in any chart (2D or 3D): the direction of time as arrowheads,
//! and start and end markers that stay visible when they fall on the same point.

use super::layout::DrawResult;
use plotters::coord::CoordTranslate;
use plotters::prelude::*;

/// Radius of the start ring [px].
pub const START_RING_PX: i32 = 10;
/// Half size of the end square [px].
pub const END_SQUARE_PX: i32 = 4;

/// A spacing of arrows that gives about ten over `duration_s`: 0.5, 1, 2, 5, 10, 20, ... s.
pub fn arrow_every_s(duration_s: f64) -> f64 {
    let rough = (duration_s / 10.0).max(1e-3);
    let decade = 10f64.powf(rough.log10().floor());
    [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * decade).find(|s| *s >= rough).unwrap_or(10.0 * decade)
}

/// Arrowheads along `points` (sampled at `times` \[s\]) every `every_s`, pointing where the
/// trajectory goes (its direction over ±0.1 s, in pixels); none where it barely moves.
pub fn draw_arrows<DB: DrawingBackend, CT: CoordTranslate>(
    area: &DrawingArea<DB, CT>,
    times: &[f64],
    points: &[CT::From],
    every_s: f64,
    color: RGBColor,
) -> DrawResult<DB>
where
    CT::From: Clone,
{
    let n = times.len().min(points.len());
    let Some(&t0) = times.first() else {
        return Ok(());
    };
    let index_at = |t: f64| times[..n].partition_point(|s| *s < t).min(n - 1);
    let mut k = 1.0;
    while t0 + k * every_s <= times[n - 1] {
        let t = t0 + k * every_s;
        k += 1.0;
        let (a, i, b) = (index_at(t - 0.1), index_at(t), index_at(t + 0.1));
        let (pa, pb) = (area.map_coordinate(&points[a]), area.map_coordinate(&points[b]));
        let (dx, dy) = (f64::from(pb.0 - pa.0), f64::from(pb.1 - pa.1));
        let len = dx.hypot(dy);
        if len < 3.0 {
            continue;
        }
        draw_head(area, points[i].clone(), dx, dy, color)?;
    }
    Ok(())
}

/// `count` arrowheads spread evenly along the drawn length of `points` (in pixels), pointing
/// where the trajectory goes: the direction of time on a phase plot, where a trajectory can
/// move fast through one region and linger in another.
pub fn draw_arrows_along<DB: DrawingBackend, CT: CoordTranslate>(
    area: &DrawingArea<DB, CT>,
    points: &[CT::From],
    count: usize,
    color: RGBColor,
) -> DrawResult<DB>
where
    CT::From: Clone,
{
    let px: Vec<(f64, f64)> =
        points.iter().map(|p| area.map_coordinate(p)).map(|(x, y)| (f64::from(x), f64::from(y))).collect();
    let mut length = vec![0.0; px.len()];
    for i in 1..px.len() {
        length[i] = length[i - 1] + (px[i].0 - px[i - 1].0).hypot(px[i].1 - px[i - 1].1);
    }
    let total = length.last().copied().unwrap_or(0.0);
    if total < 30.0 {
        return Ok(());
    }
    for k in 1..=count {
        let at = total * k as f64 / (count + 1) as f64;
        let i = length.partition_point(|l| *l < at).min(px.len() - 1);
        let before = length.partition_point(|l| *l < at - 6.0).min(i);
        let after = length.partition_point(|l| *l < at + 6.0).min(px.len() - 1);
        let (dx, dy) = (px[after].0 - px[before].0, px[after].1 - px[before].1);
        draw_head(area, points[i].clone(), dx, dy, color)?;
    }
    Ok(())
}

/// One arrowhead at `at` pointing along the pixel direction `(dx, dy)`, if it has one.
fn draw_head<DB: DrawingBackend, CT: CoordTranslate>(
    area: &DrawingArea<DB, CT>,
    at_point: CT::From,
    dx: f64,
    dy: f64,
    color: RGBColor,
) -> DrawResult<DB> {
    let len = dx.hypot(dy);
    if len < 1e-9 {
        return Ok(());
    }
    let (ux, uy) = (dx / len, dy / len);
    let at = |along: f64, across: f64| {
        ((along * ux - across * uy).round() as i32, (along * uy + across * ux).round() as i32)
    };
    let head = vec![at(12.0, 0.0), at(-7.0, 8.0), at(-3.0, 0.0), at(-7.0, -8.0)];
    let outline: Vec<_> = head.iter().copied().chain([head[0]]).collect();
    area.draw(
        &(EmptyElement::at(at_point)
            + Polygon::new(head, color.filled())
            + PathElement::new(outline, BLACK.stroke_width(1))),
    )
}

/// The start as a ring and the end as a filled square: both visible when they coincide (a
/// velocity trajectory starts and ends at hover).
pub fn draw_ends<DB: DrawingBackend, CT: CoordTranslate>(
    area: &DrawingArea<DB, CT>,
    first: CT::From,
    last: CT::From,
) -> DrawResult<DB> {
    let s = END_SQUARE_PX;
    area.draw(&(EmptyElement::at(first) + Circle::new((0, 0), START_RING_PX, BLACK.stroke_width(3))))?;
    area.draw(&(EmptyElement::at(last) + Rectangle::new([(-s, -s), (s, s)], BLACK.filled())))
}

/// A circle of radius `r` around `c` as a closed polygon of 48 points (data units: a true circle
/// on axes of equal aspect).
pub fn circle((cx, cy): (f64, f64), r: f64) -> Vec<(f64, f64)> {
    (0..=48)
        .map(|k| {
            let a = std::f64::consts::TAU * f64::from(k) / 48.0;
            (cx + r * a.cos(), cy + r * a.sin())
        })
        .collect()
}

#[cfg(test)]
mod test {
    use super::arrow_every_s;

    #[test]
    fn about_ten_arrows_at_round_spacings() {
        for (duration, every) in [(15.0, 2.0), (30.0, 5.0), (8.0, 1.0), (4.0, 0.5), (100.0, 10.0)] {
            assert!(
                (arrow_every_s(duration) - every).abs() < 1e-9,
                "{duration}: {}",
                arrow_every_s(duration)
            );
        }
    }
}
