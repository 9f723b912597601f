//! The look shared by every figure: font, colours, line styles, shading, axis ranges.

use plotters::chart::MeshStyle;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::ops::Range;
use std::sync::Once;

/// Font family of every text (the shipped DejaVu Sans, registered by [`register_font`]).
pub const FONT: &str = "sans-serif";

/// Registers `assets/fonts/DejaVuSans.ttf` as [`FONT`], once per process. Bitmap text needs a
/// registered font (the `ab_glyph` backend has no system fonts).
pub fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let bytes = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
        // The font is shipped with the crate and parsed in the tests: this cannot fail at run time.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, bytes);
    });
}

/// A run flown with the safety filter: red, as the paper's Fig. 4 ("dotted red: u_safe").
pub const FILTERED: RGBColor = RGBColor(214, 39, 40);
/// A run flown by the bare LQR: blue, as the paper's Fig. 4 ("dotted blue: u_des").
pub const BARE: RGBColor = RGBColor(31, 119, 180);
/// An overlay of the same kind as the run plotted (another seed or scenario).
pub const OTHER_RUN: RGBColor = RGBColor(255, 127, 14);
/// Planned paths and references.
pub const PLANNED: RGBColor = RGBColor(0, 0, 0);
/// Earlier (superseded) planned paths.
pub const EARLIER: RGBColor = RGBColor(150, 150, 150);
/// The bounds of the constraint set (the paper's "red line"; darker than a filtered run).
pub const BOUND: RGBColor = RGBColor(130, 0, 0);
/// The filter's terminal set S_T and its radius.
pub const TERMINAL: RGBColor = RGBColor(40, 150, 70);
/// Shading of the safe band.
pub const SAFE_FILL: RGBColor = RGBColor(214, 242, 214);
/// Shading outside the safe band.
pub const UNSAFE_FILL: RGBColor = RGBColor(250, 220, 220);
/// Safety-filter interventions.
pub const INTERVENTION: RGBColor = RGBColor(148, 52, 180);
/// Obstacles.
pub const WALL: RGBColor = RGBColor(205, 110, 70);
/// The room's outline.
pub const ROOM: RGBColor = RGBColor(110, 110, 110);
/// Title of a figure [px].
pub fn title_font() -> TextStyle<'static> {
    (FONT, 26).into_font().into()
}

/// Panel captions [px].
pub fn caption_font() -> TextStyle<'static> {
    (FONT, 20).into_font().into()
}

/// Axis descriptions [px].
pub fn axis_font() -> TextStyle<'static> {
    (FONT, 18).into_font().into()
}

/// Tick labels and legends [px].
pub fn label_font() -> TextStyle<'static> {
    (FONT, 15).into_font().into()
}

/// A solid line of `width` px.
pub fn solid(color: RGBColor, width: u32) -> ShapeStyle {
    color.stroke_width(width)
}

/// Dash length and gap [px] of dashed series.
pub const DASH: (u32, u32) = (10, 6);

/// Finite min and max of `values`, if any.
pub fn span(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values.into_iter().filter(|v| v.is_finite()).fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// `lo..hi` widened by `frac` of its width on each side, and to at least `min_width`.
pub fn padded((lo, hi): (f64, f64), frac: f64, min_width: f64) -> Range<f64> {
    let width = (hi - lo).max(min_width);
    let mid = 0.5 * (lo + hi);
    let half = 0.5 * width * (1.0 + 2.0 * frac);
    (mid - half)..(mid + half)
}

/// The union of two optional spans.
pub fn union(a: Option<(f64, f64)>, b: Option<(f64, f64)>) -> Option<(f64, f64)> {
    match (a, b) {
        (Some(a), Some(b)) => Some((a.0.min(b.0), a.1.max(b.1))),
        (a, b) => a.or(b),
    }
}

/// Widens `x` or `y` so that one metre spans as many pixels on both axes of a `w_px` x `h_px`
/// plotting area (a top view or a velocity plane at true aspect).
pub fn equal_aspect(x: Range<f64>, y: Range<f64>, w_px: u32, h_px: u32) -> (Range<f64>, Range<f64>) {
    let (dx, dy) = (x.end - x.start, y.end - y.start);
    let target = f64::from(w_px.max(1)) / f64::from(h_px.max(1));
    if dx / dy < target {
        let grow = 0.5 * (dy * target - dx);
        ((x.start - grow)..(x.end + grow), y)
    } else {
        let grow = 0.5 * (dx / target - dy);
        (x, (y.start - grow)..(y.end + grow))
    }
}

/// `(x, y)` pairs where both are finite, split into runs at the non-finite ones (a missing
/// sample breaks the line instead of drawing through it).
pub fn runs(xs: &[f64], ys: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for (&x, &y) in xs.iter().zip(ys) {
        if x.is_finite() && y.is_finite() {
            if let Some(last) = out.last_mut() {
                last.push((x, y));
            }
        } else if out.last().is_some_and(|l| !l.is_empty()) {
            out.push(Vec::new());
        }
    }
    out.retain(|r| !r.is_empty());
    out
}

/// Tick labels for an axis spanning `range`: enough decimals for its ticks, no "-0".
pub fn ticks(range: &Range<f64>) -> impl Fn(&f64) -> String + use<> {
    let width = (range.end - range.start).abs().max(1e-12);
    let decimals = (1.0 - width.log10().floor()).clamp(0.0, 6.0) as usize;
    move |v| no_negative_zero(format!("{v:.decimals$}"))
}

/// Tick labels of a log axis: three significant digits at most, no trailing zeros.
pub fn log_ticks(v: &f64) -> String {
    let decimals = (2.0 - v.abs().max(1e-12).log10().floor()).clamp(0.0, 6.0) as usize;
    let s = format!("{v:.decimals$}");
    let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_owned() } else { s };
    no_negative_zero(s)
}

fn no_negative_zero(s: String) -> String {
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_owned(),
        _ => s,
    }
}

/// Smallest step kept between consecutive points of a line, as a fraction of each axis' width:
/// about 2 px on the figures.
const MIN_STEP: f64 = 2.5e-3;

/// `points` without the ones closer than [`MIN_STEP`] of the axes (`span` = the axes' widths)
/// to the previously kept one; the last point is always kept. Wide bitmap lines spike at
/// repeated or back-tracking pixels (plotters' miter joins), and the noise of a 50 Hz log makes
/// plenty of both.
pub fn decimate<const N: usize>(points: &[[f64; N]], span: [f64; N]) -> Vec<[f64; N]> {
    let mut kept: Vec<[f64; N]> = Vec::with_capacity(points.len());
    for (i, p) in points.iter().enumerate() {
        let far = kept.last().is_none_or(|q| {
            let d2: f64 = (0..N).map(|k| ((p[k] - q[k]) / span[k].max(1e-12)).powi(2)).sum();
            d2 > MIN_STEP * MIN_STEP
        });
        if far || i + 1 == points.len() {
            kept.push(*p);
        }
    }
    kept
}

/// [`runs`] of `(x, y)` decimated for the axes `x`, `y`.
pub fn line_runs(xs: &[f64], ys: &[f64], x: &Range<f64>, y: &Range<f64>) -> Vec<Vec<(f64, f64)>> {
    let span = [x.end - x.start, y.end - y.start];
    runs(xs, ys)
        .into_iter()
        .map(|r| {
            let pts: Vec<[f64; 2]> = r.iter().map(|&(a, b)| [a, b]).collect();
            decimate(&pts, span).into_iter().map(|[a, b]| (a, b)).collect()
        })
        .collect()
}

/// A solid polyline as separate two-point segments. plotters joins the segments of one wide
/// bitmap path with unbounded miters, which spike at the sharp turns of noisy data; separate
/// segments have no joins (at 2-3 px the missing joins do not show).
pub fn segments<C: Clone>(points: &[C], style: ShapeStyle) -> impl Iterator<Item = PathElement<C>> + '_ {
    points.windows(2).map(move |w| PathElement::new(vec![w[0].clone(), w[1].clone()], style))
}

/// The house look of a 2D chart's mesh: the fonts and a faint grid.
pub fn house_mesh<'m, 'a, 'b, X: Ranged, Y: Ranged, DB: DrawingBackend>(
    mesh: &'m mut MeshStyle<'a, 'b, X, Y, DB>,
) -> &'m mut MeshStyle<'a, 'b, X, Y, DB> {
    mesh.axis_desc_style(axis_font())
        .label_style(label_font())
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(BLACK.mix(0.12))
}

/// Draws a chart's legend the way every figure does: label font, a white box with a black
/// border, at `position`.
pub fn legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<
        'a,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    position: SeriesLabelPosition,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .configure_series_labels()
        .label_font(label_font())
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .position(position)
        .draw()
}
