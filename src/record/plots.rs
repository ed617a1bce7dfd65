//! Paper-style figures as PNG and SVG (plotters; a bundled font, no system libraries): load
//! velocity, altitude, swing angles, attitude, tension estimate vs truth, rotor thrusts, and one
//! figure in the layout of the paper's own for the experiment. One panel per signal axis,
//! stacked on a shared time axis; one colour per run (controller, from a colour-blind-safe
//! palette), solid for what happened, dashed for what was asked; the legend beside the panels,
//! never on the data; the metric windows shaded, with the paper's number where it gives one.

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

/// The Okabe-Ito palette (colour-blind safe), one colour per run.
pub const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
];

/// How a signal is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Stroke {
    /// What happened.
    Solid,
    /// What was asked (a reference, a desired value) or an estimate.
    Dashed,
    /// A second measured signal in the same panel.
    Dotted,
}

/// A signal of a panel: its name, how to read it (`None` when undefined), how to draw it.
type Signal = (&'static str, fn(&Sample) -> Option<f64>, Stroke);

/// One panel: its axis label, its signals, and the metric signals whose windows it shades.
struct Panel {
    y_label: &'static str,
    signals: Vec<Signal>,
    metric_signals: &'static [&'static str],
}

/// One run to plot: its label (a controller name) and its samples.
#[derive(Clone, Copy)]
pub struct PlotRun<'a> {
    /// Shown in the legend when several runs share a figure.
    pub label: &'a str,
    /// The recorded samples, in time order.
    pub samples: &'a [Sample],
}

/// A time window where a metric is computed, shaded in the panels that show its signal.
#[derive(Clone, Debug, PartialEq)]
pub struct Window {
    /// Start and end [s].
    pub t_start: f64,
    /// End [s].
    pub t_end: f64,
    /// The metric's signal (its name in a scenario file: `load_vy`, `alpha`, `phi`, ...).
    pub signal: String,
    /// A short label: the metric's name and the paper's figure, if it reports one.
    pub label: String,
}

/// Which of the paper's figures a run corresponds to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PaperLayout {
    /// E1 (Fig. 5): attitude tracking, φ, θ, ψ.
    Attitude,
    /// E2 (Fig. 7): the roll bench, attitude and rotor signals.
    RollBench,
    /// E3/E4 (Figs. 8-9): load velocity and altitude, swing, attitude, tension, rotors.
    Flight,
}

fn deg(x: f64) -> f64 {
    x.to_degrees()
}

fn panels_velocity() -> Vec<Panel> {
    vec![
        Panel {
            y_label: "ẋ_p [m/s]",
            signals: vec![
                ("ẋ_p", |s| Some(s.load_velocity.x), Stroke::Solid),
                (
                    "ẋ_pd",
                    |s| s.reference.map(|r| r.load_velocity.x),
                    Stroke::Dashed,
                ),
            ],
            metric_signals: &["load_vx"],
        },
        Panel {
            y_label: "ẏ_p [m/s]",
            signals: vec![
                ("ẏ_p", |s| Some(s.load_velocity.y), Stroke::Solid),
                (
                    "ẏ_pd",
                    |s| s.reference.map(|r| r.load_velocity.y),
                    Stroke::Dashed,
                ),
            ],
            metric_signals: &["load_vy"],
        },
        Panel {
            y_label: "ż_p [m/s]",
            signals: vec![
                ("ż_p", |s| Some(s.load_velocity.z), Stroke::Solid),
                (
                    "ż_pd",
                    |s| s.reference.map(|r| r.load_velocity.z),
                    Stroke::Dashed,
                ),
            ],
            metric_signals: &["load_vz"],
        },
    ]
}

fn panel_altitude() -> Panel {
    Panel {
        y_label: "altitude [m]",
        signals: vec![
            ("UAV", |s| Some(-s.state.q[2]), Stroke::Solid),
            ("load", |s| Some(-s.load_position.z), Stroke::Dotted),
        ],
        metric_signals: &[],
    }
}

fn panels_swing() -> Vec<Panel> {
    vec![
        Panel {
            y_label: "α [deg]",
            signals: vec![
                ("α", |s| Some(deg(s.state.q[6])), Stroke::Solid),
                (
                    "α_d",
                    |s| {
                        s.command
                            .filter(|c| c.tension_desired.z < 0.0)
                            .map(|c| deg(c.swing_desired.x))
                    },
                    Stroke::Dashed,
                ),
            ],
            metric_signals: &["alpha"],
        },
        Panel {
            y_label: "β [deg]",
            signals: vec![
                ("β", |s| Some(deg(s.state.q[7])), Stroke::Solid),
                (
                    "β_d",
                    |s| {
                        s.command
                            .filter(|c| c.tension_desired.z < 0.0)
                            .map(|c| deg(c.swing_desired.y))
                    },
                    Stroke::Dashed,
                ),
            ],
            metric_signals: &["beta"],
        },
    ]
}

fn panels_attitude() -> Vec<Panel> {
    vec![
        Panel {
            y_label: "φ [deg]",
            signals: vec![
                ("φ", |s| Some(deg(s.state.q[3])), Stroke::Solid),
                (
                    "φ_d",
                    |s| s.command.map(|c| deg(c.attitude_desired.x)),
                    Stroke::Dashed,
                ),
            ],
            metric_signals: &["phi", "phi_err"],
        },
        Panel {
            y_label: "θ [deg]",
            signals: vec![
                ("θ", |s| Some(deg(s.state.q[4])), Stroke::Solid),
                (
                    "θ_d",
                    |s| s.command.map(|c| deg(c.attitude_desired.y)),
                    Stroke::Dashed,
                ),
            ],
            metric_signals: &["theta", "theta_err"],
        },
        Panel {
            y_label: "ψ [deg]",
            signals: vec![
                ("ψ", |s| Some(deg(s.state.q[5])), Stroke::Solid),
                (
                    "ψ_d",
                    |s| s.command.map(|c| deg(c.attitude_desired.z)),
                    Stroke::Dashed,
                ),
            ],
            metric_signals: &["psi", "psi_err"],
        },
    ]
}

fn panel_tension() -> Panel {
    Panel {
        y_label: "|n·F_t| [N]",
        signals: vec![
            ("true", |s| Some(-s.tension()), Stroke::Solid),
            (
                "estimate",
                |s| {
                    s.command
                        .and_then(|c| c.tension_scalar(&s.state.swing_angles()))
                        .map(|t| -t)
                },
                Stroke::Dashed,
            ),
        ],
        metric_signals: &["tension_true", "tension_est", "tension_est_err"],
    }
}

fn panels_rotors() -> Vec<Panel> {
    vec![
        Panel {
            y_label: "F1 [N]",
            signals: vec![("F1", |s| Some(s.rotor_thrusts[0]), Stroke::Solid)],
            metric_signals: &[],
        },
        Panel {
            y_label: "F2 [N]",
            signals: vec![("F2", |s| Some(s.rotor_thrusts[1]), Stroke::Solid)],
            metric_signals: &[],
        },
        Panel {
            y_label: "F3 [N]",
            signals: vec![("F3", |s| Some(s.rotor_thrusts[2]), Stroke::Solid)],
            metric_signals: &[],
        },
        Panel {
            y_label: "F4 [N]",
            signals: vec![("F4", |s| Some(s.rotor_thrusts[3]), Stroke::Solid)],
            metric_signals: &[],
        },
    ]
}

fn panels_position() -> Vec<Panel> {
    vec![
        Panel {
            y_label: "x_p [m]",
            signals: vec![
                ("x_p", |s| Some(s.load_position.x), Stroke::Solid),
                (
                    "x_pd",
                    |s| s.reference?.load_position.map(|p| p.x),
                    Stroke::Dashed,
                ),
            ],
            metric_signals: &[],
        },
        Panel {
            y_label: "y_p [m]",
            signals: vec![
                ("y_p", |s| Some(s.load_position.y), Stroke::Solid),
                (
                    "y_pd",
                    |s| s.reference?.load_position.map(|p| p.y),
                    Stroke::Dashed,
                ),
            ],
            metric_signals: &[],
        },
        Panel {
            y_label: "‖ξ_p − ξ_pd‖ [m]",
            signals: vec![("error", |s| s.load_position_error(), Stroke::Solid)],
            metric_signals: &["load_pos_err"],
        },
    ]
}

/// One signal of one run, ready to draw: the run's index, the signal, its points.
type Drawn<'a> = (usize, &'a Signal, Vec<(f64, f64)>);

/// Width of every figure and height per panel [px]; the legend column's width.
const WIDTH: u32 = 1100;
const PANEL_HEIGHT: u32 = 190;
const LEGEND_WIDTH: u32 = 190;

/// The points of one signal of one run.
fn points(run: &PlotRun, f: fn(&Sample) -> Option<f64>) -> Vec<(f64, f64)> {
    run.samples
        .iter()
        .filter_map(|s| f(s).map(|v| (s.time, v)))
        .filter(|p| p.1.is_finite())
        .collect()
}

/// Draws stacked panels sharing the time axis into `root`, with a legend column.
fn draw_stack<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    panels: &[Panel],
    runs: &[PlotRun],
    windows: &[Window],
) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| e.to_string();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let root = root
        .titled(title, ("sans-serif", 22))
        .map_err(|e| err(&e))?;
    let (plot_area, legend_area) = root.split_horizontally(root.dim_in_pixel().0 - LEGEND_WIDTH);
    let rows = plot_area.split_evenly((panels.len(), 1));
    // One time axis for every panel.
    let all: Vec<(f64, f64)> = runs
        .iter()
        .flat_map(|r| r.samples.iter().map(|s| (s.time, 0.0)))
        .collect();
    let (t0, t1, _, _) = bounds(all.iter());
    for (pi, (panel, area)) in panels.iter().zip(rows.iter()).enumerate() {
        let lines: Vec<Drawn> = runs
            .iter()
            .enumerate()
            .flat_map(|(ri, run)| {
                panel
                    .signals
                    .iter()
                    .map(move |sig| (ri, sig, points(run, sig.1)))
            })
            .filter(|(_, _, p)| !p.is_empty())
            .collect();
        let (_, _, y0, y1) = bounds(lines.iter().flat_map(|l| l.2.iter()));
        let pad = ((y1 - y0) * 0.08).max(1e-6);
        let last = pi + 1 == panels.len();
        let mut chart = ChartBuilder::on(area)
            .margin_left(8)
            .margin_right(8)
            .margin_top(4)
            .x_label_area_size(if last { 36 } else { 8 })
            .y_label_area_size(72)
            .build_cartesian_2d(t0..t1, (y0 - pad)..(y1 + pad))
            .map_err(|e| err(&e))?;
        let mut mesh = chart.configure_mesh();
        mesh.y_desc(panel.y_label)
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 14))
            .y_labels(5)
            .x_labels(10);
        if last {
            mesh.x_desc("time [s]");
        } else {
            mesh.x_label_formatter(&|_| String::new());
        }
        mesh.draw().map_err(|e| err(&e))?;
        // Metric windows of this panel's signals, shaded, with their label.
        // Windows of the same span share one shading and one label.
        let mut shown: Vec<Window> = Vec::new();
        for w in windows
            .iter()
            .filter(|w| panel.metric_signals.contains(&w.signal.as_str()))
        {
            match shown
                .iter_mut()
                .find(|x| x.t_start == w.t_start && x.t_end == w.t_end)
            {
                Some(x) => {
                    x.label.push_str("; ");
                    x.label.push_str(&w.label);
                }
                None => shown.push(w.clone()),
            }
        }
        // A shaded span of the panel with its label at the top left (text colour `ink`).
        let mut shade = |a: f64, b: f64, fill: RGBAColor, label: Option<String>, ink: RGBColor| {
            let (a, b) = (a.max(t0), b.min(t1));
            if b <= a {
                return Ok(());
            }
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(a, y0 - pad), (b, y1 + pad)],
                    fill.filled(),
                )))
                .map_err(|e| err(&e))?;
            if let Some(l) = label {
                chart
                    .draw_series(std::iter::once(Text::new(
                        l,
                        (a, y1 + pad),
                        ("sans-serif", 11).into_font().color(&ink),
                    )))
                    .map_err(|e| err(&e))?;
            }
            Ok::<(), String>(())
        };
        // With contact: the stretches the (first) run's load spends on a surface, shaded.
        for (k, &(a, b)) in contact_intervals(runs).iter().enumerate() {
            let label = (k == 0 && pi == 0).then(|| "load on a surface".to_string());
            shade(
                a,
                b,
                RGBColor(170, 120, 50).mix(0.16),
                label,
                RGBColor(130, 90, 30),
            )?;
        }
        for w in &shown {
            let fill = RGBColor(120, 120, 120).mix(0.12);
            shade(
                w.t_start,
                w.t_end,
                fill,
                Some(w.label.clone()),
                RGBColor(80, 80, 80),
            )?;
        }
        for (ri, sig, pts) in &lines {
            let color = PALETTE[ri % PALETTE.len()];
            match sig.2 {
                Stroke::Solid => chart
                    .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
                    .map(|_| ()),
                Stroke::Dashed => chart
                    .draw_series(DashedLineSeries::new(
                        pts.iter().copied(),
                        6,
                        4,
                        color.mix(0.85).stroke_width(1),
                    ))
                    .map(|_| ()),
                Stroke::Dotted => chart
                    .draw_series(DashedLineSeries::new(
                        pts.iter().copied(),
                        2,
                        3,
                        color.stroke_width(2),
                    ))
                    .map(|_| ()),
            }
            .map_err(|e| err(&e))?;
        }
    }
    // The legend: one entry per run (its colour), then the line styles.
    let mut y = 40;
    let entry = |y: i32, text: &str, color: RGBColor, stroke: Stroke| -> Result<(), String> {
        let (x0, x1) = (10, 40);
        match stroke {
            Stroke::Solid => legend_area.draw(&PathElement::new(
                vec![(x0, y), (x1, y)],
                color.stroke_width(2),
            )),
            Stroke::Dashed => legend_area
                .draw(&PathElement::new(
                    vec![(x0, y), (x0 + 10, y)],
                    color.stroke_width(1),
                ))
                .and_then(|_| {
                    legend_area.draw(&PathElement::new(
                        vec![(x0 + 18, y), (x1, y)],
                        color.stroke_width(1),
                    ))
                }),
            Stroke::Dotted => legend_area
                .draw(&PathElement::new(
                    vec![(x0, y), (x0 + 4, y)],
                    color.stroke_width(2),
                ))
                .and_then(|_| {
                    legend_area.draw(&PathElement::new(
                        vec![(x0 + 12, y), (x0 + 16, y)],
                        color.stroke_width(2),
                    ))
                })
                .and_then(|_| {
                    legend_area.draw(&PathElement::new(
                        vec![(x0 + 24, y), (x0 + 28, y)],
                        color.stroke_width(2),
                    ))
                }),
        }
        .map_err(|e| e.to_string())?;
        legend_area
            .draw(&Text::new(
                text.to_string(),
                (x1 + 8, y - 7),
                ("sans-serif", 13),
            ))
            .map_err(|e| e.to_string())
    };
    if runs.len() > 1 || runs.first().is_some_and(|r| !r.label.is_empty()) {
        for (ri, run) in runs.iter().enumerate() {
            entry(y, run.label, PALETTE[ri % PALETTE.len()], Stroke::Solid)?;
            y += 22;
        }
        y += 12;
    }
    let gray = RGBColor(90, 90, 90);
    entry(y, "actual", gray, Stroke::Solid)?;
    entry(y + 22, "desired / estimate", gray, Stroke::Dashed)?;
    if panels
        .iter()
        .any(|p| p.signals.iter().any(|s| s.2 == Stroke::Dotted))
    {
        entry(y + 44, "load", gray, Stroke::Dotted)?;
    }
    if !windows.is_empty() {
        legend_area
            .draw(&Rectangle::new(
                [(10, y + 62), (40, y + 76)],
                RGBColor(120, 120, 120).mix(0.12).filled(),
            ))
            .map_err(|e| e.to_string())?;
        legend_area
            .draw(&Text::new(
                "metric window".to_string(),
                (48, y + 62),
                ("sans-serif", 13),
            ))
            .map_err(|e| e.to_string())?;
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// Writes one stacked figure as `dir/NAME.png` and `dir/NAME.svg`, each under a temporary name
/// renamed when complete.
fn write_figure(
    dir: &Path,
    name: &str,
    title: &str,
    panels: &[Panel],
    runs: &[PlotRun],
    windows: &[Window],
    written: &mut Vec<PathBuf>,
) -> Result<()> {
    register_font();
    let size = (WIDTH, PANEL_HEIGHT * panels.len() as u32 + 50);
    let png = dir.join(format!("{name}.png"));
    let tmp = dir.join(format!(".{name}.{}.partial.png", std::process::id()));
    draw_stack(
        BitMapBackend::new(&tmp, size).into_drawing_area(),
        title,
        panels,
        runs,
        windows,
    )
    .map_err(|e| anyhow!("{}: {e}", png.display()))?;
    super::rename_into_place(&tmp, &png)?;
    written.push(png);
    let svg = dir.join(format!("{name}.svg"));
    let tmp = dir.join(format!(".{name}.{}.partial.svg", std::process::id()));
    draw_stack(
        SVGBackend::new(&tmp, size).into_drawing_area(),
        title,
        panels,
        runs,
        windows,
    )
    .map_err(|e| anyhow!("{}: {e}", svg.display()))?;
    super::rename_into_place(&tmp, &svg)?;
    written.push(svg);
    Ok(())
}

/// The stretches `[start, end]` [s] the first run's load spends on a surface (resting or
/// sliding), for a run with contact; empty otherwise.
fn contact_intervals(runs: &[PlotRun]) -> Vec<(f64, f64)> {
    let Some(run) = runs.first() else {
        return Vec::new();
    };
    let mut out: Vec<(f64, f64)> = Vec::new();
    let mut open = false;
    for s in run.samples {
        let on = s.contact.is_some_and(|c| c.state.on_surface());
        match (on, open) {
            (true, false) => out.push((s.time, s.time)),
            (true, true) | (false, true) => {
                if let Some(last) = out.last_mut() {
                    last.1 = s.time;
                }
            }
            (false, false) => {}
        }
        open = on;
    }
    out
}

/// Writes the figures of one or more runs of a scenario into `dir` (PNG and SVG each): load
/// velocity, altitude, swing, attitude, tension, rotors, the load's position and path for a
/// position reference, and `paper_figure` in the layout of the paper's own figure for the
/// experiment when `layout` is given. `windows` are shaded where their signal is shown.
pub fn write_run_plots(
    dir: &Path,
    runs: &[PlotRun],
    windows: &[Window],
    layout: Option<PaperLayout>,
) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create plot directory {}", dir.display()))?;
    let mut written = Vec::new();
    let figures: Vec<(&str, &str, Vec<Panel>)> = vec![
        ("load_velocity", "Load velocity", panels_velocity()),
        ("altitude", "Altitude", vec![panel_altitude()]),
        ("swing", "Swing angles", panels_swing()),
        ("attitude", "UAV attitude", panels_attitude()),
        (
            "tension",
            "Cable tension: estimate vs truth",
            vec![panel_tension()],
        ),
        ("rotors", "Rotor thrusts", panels_rotors()),
    ];
    for (name, title, panels) in &figures {
        write_figure(dir, name, title, panels, runs, windows, &mut written)?;
    }
    let position_reference = runs.iter().any(|r| {
        r.samples
            .iter()
            .any(|s| s.reference.is_some_and(|x| x.load_position.is_some()))
    });
    if position_reference {
        write_figure(
            dir,
            "load_position",
            "Load position",
            &panels_position(),
            runs,
            windows,
            &mut written,
        )?;
        write_path(dir, runs, &mut written)?;
    }
    if let Some(layout) = layout {
        let (title, panels): (&str, Vec<Panel>) = match layout {
            PaperLayout::Attitude => ("Attitude tracking (the paper's Fig. 5)", panels_attitude()),
            PaperLayout::RollBench => (
                "Roll bench (the paper's Fig. 7): attitude and rotors",
                std::iter::once(panels_attitude().remove(0))
                    .chain(panels_rotors())
                    .collect(),
            ),
            PaperLayout::Flight => (
                "Flight (the paper's Figs. 8-9): velocity and altitude, swing, attitude, tension, rotors",
                panels_velocity()
                    .into_iter()
                    .take(2)
                    .chain(std::iter::once(panel_altitude()))
                    .chain(panels_swing())
                    .chain(panels_attitude())
                    .chain(std::iter::once(panel_tension()))
                    .chain(panels_rotors())
                    .collect(),
            ),
        };
        write_figure(
            dir,
            "paper_figure",
            title,
            &panels,
            runs,
            windows,
            &mut written,
        )?;
    }
    Ok(written)
}

/// The load's path seen from above (north up, east right), actual solid, desired dashed.
fn write_path(dir: &Path, runs: &[PlotRun], written: &mut Vec<PathBuf>) -> Result<()> {
    register_font();
    let path = dir.join("load_path.png");
    let tmp = dir.join(format!(".load_path.{}.partial.png", std::process::id()));
    {
        let root = BitMapBackend::new(&tmp, (900, 800)).into_drawing_area();
        let err = |e: &dyn std::fmt::Display| anyhow!("{}: {e}", path.display());
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let pts: Vec<(f64, f64)> = runs
            .iter()
            .flat_map(|r| r.samples.iter())
            .flat_map(|s| {
                let d = s.reference.and_then(|r| r.load_position);
                std::iter::once((s.load_position.y, s.load_position.x)).chain(d.map(|p| (p.y, p.x)))
            })
            .collect();
        let (x0, x1, y0, y1) = bounds(pts.iter());
        // Equal scales on both axes.
        let half = 0.55 * (x1 - x0).max(y1 - y0);
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let mut chart = ChartBuilder::on(&root)
            .caption("Load path from above", ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d((cx - half)..(cx + half), (cy - half)..(cy + half))
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("east [m]")
            .y_desc("north [m]")
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(|e| err(&e))?;
        for (ri, run) in runs.iter().enumerate() {
            let color = PALETTE[ri % PALETTE.len()];
            let actual: Vec<(f64, f64)> = run
                .samples
                .iter()
                .map(|s| (s.load_position.y, s.load_position.x))
                .collect();
            let desired: Vec<(f64, f64)> = run
                .samples
                .iter()
                .filter_map(|s| s.reference?.load_position.map(|p| (p.y, p.x)))
                .collect();
            let name = if run.label.is_empty() {
                "load"
            } else {
                run.label
            };
            chart
                .draw_series(LineSeries::new(actual, color.stroke_width(2)))
                .map_err(|e| err(&e))?
                .label(name.to_string())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            chart
                .draw_series(DashedLineSeries::new(
                    desired,
                    6,
                    4,
                    color.mix(0.85).stroke_width(1),
                ))
                .map_err(|e| err(&e))?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::LowerRight)
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))?;
    }
    super::rename_into_place(&tmp, &path)?;
    written.push(path);
    Ok(())
}

/// The bounding box `(x0, x1, y0, y1)` of some points, never empty or degenerate: a span that
/// round-off would absorb is widened to a millionth of the value (at least 1 s in x, 1e-6 in
/// y), so that an axis of huge but constant values still has ticks to draw (an empty span made
/// the tick search of the plotting library run for ever).
/// Values are clamped to ±[`PLOT_LIMIT`] first, so every span and its padding stay finite
/// (values near `f64::MAX` overflowed `x1 - x0` to infinity, and the tick search never ended).
fn bounds<'a>(points: impl Iterator<Item = &'a (f64, f64)>) -> (f64, f64, f64, f64) {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in points {
        let (x, y) = (plotted(x), plotted(y));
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

/// The largest magnitude a figure's axis reaches (beyond any physical value a run or a sweep
/// produces; larger values are drawn at it).
const PLOT_LIMIT: f64 = 1e15;

/// `x` as drawn: clamped to ±[`PLOT_LIMIT`] (NaN stays NaN, and is skipped by `bounds`).
fn plotted(x: f64) -> f64 {
    x.clamp(-PLOT_LIMIT, PLOT_LIMIT)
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
            .draw_series(
                p.iter()
                    .filter(|(x, y)| x.is_finite() && y.is_finite())
                    .map(|&(x, y)| Circle::new((plotted(x), plotted(y)), 3, c.filled())),
            )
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

/// A spectrum figure: one line per named set of `(frequency, density)` points, on logarithmic
/// axes (points that are not positive are left out); `path` is written under a temporary name
/// and renamed when complete.
pub fn spectra(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    sets: &[(String, Vec<(f64, f64)>)],
) -> Result<()> {
    register_font();
    let positive = |p: &&(f64, f64)| p.0 > 0.0 && p.1 > 0.0 && p.0.is_finite() && p.1.is_finite();
    let (x0, x1, y0, y1) = bounds(sets.iter().flat_map(|s| s.1.iter().filter(positive)));
    if !(x0 > 0.0 && y0 > 0.0) {
        return Err(anyhow!("{}: no positive values to draw", path.display()));
    }
    // Six decades below the highest density: what lies under that (round-off, a case without
    // the effect) is left out, and its legend says so.
    let y0 = y0.max(y1 * 1e-6);
    let shown = |p: &&(f64, f64)| positive(p) && p.1 >= y0;
    let tmp = path.with_file_name(format!(
        ".{}.{}.partial.png",
        path.file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("spectra"),
        std::process::id()
    ));
    let err = |e: &dyn std::fmt::Display| anyhow!("{}: {e}", path.display());
    {
        let root = BitMapBackend::new(&tmp, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(80)
            .build_cartesian_2d((x0..x1).log_scale(), (y0 * 0.5..y1 * 2.0).log_scale())
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
            .draw()
            .map_err(|e| err(&e))?;
        for (i, (name, p)) in sets.iter().enumerate() {
            let c = PALETTE[i % PALETTE.len()];
            let label = if p.iter().any(|q| shown(&q)) {
                name.clone()
            } else {
                format!("{name} (below the axis)")
            };
            chart
                .draw_series(LineSeries::new(
                    p.iter().filter(shown).copied(),
                    c.stroke_width(2),
                ))
                .map_err(|e| err(&e))?
                .label(label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(3))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))?;
    }
    super::rename_into_place(&tmp, path)
}

/// One panel of [`panels`]: points per named set against one varied quantity.
pub struct StudyPanel {
    /// Title (the quantity varied).
    pub title: String,
    /// The x axis: its label, and whether it is logarithmic (then `x` is drawn as log₁₀ x).
    pub x_label: String,
    /// Draw x on a logarithmic scale.
    pub log_x: bool,
    /// Points `(x, y)` per named set (y > 0: the y axis is logarithmic).
    pub sets: Vec<(String, Vec<(f64, f64)>)>,
}

/// A grid of panels, two rows, each a line per named set on a logarithmic y axis (points that
/// are not positive are left out), with a dashed horizontal line at `mark` (a bound the figure
/// is about); written under a temporary name and renamed when complete.
pub fn panels(
    path: &Path,
    title: &str,
    y_label: &str,
    mark: f64,
    panels: &[StudyPanel],
) -> Result<()> {
    register_font();
    let tmp = path.with_file_name(format!(".panels.{}.partial.png", std::process::id()));
    let err = |e: &dyn std::fmt::Display| anyhow!("{}: {e}", path.display());
    {
        let root = BitMapBackend::new(&tmp, (1500, 900)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let root = root
            .titled(title, ("sans-serif", 26))
            .map_err(|e| err(&e))?;
        let cols = panels.len().div_ceil(2).max(1);
        let areas = root.split_evenly((2, cols));
        for (area, p) in areas.iter().zip(panels) {
            let fx = |x: f64| if p.log_x { x.log10() } else { x };
            let pts: Vec<(f64, f64)> = p
                .sets
                .iter()
                .flat_map(|s| s.1.iter())
                .filter(|(x, y)| *y > 0.0 && y.is_finite() && (!p.log_x || *x > 0.0))
                .map(|&(x, y)| (fx(x), y))
                .chain(std::iter::once((f64::NAN, mark)))
                .collect();
            let (x0, x1, _, y1) = bounds(pts.iter().filter(|q| q.0.is_finite()));
            let y0 = pts
                .iter()
                .map(|q| q.1)
                .fold(f64::INFINITY, f64::min)
                .max(y1 * 1e-6);
            let px = (x1 - x0) * 0.06;
            let mut chart = ChartBuilder::on(area)
                .caption(&p.title, ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d((x0 - px)..(x1 + px), (y0 * 0.7..y1 * 1.5).log_scale())
                .map_err(|e| err(&e))?;
            chart
                .configure_mesh()
                .x_desc(if p.log_x {
                    format!("log₁₀ {}", p.x_label)
                } else {
                    p.x_label.clone()
                })
                .y_desc(y_label)
                .y_label_formatter(&|y| {
                    if *y >= 0.01 && *y < 1e4 {
                        format!("{}", (y * 1e3).round() / 1e3)
                    } else {
                        format!("{y:.0e}")
                    }
                })
                .label_style(("sans-serif", 13))
                .axis_desc_style(("sans-serif", 14))
                .draw()
                .map_err(|e| err(&e))?;
            chart
                .draw_series(DashedLineSeries::new(
                    [(x0 - px, mark), (x1 + px, mark)],
                    6,
                    4,
                    BLACK.stroke_width(1),
                ))
                .map_err(|e| err(&e))?;
            for (i, (name, s)) in p.sets.iter().enumerate() {
                let c = PALETTE[i % PALETTE.len()];
                let mut line: Vec<(f64, f64)> = s
                    .iter()
                    .filter(|(x, y)| *y > 0.0 && y.is_finite() && (!p.log_x || *x > 0.0))
                    .map(|&(x, y)| (fx(x), y))
                    .collect();
                line.sort_by(|a, b| a.0.total_cmp(&b.0));
                chart
                    .draw_series(LineSeries::new(line.clone(), c.stroke_width(2)))
                    .map_err(|e| err(&e))?
                    .label(name)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                    });
                chart
                    .draw_series(line.iter().map(|&q| Circle::new(q, 3, c.filled())))
                    .map_err(|e| err(&e))?;
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperLeft)
                .label_font(("sans-serif", 12))
                .draw()
                .map_err(|e| err(&e))?;
        }
        root.present().map_err(|e| err(&e))?;
    }
    super::rename_into_place(&tmp, path)?;
    Ok(())
}

/// Writes a team's figures into `dir` (docs/team.md 7): the one-vehicle figures with a curve
/// per vehicle (its swing, attitude, cable tension and rotors; the load's velocity, position
/// and path, which every vehicle shares, drawn under each).
pub fn write_team_plots(dir: &Path, samples: &[super::TeamSample]) -> Result<Vec<PathBuf>> {
    let n = samples.first().map_or(0, |s| s.states.len());
    let per_vehicle: Vec<Vec<Sample>> = (0..n)
        .map(|i| samples.iter().map(|s| s.vehicle(i)).collect())
        .collect();
    let labels: Vec<String> = (0..n).map(|i| format!("vehicle {i}")).collect();
    let runs: Vec<PlotRun> = per_vehicle
        .iter()
        .zip(&labels)
        .map(|(s, l)| PlotRun {
            label: l,
            samples: s,
        })
        .collect();
    write_run_plots(dir, &runs, &[], None)
}
