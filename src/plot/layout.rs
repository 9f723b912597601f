//! Page layout shared by the figures: the title, a legend column beside the plots, and the
//! writing of one figure as PNG and SVG.

use super::PlotOptions;
use super::data::{DroneData, RunData};
use super::error::PlotError;
use super::style;
use plotters::coord::{CoordTranslate, Shift};
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// The result of drawing on backend `DB`.
pub type DrawResult<DB> = Result<(), DrawError<DB>>;

/// A drawing error of backend `DB`.
pub type DrawError<DB> = DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>;

/// A drawing area in pixels.
pub type Area<DB> = DrawingArea<DB, Shift>;

/// Width of the legend column [px].
pub const LEGEND_W: u32 = 320;

/// What one figure of one drone is drawn from.
pub struct Input<'a> {
    /// The run plotted.
    pub run: &'a RunData,
    /// Its drone.
    pub drone: &'a DroneData,
    /// The same drone in the comparison run.
    pub overlay: Option<&'a DroneData>,
    /// The comparison run.
    pub overlay_run: Option<&'a RunData>,
    /// Bounds, labels, thresholds.
    pub opts: &'a PlotOptions,
}

/// How one run's traces are drawn: its colour and whether dashed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Look {
    /// Colour: red filtered, blue bare LQR (the paper's Fig. 4), orange for an overlay of the
    /// plotted run's own kind.
    pub color: RGBColor,
    /// The overlay is dashed.
    pub dashed: bool,
}

impl Look {
    /// Its legend sample at `width` px.
    pub fn sample(self, width: u32) -> Sample {
        if self.dashed { Sample::Dashed(self.color, width) } else { Sample::Line(self.color, width) }
    }
}

/// What a run is, for a legend: `"filtered (filter on)"` or `"bare LQR (filter off)"`.
fn kind(drone: &DroneData) -> &'static str {
    if drone.filtered() { "filtered (filter on)" } else { "bare LQR (filter off)" }
}

impl Input<'_> {
    /// `"<drone>: <what> (<scenario>, seed <seed>)"`.
    pub fn title(&self, what: &str) -> String {
        format!("{}: {what}  ({}, seed {})", self.drone.name, self.run.scenario, self.run.seed)
    }

    /// How the run plotted is drawn: solid, red if filtered, blue if not.
    pub fn run_look(&self) -> Look {
        let color = if self.drone.filtered() { style::FILTERED } else { style::BARE };
        Look { color, dashed: false }
    }

    /// How the overlay is drawn: dashed, in the colour of its kind, or orange when it is of the
    /// plotted run's kind.
    pub fn overlay_look(&self) -> Look {
        let color = match self.overlay {
            Some(o) if o.filtered() == self.drone.filtered() => style::OTHER_RUN,
            Some(o) if o.filtered() => style::FILTERED,
            _ => style::BARE,
        };
        Look { color, dashed: true }
    }

    /// The legend entries of the run and its overlay, each named by what it is (read from its
    /// log: its filter channel, its scenario and seed).
    pub fn run_entries(&self, width: u32) -> Vec<(Sample, String)> {
        let mut e = vec![
            (self.run_look().sample(width), kind(self.drone).to_owned()),
            (Sample::Text, format!("{}, seed {}", self.run.scenario, self.run.seed)),
        ];
        if let (Some(o), Some(run)) = (self.overlay, self.overlay_run) {
            e.push((self.overlay_look().sample(width), format!("overlay: {}", kind(o))));
            e.push((Sample::Text, format!("{}, seed {}", run.scenario, run.seed)));
        }
        e
    }
}

/// One figure, drawable on any backend.
pub trait Figure {
    /// Size of the page [px].
    fn size(&self) -> (u32, u32);
    /// Draws the whole page on `root` (already filled white).
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB>;
}

/// Writes `fig` as `<out_dir>/<stem>.png` and `.svg`; returns both paths.
pub fn write_figure(fig: &impl Figure, out_dir: &Path, stem: &str) -> Result<[PathBuf; 2], PlotError> {
    let png = out_dir.join(format!("{stem}.png"));
    let svg = out_dir.join(format!("{stem}.svg"));
    let failed = |path: &Path, reason: String| PlotError::Draw { path: path.into(), reason };
    render(&BitMapBackend::new(&png, fig.size()).into_drawing_area(), fig)
        .map_err(|e| failed(&png, e.to_string()))?;
    render(&SVGBackend::new(&svg, fig.size()).into_drawing_area(), fig)
        .map_err(|e| failed(&svg, e.to_string()))?;
    Ok([png, svg])
}

fn render<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &impl Figure) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    fig.draw(root)?;
    root.present()
}

/// Draws the title and splits the rest into the plot area and the legend column at the right.
pub fn page<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<(Area<DB>, Area<DB>), DrawError<DB>> {
    let body = root.titled(title, style::title_font())?;
    let (w, _) = body.dim_in_pixel();
    Ok(body.split_horizontally(w.saturating_sub(LEGEND_W)))
}

/// How a legend entry is drawn.
#[derive(Clone, Copy, Debug)]
pub enum Sample {
    /// A solid line of the colour and width [px].
    Line(RGBColor, u32),
    /// A dashed line of the colour and width [px].
    Dashed(RGBColor, u32),
    /// A filled square.
    Box(RGBColor),
    /// A filled dot.
    Dot(RGBColor),
    /// No sample: a line of text.
    Text,
}

/// A legend: one line per entry, from the top of `area`, inside a frame.
pub fn legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(Sample, String)],
) -> DrawResult<DB> {
    if entries.is_empty() {
        return Ok(());
    }
    let (row, x0, top) = (26, 12, 30);
    let (w, _) = area.dim_in_pixel();
    let bottom = top + row * entries.len() as i32;
    area.draw(&Rectangle::new([(4, top - 10), (w as i32 - 6, bottom - 2)], WHITE.filled()))?;
    area.draw(&Rectangle::new([(4, top - 10), (w as i32 - 6, bottom - 2)], BLACK.stroke_width(1)))?;
    for (i, (sample, label)) in entries.iter().enumerate() {
        let y = top + 12 + row * i as i32;
        let (a, b) = ((x0, y), (x0 + 30, y));
        match *sample {
            Sample::Line(c, width) => area.draw(&PathElement::new(vec![a, b], style::solid(c, width)))?,
            Sample::Dashed(c, width) => {
                area.draw(&DashedPathElement::new(vec![a, b], 7, 4, style::solid(c, width)))?;
            }
            Sample::Box(c) => area.draw(&Rectangle::new([(x0 + 6, y - 7), (x0 + 24, y + 7)], c.filled()))?,
            Sample::Dot(c) => area.draw(&Circle::new((x0 + 15, y), 4, c.filled()))?,
            Sample::Text => {}
        }
        area.draw(&Text::new(label.as_str(), (x0 + 40, y - 8), style::label_font()))?;
    }
    Ok(())
}

/// Median spacing of sorted times \[s\] (the log period), 0.02 s if unknown.
pub fn sample_period(time_s: &[f64]) -> f64 {
    let mut d: Vec<f64> = time_s.windows(2).map(|w| w[1] - w[0]).filter(|d| *d > 0.0).collect();
    if d.is_empty() {
        return 0.02;
    }
    d.sort_by(f64::total_cmp);
    d[d.len() / 2]
}

/// Draws `points` as one run's line: dashed for an overlay, else as separate segments (see
/// [`style::segments`]).
pub fn draw_line<DB: DrawingBackend, CT: CoordTranslate>(
    area: &DrawingArea<DB, CT>,
    points: &[CT::From],
    look: Look,
    width: u32,
) -> DrawResult<DB>
where
    CT::From: Clone,
{
    let line = style::solid(look.color, width);
    if look.dashed {
        area.draw(&DashedPathElement::new(points.to_vec(), style::DASH.0, style::DASH.1, line))
    } else {
        for segment in style::segments(points, line) {
            area.draw(&segment)?;
        }
        Ok(())
    }
}
