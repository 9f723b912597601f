//! The report's figures (PNG): the goal rate and the rate of flights over an angle bound
//! against each swept field, filtered against bare, with 95 % Wilson intervals
//! (`rates.png`); the distributions of the time to goal and of the largest angle over its
//! bound (`distributions.png`).

use super::report::{Group, Rate, Report};
use crate::plot::style;
use plotters::prelude::*;
use serde_json::Value;
use std::path::{Path, PathBuf};

const FILTER_PATH: &str = "set.filter.enabled";

/// Draws the figures into `dir`; returns the files.
pub fn draw(report: &Report, dir: &Path) -> Result<Vec<PathBuf>, String> {
    if report.groups.iter().all(|g| g.goals.n == 0) {
        return Ok(Vec::new()); // nothing flew: no figure to draw
    }
    style::register_font();
    let rates = dir.join("rates.png");
    draw_rates(report, &rates).map_err(|e| format!("{}: {e}", rates.display()))?;
    let dists = dir.join("distributions.png");
    draw_distributions(report, &dists).map_err(|e| format!("{}: {e}", dists.display()))?;
    Ok(vec![rates, dists])
}

/// The x axes of the rates figure: each swept field but the filter switch, or the scenario.
fn axes(report: &Report) -> Vec<String> {
    let swept: Vec<String> =
        report.header.swept.iter().map(|p| format!("set.{p}")).filter(|c| c != FILTER_PATH).collect();
    if swept.is_empty() { vec!["scenario".into()] } else { swept }
}

fn value_of(g: &Group, axis: &str) -> String {
    if axis == "scenario" {
        return g.scenario.clone();
    }
    match g.swept.iter().find(|(k, _)| k == axis).map(|(_, v)| v) {
        Some(Value::String(s)) => compact(s),
        Some(v) => v.to_string(),
        None => "-".into(),
    }
}

/// A vector with equal components as `x (each)`, anything else as written.
fn compact(text: &str) -> String {
    let inner = text.trim_start_matches(['[', '(']).trim_end_matches([']', ')']);
    let parts: Vec<&str> = inner.split(',').map(str::trim).collect();
    if parts.len() > 1 && parts.iter().all(|p| *p == parts[0] && p.parse::<f64>().is_ok()) {
        format!("{} (each)", parts[0])
    } else {
        text.to_owned()
    }
}

/// The distinct values of an axis, numbers in numeric order, others in first-seen order.
fn categories(report: &Report, axis: &str) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for g in &report.groups {
        let v = value_of(g, axis);
        if !out.contains(&v) {
            out.push(v);
        }
    }
    if out.iter().all(|v| v.parse::<f64>().is_ok()) {
        out.sort_by(|a, b| a.parse::<f64>().unwrap_or(0.0).total_cmp(&b.parse::<f64>().unwrap_or(0.0)));
    }
    out
}

type Pick = fn(&Group) -> Rate;

fn pooled(report: &Report, axis: &str, value: &str, filter: bool, pick: Pick) -> Rate {
    report
        .groups
        .iter()
        .filter(|g| g.filter == filter && value_of(g, axis) == value)
        .map(pick)
        .fold(Rate { k: 0, n: 0 }, |a, r| Rate { k: a.k + r.k, n: a.n + r.n })
}

fn draw_rates(report: &Report, path: &Path) -> Result<(), Box<dyn std::error::Error>> {
    let axes = axes(report);
    let width = (560 * axes.len() as u32).clamp(700, 2400);
    let root = BitMapBackend::new(path, (width, 900)).into_drawing_area();
    root.fill(&WHITE)?;
    let (title, body) = root.split_vertically(50);
    title.titled(
        &format!("sweep `{}`: rates with 95 % Wilson intervals", report.header.experiment),
        style::title_font(),
    )?;
    let columns = body.split_evenly((2, axes.len()));
    let metrics: [(&str, Pick); 2] = [
        ("goal reached [% of flights]", |g| g.goals),
        ("any angle bound exceeded [% of flights]", |g| g.over_bound),
    ];
    for (row, (label, pick)) in metrics.iter().enumerate() {
        for (col, axis) in axes.iter().enumerate() {
            let area = &columns[row * axes.len() + col];
            let cats = categories(report, axis);
            let m = cats.len() as f64;
            let mut chart = ChartBuilder::on(area)
                .caption(*label, style::caption_font())
                .margin(15)
                .x_label_area_size(50)
                .y_label_area_size(55)
                .build_cartesian_2d(-0.5..m - 0.5, 0.0..150.0)?; // head room above 100 % for the legend
            let names = cats.clone();
            chart
                .configure_mesh()
                .x_desc(axis.trim_start_matches("set."))
                .x_labels(cats.len().min(12))
                .x_label_formatter(&move |x| {
                    let i = x.round();
                    if (x - i).abs() < 1e-6 && i >= 0.0 {
                        names.get(i as usize).cloned().unwrap_or_default()
                    } else {
                        String::new()
                    }
                })
                .y_label_formatter(&|y| if *y <= 100.0 + 1e-9 { format!("{y:.0}") } else { String::new() })
                .x_label_style(style::axis_font())
                .y_label_style(style::axis_font())
                .draw()?;
            for (filter, color, offset, name) in
                [(false, style::BARE, -0.08, "bare LQR"), (true, style::FILTERED, 0.08, "filtered")]
            {
                let points: Vec<(f64, Rate)> = cats
                    .iter()
                    .enumerate()
                    .map(|(i, v)| (i as f64 + offset, pooled(report, axis, v, filter, *pick)))
                    .filter(|(_, r)| r.n > 0)
                    .collect();
                // Values at which every run of this kind was refused: a cross on the axis.
                let refused: Vec<f64> = cats
                    .iter()
                    .enumerate()
                    .filter(|(_, v)| {
                        let of = |g: &&Group| g.filter == filter && value_of(g, axis) == **v;
                        let groups: Vec<&Group> = report.groups.iter().filter(of).collect();
                        !groups.is_empty() && groups.iter().all(|g| g.goals.n == 0 && g.refused.0 > 0)
                    })
                    .map(|(i, _)| i as f64 + offset)
                    .collect();
                if !refused.is_empty() {
                    chart
                        .draw_series(
                            refused.iter().map(|x| Cross::new((*x, 0.0), 8, style::solid(color, 3))),
                        )?
                        .label(format!("{name}: every run refused"))
                        .legend(move |(x, y)| Cross::new((x + 10, y), 6, style::solid(color, 2)));
                }
                if points.is_empty() {
                    continue;
                }
                let pct = |x: f64| 100.0 * x;
                // Lines only along a swept field (scenarios are not a scale).
                let line = if axis == "scenario" {
                    Vec::new()
                } else {
                    points.iter().map(|(x, r)| (*x, pct(r.p()))).collect()
                };
                chart.draw_series(LineSeries::new(line, style::solid(color, 2)))?.label(name).legend(
                    move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style::solid(color, 2)),
                );
                chart.draw_series(points.iter().map(|(x, r)| {
                    let (lo, hi) = r.wilson();
                    ErrorBar::new_vertical(*x, pct(lo), pct(r.p()), pct(hi), style::solid(color, 2), 10)
                }))?;
                chart.draw_series(
                    points.iter().map(|(x, r)| Circle::new((*x, pct(r.p())), 5, color.filled())),
                )?;
            }
            style::legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        }
    }
    root.present()?;
    Ok(())
}

fn draw_distributions(report: &Report, path: &Path) -> Result<(), Box<dyn std::error::Error>> {
    let root = BitMapBackend::new(path, (1400, 520)).into_drawing_area();
    root.fill(&WHITE)?;
    let (title, body) = root.split_vertically(50);
    title.titled(
        &format!("sweep `{}`: distributions over every flight", report.header.experiment),
        style::title_font(),
    )?;
    let panels = body.split_evenly((1, 2));
    type Values = fn(&Group) -> &Vec<f64>;
    let specs: [(&str, &str, Values, Option<f64>); 2] = [
        ("time to goal", "time to goal [s]", |g| &g.time_to_goal_s, None),
        (
            "largest angle over its bound",
            "max over roll, pitch, yaw of max|angle| / bound",
            |g| &g.angle_over_bound,
            Some(1.0),
        ),
    ];
    for (area, (caption, x_desc, values, line)) in panels.iter().zip(specs) {
        let gather = |filter: bool| -> Vec<f64> {
            report
                .groups
                .iter()
                .filter(|g| g.filter == filter)
                .flat_map(|g| values(g).iter().copied())
                .collect()
        };
        let (bare, filtered) = (gather(false), gather(true));
        let all: Vec<f64> = bare.iter().chain(&filtered).copied().chain(line).collect();
        let (lo, hi) = style::span(all.iter().copied()).unwrap_or((0.0, 1.0));
        let (lo, hi) = (lo.min(0.0), if hi > lo { hi * 1.05 } else { lo + 1.0 });
        let bins = 30usize;
        let w = (hi - lo) / bins as f64;
        let histogram = |v: &[f64]| -> Vec<f64> {
            let mut h = vec![0.0; bins];
            for x in v {
                h[(((x - lo) / w) as usize).min(bins - 1)] += 1.0;
            }
            let n = v.len().max(1) as f64;
            h.iter().map(|c| 100.0 * c / n).collect()
        };
        let (hb, hf) = (histogram(&bare), histogram(&filtered));
        let top = hb.iter().chain(&hf).fold(1.0_f64, |a, b| a.max(*b)) * 1.25;
        let mut chart = ChartBuilder::on(area)
            .caption(caption, style::caption_font())
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(55)
            .build_cartesian_2d(lo..hi, 0.0..top)?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc("% of flights")
            .x_label_style(style::axis_font())
            .y_label_style(style::axis_font())
            .draw()?;
        for (h, n, color, name) in
            [(&hb, bare.len(), style::BARE, "bare LQR"), (&hf, filtered.len(), style::FILTERED, "filtered")]
        {
            if n == 0 {
                continue;
            }
            let steps: Vec<(f64, f64)> = h
                .iter()
                .enumerate()
                .flat_map(|(i, c)| [(lo + i as f64 * w, *c), (lo + (i + 1) as f64 * w, *c)])
                .collect();
            chart
                .draw_series(LineSeries::new(steps, style::solid(color, 2)))?
                .label(format!("{name} ({n} flights)"))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style::solid(color, 2)));
        }
        if let Some(x) = line {
            chart
                .draw_series(LineSeries::new([(x, 0.0), (x, top)], style::solid(style::BOUND, 2)))?
                .label("the bound")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style::solid(style::BOUND, 2)));
        }
        style::legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    }
    root.present()?;
    Ok(())
}
