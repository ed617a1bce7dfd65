//! Paper-style figures as PNG (plotters, bitmap backend, a bundled font: no system libraries):
//! load velocity, altitude, swing angles, attitude, tension estimate vs truth, rotor thrusts.
//! Desired signals beside the actual ones; several runs overlay (`compare`).

use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context, Result};
use plotters::prelude::*;

use super::Sample;

/// Width and height of every figure [px].
pub const SIZE: (u32, u32) = (1000, 560);

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // The bundled file is a valid TTF; a failure here would be a packaging error.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(127, 127, 127),
];

/// One line of a figure.
struct Line {
    label: String,
    points: Vec<(f64, f64)>,
    color: RGBColor,
    desired: bool,
}

/// A signal of a figure: its name, and how to read it (`None` when undefined).
type Signal = (&'static str, fn(&Sample) -> Option<f64>, bool);

/// One run to plot: its label (a controller name) and its samples.
#[derive(Clone, Copy)]
pub struct PlotRun<'a> {
    /// Shown in the legend when several runs share a figure.
    pub label: &'a str,
    /// The recorded samples, in time order.
    pub samples: &'a [Sample],
}

fn lines(runs: &[PlotRun], signals: &[Signal]) -> Vec<Line> {
    let mut out = Vec::new();
    for (ri, run) in runs.iter().enumerate() {
        for (si, (name, f, desired)) in signals.iter().enumerate() {
            let points: Vec<(f64, f64)> = run
                .samples
                .iter()
                .filter_map(|s| f(s).map(|v| (s.time, v)))
                .filter(|p| p.1.is_finite())
                .collect();
            if points.is_empty() {
                continue;
            }
            let label = if runs.len() > 1 {
                format!("{} {name}", run.label)
            } else {
                name.to_string()
            };
            // Colours by signal; with several runs, by run and signal.
            let color = PALETTE[(ri * signals.len() + si) % PALETTE.len()];
            out.push(Line {
                label,
                points,
                color,
                desired: *desired,
            });
        }
    }
    out
}

/// The bounding box `(x0, x1, y0, y1)` of some points, never empty or degenerate: a span that
/// round-off would absorb is widened to a millionth of the value (at least 1 s in x, 1e-6 in
/// y), so that an axis of huge but constant values still has ticks to draw (an empty span made
/// the tick search of the plotting library run for ever).
fn bounds<'a>(points: impl Iterator<Item = &'a (f64, f64)>) -> (f64, f64, f64, f64) {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in points {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !(x0.is_finite() && x1.is_finite() && y0.is_finite() && y1.is_finite()) {
        return (0.0, 1.0, 0.0, 1.0);
    }
    let span = |lo: f64, hi: f64, min: f64| {
        if hi - lo > 1e-9 * lo.abs().max(hi.abs()) {
            hi
        } else {
            lo + min.max(1e-6 * lo.abs())
        }
    };
    (x0, span(x0, x1, 1.0), y0, span(y0, y1, 1e-6))
}

/// Draws one figure of signals against time into `path`.
fn figure(path: &Path, title: &str, y_label: &str, lines: &[Line]) -> Result<()> {
    figure_xy(path, title, "time [s]", y_label, lines)
}

/// Draws one figure into `path`.
fn figure_xy(path: &Path, title: &str, x_label: &str, y_label: &str, lines: &[Line]) -> Result<()> {
    register_font();
    let (x0, x1, y0, y1) = bounds(lines.iter().flat_map(|l| l.points.iter()));
    let pad = ((y1 - y0) * 0.08).max(1e-6);
    let (y0, y1) = (y0 - pad, y1 + pad);
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    let err = |e: &dyn std::fmt::Display| anyhow!("{}: {e}", path.display());
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 24))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .draw()
        .map_err(|e| err(&e))?;
    for l in lines {
        let style = if l.desired {
            l.color.mix(0.6).stroke_width(1)
        } else {
            l.color.stroke_width(2)
        };
        let legend_style = style;
        chart
            .draw_series(LineSeries::new(l.points.iter().copied(), style))
            .map_err(|e| err(&e))?
            .label(&l.label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], legend_style));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// Writes the paper-style figures of one or more runs of a scenario into `dir`; returns the
/// files written.
pub fn write_run_plots(dir: &Path, runs: &[PlotRun]) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create plot directory {}", dir.display()))?;
    let figures: Vec<(&str, &str, &str, Vec<Signal>)> = vec![
        (
            "load_velocity",
            "Load velocity",
            "load velocity [m/s]",
            vec![
                ("ẋ_p", |s| Some(s.load_velocity.x), false),
                ("ẏ_p", |s| Some(s.load_velocity.y), false),
                ("ẋ_pd", |s| s.reference.map(|r| r.load_velocity.x), true),
                ("ẏ_pd", |s| s.reference.map(|r| r.load_velocity.y), true),
            ],
        ),
        (
            "altitude",
            "Altitude",
            "altitude above z = 0 [m]",
            vec![
                ("UAV", |s| Some(-s.state.q[2]), false),
                ("load", |s| Some(-s.load_position.z), false),
            ],
        ),
        (
            "swing",
            "Swing angles",
            "swing angle [deg]",
            vec![
                ("α", |s| Some(s.state.q[6].to_degrees()), false),
                ("β", |s| Some(s.state.q[7].to_degrees()), false),
                (
                    "α_d",
                    |s| {
                        s.command
                            .filter(|c| c.tension_desired.z < 0.0)
                            .map(|c| c.swing_desired.x.to_degrees())
                    },
                    true,
                ),
                (
                    "β_d",
                    |s| {
                        s.command
                            .filter(|c| c.tension_desired.z < 0.0)
                            .map(|c| c.swing_desired.y.to_degrees())
                    },
                    true,
                ),
            ],
        ),
        (
            "attitude",
            "UAV attitude",
            "Euler angle [deg]",
            vec![
                ("φ", |s| Some(s.state.q[3].to_degrees()), false),
                ("θ", |s| Some(s.state.q[4].to_degrees()), false),
                ("ψ", |s| Some(s.state.q[5].to_degrees()), false),
                (
                    "φ_d",
                    |s| s.command.map(|c| c.attitude_desired.x.to_degrees()),
                    true,
                ),
                (
                    "θ_d",
                    |s| s.command.map(|c| c.attitude_desired.y.to_degrees()),
                    true,
                ),
            ],
        ),
        (
            "tension",
            "Cable tension: estimate vs truth",
            "tension |n·F_t| [N]",
            vec![
                ("true", |s| Some(-s.tension()), false),
                (
                    "estimate",
                    |s| {
                        s.command
                            .and_then(|c| c.tension_scalar(&s.state.swing_angles()))
                            .map(|t| -t)
                    },
                    true,
                ),
            ],
        ),
        (
            "rotors",
            "Rotor thrusts",
            "thrust [N]",
            vec![
                ("F1", |s| Some(s.rotor_thrusts[0]), false),
                ("F2", |s| Some(s.rotor_thrusts[1]), false),
                ("F3", |s| Some(s.rotor_thrusts[2]), false),
                ("F4", |s| Some(s.rotor_thrusts[3]), false),
            ],
        ),
    ];
    let mut figures = figures;
    let position_reference = runs.iter().any(|r| {
        r.samples
            .iter()
            .any(|s| s.reference.is_some_and(|x| x.load_position.is_some()))
    });
    if position_reference {
        figures.push((
            "load_position",
            "Load position",
            "load position [m]",
            vec![
                ("x_p", |s| Some(s.load_position.x), false),
                ("y_p", |s| Some(s.load_position.y), false),
                (
                    "x_pd",
                    |s| s.reference.and_then(|r| r.load_position).map(|p| p.x),
                    true,
                ),
                (
                    "y_pd",
                    |s| s.reference.and_then(|r| r.load_position).map(|p| p.y),
                    true,
                ),
                ("‖ξ_p − ξ_pd‖", |s| s.load_position_error(), false),
            ],
        ));
    }
    let mut written = Vec::new();
    for (file, title, y_label, signals) in figures {
        let path = dir.join(format!("{file}.png"));
        // Rendered under a temporary name, renamed when complete.
        let tmp = dir.join(format!(".{file}.{}.partial.png", std::process::id()));
        figure(&tmp, title, y_label, &lines(runs, &signals))?;
        super::rename_into_place(&tmp, &path)?;
        written.push(path);
    }
    if position_reference {
        // The path seen from above: north up, east right.
        let mut paths = Vec::new();
        for (ri, run) in runs.iter().enumerate() {
            let color = PALETTE[(2 * ri) % PALETTE.len()];
            let name = |what: &str| {
                if runs.len() > 1 {
                    format!("{} {what}", run.label)
                } else {
                    what.to_string()
                }
            };
            paths.push(Line {
                label: name("load"),
                points: run
                    .samples
                    .iter()
                    .map(|s| (s.load_position.y, s.load_position.x))
                    .collect(),
                color,
                desired: false,
            });
            paths.push(Line {
                label: name("desired"),
                points: run
                    .samples
                    .iter()
                    .filter_map(|s| s.reference?.load_position.map(|p| (p.y, p.x)))
                    .collect(),
                color: PALETTE[(2 * ri + 1) % PALETTE.len()],
                desired: true,
            });
        }
        let path = dir.join("load_path.png");
        let tmp = dir.join(format!(".load_path.{}.partial.png", std::process::id()));
        figure_xy(
            &tmp,
            "Load path from above",
            "east [m]",
            "north [m]",
            &paths,
        )?;
        super::rename_into_place(&tmp, &path)?;
        written.push(path);
    }
    Ok(written)
}

/// A scatter figure: one colour per named point set.
pub fn scatter(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    sets: &[(String, Vec<(f64, f64)>)],
) -> Result<()> {
    register_font();
    let (x0, x1, y0, y1) = bounds(sets.iter().flat_map(|s| s.1.iter()));
    let px = (x1 - x0) * 0.05;
    let py = (y1 - y0) * 0.08;
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    let err = |e: &dyn std::fmt::Display| anyhow!("{}: {e}", path.display());
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 24))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(70)
        .build_cartesian_2d((x0 - px)..(x1 + px), (y0 - py).min(0.0)..(y1 + py))
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .draw()
        .map_err(|e| err(&e))?;
    for (i, (name, p)) in sets.iter().enumerate() {
        let c = PALETTE[i % PALETTE.len()];
        chart
            .draw_series(p.iter().map(|&(x, y)| Circle::new((x, y), 3, c.filled())))
            .map_err(|e| err(&e))?
            .label(name)
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, c.filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}
