//! SVG plots beside the CSVs: energies against time (with what the energy balance allows),
//! force against displacement for each moving boundary condition, and for impact
//! schedules the peak acceleration and the energy lost against the impact number.

use std::path::Path;

use peri_core::ImpactRecord;
use plotters::prelude::*;

use crate::history::EnergySample;
use crate::{write_atomic, OutputError};

const SIZE: (u32, u32) = (900, 540);

/// A curve: its legend, what it plots, its colour.
type Curve<T> = (&'static str, fn(&T) -> f64, RGBColor);
/// A panel of the impact plot: caption, axis label, quantity, colour.
type Panel = (
    &'static str,
    &'static str,
    fn(&ImpactRecord) -> f64,
    RGBColor,
);

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = if hi > lo {
        0.05 * (hi - lo)
    } else {
        lo.abs().max(1e-30)
    };
    (lo - pad, hi + pad)
}

/// A whole number's label; nothing for a tick between two.
fn whole(v: &f64) -> String {
    if (v - v.round()).abs() < 1e-6 {
        format!("{:.0}", v.round())
    } else {
        String::new()
    }
}

fn fail(path: &Path) -> impl Fn(String) -> OutputError + '_ {
    move |message| OutputError::Plot {
        path: path.to_owned(),
        message,
    }
}

/// Energies [J] against time [µs]: kinetic, strain, rigid kinetic, contact and total, and
/// the balance's budget (initial + work − dissipated), which the total follows; below,
/// the mean and the largest damage against time.
pub fn energy(path: &Path, samples: &[EnergySample]) -> Result<(), OutputError> {
    let err = fail(path);
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (SIZE.0, 2 * SIZE.1 - 140)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let (top, bottom) = root.split_vertically(SIZE.1);
        let energies: [Curve<EnergySample>; 6] = [
            ("kinetic (nodes)", |s| s.kinetic, BLUE),
            ("bond strain", |s| s.strain, RED),
            ("impactors", |s| s.rigid_kinetic, GREEN),
            ("contact", |s| s.contact, MAGENTA),
            ("total", |s| s.total(), BLACK),
            (
                "initial + work − dissipated",
                |s| s.budget,
                RGBColor(150, 150, 150),
            ),
        ];
        over_time(&top, "Energy", "energy [J]", samples, &energies).map_err(&err)?;
        let damage: [Curve<EnergySample>; 2] = [
            ("mean", |s| s.mean_damage, BLUE),
            ("largest", |s| s.max_damage, RED),
        ];
        over_time(&bottom, "Damage", "damage", samples, &damage).map_err(&err)?;
        root.present().map_err(|e| err(e.to_string()))?;
    }
    write_atomic(path, svg.as_bytes())
}

/// One panel of `curves` against time [µs], with their legend.
fn over_time<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    caption: &str,
    y_desc: &str,
    samples: &[EnergySample],
    curves: &[Curve<EnergySample>],
) -> Result<(), String> {
    let lines: Vec<Line<'_>> = curves
        .iter()
        .map(|&(name, f, color)| {
            (
                name,
                samples.iter().map(|s| (s.time * 1e6, f(s))).collect(),
                color,
            )
        })
        .collect();
    lines_panel(area, caption, ("time [µs]", y_desc), &lines)
}

/// A curve as points: its legend, its (x, y) points, its colour.
type Line<'a> = (&'a str, Vec<(f64, f64)>, RGBColor);

/// One panel of `lines`, with axes `desc` (x, y) and a legend.
fn lines_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    caption: &str,
    (x_desc, y_desc): (&str, &str),
    lines: &[Line<'_>],
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let points = || lines.iter().flat_map(|l| l.1.iter());
    let (x0, x1) = range(points().map(|p| p.0));
    let (y0, y1) = range(points().map(|p| p.1));
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .y_label_formatter(&|v| format!("{v:.3e}"))
        .draw()
        .map_err(e)?;
    for (name, pts, color) in lines {
        let color = *color;
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
            .map_err(e)?
            .label(*name)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(e)
}

/// Force [N] against displacement [mm] of each moving boundary condition: `curves` are
/// its name and its (displacement [m], force along its motion [N]) points.
pub fn force_displacement(
    path: &Path,
    curves: &[(String, Vec<(f64, f64)>)],
) -> Result<(), OutputError> {
    let err = fail(path);
    let colors = [BLUE, RED, GREEN, MAGENTA, BLACK];
    let lines: Vec<Line<'_>> = curves
        .iter()
        .zip(colors.iter().cycle())
        .map(|((name, pts), &color)| {
            (
                name.as_str(),
                pts.iter().map(|p| (p.0 * 1e3, p.1)).collect(),
                color,
            )
        })
        .collect();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let axes = ("displacement [mm]", "force along the motion [N]");
        lines_panel(&root, "Force against displacement", axes, &lines).map_err(&err)?;
        root.present().map_err(|e| err(e.to_string()))?;
    }
    write_atomic(path, svg.as_bytes())
}

/// Peak acceleration [m/s²] and energy lost [J] against the impact number, one panel each.
pub fn impacts(path: &Path, records: &[ImpactRecord]) -> Result<(), OutputError> {
    let err = fail(path);
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (SIZE.0, 2 * SIZE.1 - 200)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let panels = root.split_evenly((2, 1));
        let (n0, n1) = range(records.iter().map(|r| r.index as f64));
        let quantities: [Panel; 2] = [
            (
                "Peak acceleration",
                "peak acceleration [m/s²]",
                |r| r.peak_acceleration,
                BLUE,
            ),
            ("Energy lost", "energy lost [J]", |r| r.energy_lost, RED),
        ];
        for (panel, (caption, desc, f, color)) in panels.iter().zip(quantities) {
            let (y0, y1) = range(records.iter().map(f));
            let mut chart = ChartBuilder::on(panel)
                .caption(caption, ("sans-serif", 20))
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(80)
                .build_cartesian_2d(n0..n1, y0..y1)
                .map_err(|e| err(e.to_string()))?;
            // Ticks at whole impacts only (an axis of 1.2, 1.4 … impacts reads as nonsense).
            chart
                .configure_mesh()
                .x_labels(records.len().clamp(2, 12))
                .x_label_formatter(&whole)
                .x_desc("impact")
                .y_desc(desc)
                .y_label_formatter(&|v| format!("{v:.3e}"))
                .draw()
                .map_err(|e| err(e.to_string()))?;
            let points = records.iter().map(|r| (r.index as f64, f(r)));
            chart
                .draw_series(LineSeries::new(points.clone(), color.stroke_width(1)))
                .map_err(|e| err(e.to_string()))?;
            chart
                .draw_series(points.map(|p| Circle::new(p, 3, color.filled())))
                .map_err(|e| err(e.to_string()))?;
        }
        root.present().map_err(|e| err(e.to_string()))?;
    }
    write_atomic(path, svg.as_bytes())
}

/// A sweep's figures against the run number, one panel each (3 × 4 at most); a run that
/// lacks a figure is left out of its panel.
pub fn sweep(path: &Path, series: &[(&str, Vec<Option<f64>>)]) -> Result<(), OutputError> {
    let err = fail(path);
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (SIZE.0 + 300, SIZE.1 + 300)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let panels = root.split_evenly((3, 4));
        for (panel, (name, values)) in panels.iter().zip(series) {
            let points: Vec<(f64, f64)> = values
                .iter()
                .enumerate()
                .filter_map(|(k, v)| v.filter(|x| x.is_finite()).map(|x| ((k + 1) as f64, x)))
                .collect();
            let (x0, x1) = range(points.iter().map(|p| p.0));
            let (y0, y1) = range(points.iter().map(|p| p.1));
            let mut chart = ChartBuilder::on(panel)
                .caption(*name, ("sans-serif", 16))
                .margin(8)
                .x_label_area_size(28)
                .y_label_area_size(70)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(|e| err(e.to_string()))?;
            chart
                .configure_mesh()
                .x_labels(values.len().clamp(2, 12))
                .x_label_formatter(&whole)
                .x_desc("run")
                .y_label_formatter(&|v| format!("{v:.3e}"))
                .draw()
                .map_err(|e| err(e.to_string()))?;
            chart
                .draw_series(LineSeries::new(
                    points.iter().copied(),
                    BLUE.stroke_width(1),
                ))
                .map_err(|e| err(e.to_string()))?;
            chart
                .draw_series(points.iter().map(|&p| Circle::new(p, 3, BLUE.filled())))
                .map_err(|e| err(e.to_string()))?;
        }
        root.present().map_err(|e| err(e.to_string()))?;
    }
    write_atomic(path, svg.as_bytes())
}
