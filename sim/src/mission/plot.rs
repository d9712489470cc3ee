//! The mission's figures as SVG: (a) hand and block trajectories, side (x–z) and top (x–y) view
//! with the destination marked; (b) a timeline of every task's state with TOP's rule firings.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::MissionReport;

const HAND: RGBColor = RGBColor(31, 119, 180);
const BLOCK: RGBColor = RGBColor(214, 39, 40);
const DEST: RGBColor = RGBColor(44, 160, 44);

fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

pub(super) fn plot(report: &MissionReport, dir: &Path) -> Result<Vec<PathBuf>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    if report.samples.is_empty() {
        return Err("the report has no samples to plot".into());
    }
    let trajectories = dir.join("trajectories.svg");
    let timeline = dir.join("timeline.svg");
    plot_trajectories(report, &trajectories)?;
    plot_timeline(report, &timeline)?;
    Ok(vec![trajectories, timeline])
}

/// Bounds of the samples along axes `a` and `b`, padded, including the destination.
fn bounds(report: &MissionReport, a: usize, b: usize) -> ((f64, f64), (f64, f64)) {
    let mut lo = [report.destination[a], report.destination[b]];
    let mut hi = lo;
    for s in &report.samples {
        for p in [s.hand, s.block] {
            for (k, axis) in [a, b].into_iter().enumerate() {
                lo[k] = lo[k].min(p[axis]);
                hi[k] = hi[k].max(p[axis]);
            }
        }
    }
    let pad = |l: f64, h: f64| {
        let m = ((h - l) * 0.08).max(0.01);
        (l - m, h + m)
    };
    (pad(lo[0], hi[0]), pad(lo[1], hi[1]))
}

fn plot_trajectories(report: &MissionReport, path: &Path) -> Result<(), String> {
    let root = SVGBackend::new(path, (1200, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let title = format!(
        "Hand (grasp point) and block centre — success: {}",
        if report.success { "yes" } else { "no" }
    );
    let root = root.titled(&title, ("sans-serif", 22)).map_err(err)?;
    let panels = root.split_evenly((1, 2));
    for (panel, (axis_b, label_b, view)) in
        panels.iter().zip([(2, "z (m)", "side view (x–z)"), (1, "y (m)", "top view (x–y)")])
    {
        let ((x0, x1), (y0, y1)) = bounds(report, 0, axis_b);
        let mut chart = ChartBuilder::on(panel)
            .caption(view, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(56)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        chart.configure_mesh().x_desc("x (m)").y_desc(label_b).draw().map_err(err)?;
        chart
            .draw_series(LineSeries::new(report.samples.iter().map(|s| (s.hand[0], s.hand[axis_b])), &HAND))
            .map_err(err)?
            .label("hand")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], HAND));
        chart
            .draw_series(LineSeries::new(
                report.samples.iter().map(|s| (s.block[0], s.block[axis_b])),
                BLOCK.stroke_width(2),
            ))
            .map_err(err)?
            .label("block")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLOCK.stroke_width(2)));
        let start = &report.samples[0];
        chart
            .draw_series([Circle::new((start.block[0], start.block[axis_b]), 5, BLOCK.filled())])
            .map_err(err)?
            .label("block start")
            .legend(|(x, y)| Circle::new((x + 10, y), 5, BLOCK.filled()));
        let d = report.destination;
        chart
            .draw_series([Cross::new((d[0], d[axis_b]), 8, DEST.stroke_width(3))])
            .map_err(err)?
            .label("destination")
            .legend(|(x, y)| Cross::new((x + 10, y), 6, DEST.stroke_width(3)));
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(err)?;
    }
    root.present().map_err(err)
}

/// A stable colour for a state name.
fn state_colour(name: &str) -> RGBColor {
    if name == "Idle" {
        return RGBColor(220, 220, 220);
    }
    let h = name.bytes().fold(2166136261u32, |h, b| (h ^ u32::from(b)).wrapping_mul(16777619));
    let palette = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
    ];
    palette[(h as usize) % palette.len()]
}

fn plot_timeline(report: &MissionReport, path: &Path) -> Result<(), String> {
    // Rows: TOP's actions and firings, then each task with states, in first-appearance order.
    let mut tasks: Vec<String> = Vec::new();
    for (_, task, _) in &report.states {
        if !tasks.contains(task) {
            tasks.push(task.clone());
        }
    }
    let end = report.sim_time_s.max(0.1);
    let rows = tasks.len() + 1;
    let root = SVGBackend::new(path, (1400, 120 + 70 * rows as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let root =
        root.titled("Task states and TOP's rule firings over time", ("sans-serif", 22)).map_err(err)?;
    let mut chart = ChartBuilder::on(&root)
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(90)
        .build_cartesian_2d(0.0..end, 0.0..rows as f64)
        .map_err(err)?;
    let names: BTreeMap<usize, String> = std::iter::once("TOP".to_string())
        .chain(tasks.iter().cloned())
        .enumerate()
        .map(|(i, n)| (rows - 1 - i, n))
        .collect();
    chart
        .configure_mesh()
        .disable_y_mesh()
        .y_labels(rows * 2 + 1)
        .y_label_formatter(&|y| {
            let f = y.fract();
            if (f - 0.5).abs() < 1e-6 {
                names.get(&(*y as usize)).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .x_desc("simulated time (s)")
        .draw()
        .map_err(err)?;

    // One bar per state interval, labelled when it is wide enough.
    let px_per_s = 1250.0 / end;
    for (row_index, task) in tasks.iter().enumerate() {
        let row = (rows - 2 - row_index) as f64;
        let spans: Vec<(f64, &str)> =
            report.states.iter().filter(|(_, t, _)| t == task).map(|(t, _, s)| (*t, s.as_str())).collect();
        for (i, (t0, state)) in spans.iter().enumerate() {
            let t1 = spans.get(i + 1).map_or(end, |(t, _)| *t);
            // A primitive that ends in the same tick still gets a visible sliver.
            let t1 = t1.max(t0 + end / 1500.0);
            chart
                .draw_series([Rectangle::new(
                    [(*t0, row + 0.15), (t1, row + 0.85)],
                    state_colour(state).filled(),
                )])
                .map_err(err)?;
            if *state != "Idle" && (t1 - t0) * px_per_s > 8.0 * state.len() as f64 {
                chart
                    .draw_series([Text::new(
                        state.to_string(),
                        (*t0 + 0.01 * end / 10.0, row + 0.62),
                        ("sans-serif", 12),
                    )])
                    .map_err(err)?;
            }
        }
    }
    // TOP: a tick per production run that fired rules, and each event it sent, labelled.
    let top = (rows - 1) as f64;
    chart
        .draw_series(
            report.firings.iter().map(|(t, _)| {
                PathElement::new(vec![(*t, top + 0.1), (*t, top + 0.35)], BLACK.stroke_width(2))
            }),
        )
        .map_err(err)?;
    let mut last_label_px = f64::NEG_INFINITY;
    let mut lane = 0;
    for (t, action) in &report.actions {
        let Some(rest) = action.strip_prefix("send ") else { continue };
        let name: String = rest.chars().take_while(|c| c.is_alphanumeric()).collect();
        let px = t * px_per_s;
        lane = if px - last_label_px < 60.0 { (lane + 1) % 3 } else { 0 };
        last_label_px = px;
        chart
            .draw_series([PathElement::new(vec![(*t, top + 0.35), (*t, top + 0.5)], DEST.stroke_width(2))])
            .map_err(err)?;
        chart
            .draw_series([Text::new(name, (*t, top + 0.55 + 0.14 * lane as f64), ("sans-serif", 12))])
            .map_err(err)?;
    }
    root.present().map_err(err)
}
