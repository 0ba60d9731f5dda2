//! SVG plots beside the CSVs, laid out as an engineer reads them: legends beside the data,
//! never on it; energies and damage against time (with what the energy balance allows,
//! rest phases shaded); force against displacement for each moving boundary condition;
//! and for impact schedules, per impact the peak acceleration, energy lost, rebound speed
//! and damage against the impact number (whole-number ticks), and the contact force of
//! every impact against the time since it began, overlaid.

use std::path::Path;

use peri_core::ImpactRecord;
use plotters::prelude::*;

use crate::history::EnergySample;
use crate::{write_atomic, OutputError};

const SIZE: (u32, u32) = (900, 540);

/// A curve: its legend, what it plots, its colour.
type Curve<T> = (&'static str, fn(&T) -> f64, RGBColor);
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

/// The width of the legend beside a panel [px].
const LEGEND: u32 = 230;
/// The shade of rest phases.
const SHADE: RGBColor = RGBColor(225, 225, 225);

/// Energies [J] against time [µs]: kinetic, strain, rigid kinetic, contact and total, and
/// the balance's budget (initial + work − dissipated), which the total follows; below,
/// the mean and the largest damage against time. The `rests` (start, end [s]) between
/// impacts, when the target's velocities are damped, are shaded.
pub fn energy(
    path: &Path,
    samples: &[EnergySample],
    rests: &[(f64, f64)],
) -> Result<(), OutputError> {
    let err = fail(path);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (SIZE.0 + LEGEND, 2 * SIZE.1 - 140))
            .into_drawing_area();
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
        let rests: Vec<(f64, f64)> = rests.iter().map(|r| (r.0 * 1e6, r.1 * 1e6)).collect();
        over_time(&top, "Energy", "energy [J]", samples, &energies, &rests).map_err(&err)?;
        let damage: [Curve<EnergySample>; 2] = [
            ("mean", |s| s.mean_damage, BLUE),
            ("largest", |s| s.max_damage, RED),
        ];
        over_time(&bottom, "Damage", "damage", samples, &damage, &rests).map_err(&err)?;
        root.present().map_err(|e| err(e.to_string()))?;
    }
    write_atomic(path, svg.as_bytes())
}

/// One panel of `curves` against time [µs], with their legend and the `shaded` spans
/// [µs].
fn over_time<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    caption: &str,
    y_desc: &str,
    samples: &[EnergySample],
    curves: &[Curve<EnergySample>],
    shaded: &[(f64, f64)],
) -> Result<(), String> {
    let lines: Vec<Line<'_>> = curves
        .iter()
        .map(|&(name, f, color)| {
            (
                name.into(),
                samples.iter().map(|s| (s.time * 1e6, f(s))).collect(),
                color,
            )
        })
        .collect();
    let shade = (!shaded.is_empty()).then_some(("rest (damped)", shaded));
    lines_panel(area, caption, ("time [µs]", y_desc), &lines, shade)
}

/// A curve as points: its legend, its (x, y) points, its colour.
type Line<'a> = (std::borrow::Cow<'a, str>, Vec<(f64, f64)>, RGBColor);

/// One panel of `lines`, with axes `desc` (x, y), a legend to its right, and the spans of
/// x of `shaded` drawn behind the lines under its name.
fn lines_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    caption: &str,
    (x_desc, y_desc): (&str, &str),
    lines: &[Line<'_>],
    shaded: Option<(&str, &[(f64, f64)])>,
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let (plot, side) = area.split_horizontally(area.dim_in_pixel().0.saturating_sub(LEGEND));
    let points = || lines.iter().flat_map(|l| l.1.iter());
    let (x0, x1) = range(points().map(|p| p.0));
    let (y0, y1) = range(points().map(|p| p.1));
    let mut chart = ChartBuilder::on(&plot)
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
    if let Some((_, spans)) = shaded {
        let boxes = spans
            .iter()
            .map(|&(a, b)| Rectangle::new([(a.max(x0), y0), (b.min(x1), y1)], SHADE.filled()));
        chart.draw_series(boxes).map_err(e)?;
    }
    for (_, pts, color) in lines {
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
            .map_err(e)?;
    }
    let mut entries: Vec<(&str, ShapeStyle)> = lines
        .iter()
        .map(|(name, _, color)| (name.as_ref(), color.stroke_width(2)))
        .collect();
    if let Some((name, _)) = shaded {
        entries.push((name, SHADE.stroke_width(10)));
    }
    legend(&side, &entries).map_err(e)
}

/// A legend in its own area: a stroke of each entry's style and its name, top down.
fn legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    entries: &[(&str, ShapeStyle)],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let named = entries.iter().filter(|(name, _)| !name.is_empty());
    for (k, (name, style)) in named.enumerate() {
        let y = 50 + 24 * k as i32;
        area.draw(&PathElement::new([(6, y), (30, y)], *style))?;
        area.draw(&Text::new(
            name.to_string(),
            (38, y - 7),
            ("sans-serif", 14).into_font(),
        ))?;
    }
    Ok(())
}

/// Force [N] against displacement [mm] of each moving boundary condition and indenter:
/// `curves` are its name and its (displacement [m], force along its motion [N]) points.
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
                name.as_str().into(),
                pts.iter().map(|p| (p.0 * 1e3, p.1)).collect(),
                color,
            )
        })
        .collect();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (SIZE.0 + LEGEND, SIZE.1)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let axes = ("displacement [mm]", "force along the motion [N]");
        lines_panel(&root, "Force against displacement", axes, &lines, None).map_err(&err)?;
        root.present().map_err(|e| err(e.to_string()))?;
    }
    write_atomic(path, svg.as_bytes())
}

/// One impact's contact force over time: its number, and its (time since it began [s],
/// force on the impactor [N]) points.
pub type ImpactTrace = (u32, Vec<(f64, f64)>);

/// Per impact, against the impact number: peak acceleration [m/s²], energy lost [J],
/// rebound speed [m/s] and the damage after it (mean and largest), one panel each; below,
/// when `traces` has any, the contact force of every impact against the time since it
/// began, overlaid and coloured from the first impact (blue) to the last (red).
pub fn impacts(
    path: &Path,
    records: &[ImpactRecord],
    traces: &[ImpactTrace],
) -> Result<(), OutputError> {
    let err = fail(path);
    let panel_h = SIZE.1 - 170;
    let height = 2 * panel_h + if traces.is_empty() { 0 } else { SIZE.1 };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (SIZE.0 + LEGEND, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let (grid, below) = root.split_vertically(2 * panel_h);
        let panels = grid.split_evenly((2, 2));
        let quantities: [(&str, &str, &[Per]); 4] = [
            (
                "Peak acceleration",
                "[m/s²]",
                &[(|r| r.peak_acceleration, BLUE)],
            ),
            ("Energy lost", "[J]", &[(|r| r.energy_lost, RED)]),
            ("Rebound speed", "[m/s]", &[(|r| r.rebound_speed, GREEN)]),
            (
                "Damage after: mean (blue), largest (red)",
                "damage",
                &[(|r| r.mean_damage, BLUE), (|r| r.max_damage, RED)],
            ),
        ];
        for (panel, (caption, desc, series)) in panels.iter().zip(quantities) {
            per_impact(panel, caption, desc, records, series).map_err(&err)?;
        }
        if !traces.is_empty() {
            let last = traces.len().saturating_sub(1).max(1) as f64;
            // The legend names a few, spread from the first to the last.
            let step = traces.len().div_ceil(12).max(1);
            let lines: Vec<Line<'_>> = traces
                .iter()
                .enumerate()
                .map(|(k, (n, pts))| {
                    let f = k as f64 / last;
                    let color = RGBColor((255.0 * f) as u8, 40, (255.0 * (1.0 - f)) as u8);
                    let pts = pts.iter().map(|p| (p.0 * 1e6, p.1)).collect();
                    let shown = k % step == 0 || k + 1 == traces.len();
                    let name = if shown {
                        format!("impact {n}")
                    } else {
                        String::new()
                    };
                    (name.into(), pts, color)
                })
                .collect();
            let axes = ("time since the impact began [µs]", "contact force [N]");
            lines_panel(&below, "Contact force of each impact", axes, &lines, None)
                .map_err(&err)?;
        }
        root.present().map_err(|e| err(e.to_string()))?;
    }
    write_atomic(path, svg.as_bytes())
}

/// A quantity of each impact and its colour.
type Per = (fn(&ImpactRecord) -> f64, RGBColor);

/// One panel of `series` against the impact number.
fn per_impact<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    caption: &str,
    desc: &str,
    records: &[ImpactRecord],
    series: &[Per],
) -> Result<(), String> {
    let series: Vec<(Vec<(f64, f64)>, RGBColor)> = series
        .iter()
        .map(|&(f, color)| {
            (
                records.iter().map(|r| (r.index as f64, f(r))).collect(),
                color,
            )
        })
        .collect();
    let axes = ("impact", Some(desc));
    numbered_panel(area, caption, PANEL, axes, records.len(), &series)
}

/// A panel's sizes [px]: caption font, margin, x and y label areas.
type Sizes = (u32, u32, u32, u32);
/// An impact plot's panel.
const PANEL: Sizes = (18, 10, 36, 80);
/// A sweep's panel, twelve to a figure.
const SMALL: Sizes = (16, 8, 28, 70);

/// One panel of `series` (points, colour) against whole numbers (impacts, runs), each a
/// line with its points marked, with ticks at whole numbers only (an axis of 1.2, 1.4 …
/// impacts reads as nonsense), as many as `count` up to 12; axes `desc` (x, y).
fn numbered_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    caption: &str,
    (font, margin, x_area, y_area): Sizes,
    (x_desc, y_desc): (&str, Option<&str>),
    count: usize,
    series: &[(Vec<(f64, f64)>, RGBColor)],
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let points = || series.iter().flat_map(|s| s.0.iter());
    let (x0, x1) = range(points().map(|p| p.0));
    let (y0, y1) = range(points().map(|p| p.1));
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", font))
        .margin(margin)
        .x_label_area_size(x_area)
        .y_label_area_size(y_area)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    let mut mesh = chart.configure_mesh();
    mesh.x_labels(count.clamp(2, 12))
        .x_label_formatter(&whole)
        .x_desc(x_desc)
        .y_label_formatter(&|v| format!("{v:.3e}"));
    if let Some(d) = y_desc {
        mesh.y_desc(d);
    }
    mesh.draw().map_err(e)?;
    for (points, color) in series {
        chart
            .draw_series(LineSeries::new(
                points.iter().copied(),
                color.stroke_width(1),
            ))
            .map_err(e)?;
        chart
            .draw_series(points.iter().map(|&p| Circle::new(p, 3, color.filled())))
            .map_err(e)?;
    }
    Ok(())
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
            let series = [(points, BLUE)];
            numbered_panel(panel, name, SMALL, ("run", None), values.len(), &series)
                .map_err(&err)?;
        }
        root.present().map_err(|e| err(e.to_string()))?;
    }
    write_atomic(path, svg.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The x coordinates [px] at which `svg` writes `text`, and the largest x of a point
    /// of the lines of more than `points` points.
    fn layout(svg: &str, text: &str, points: usize) -> (Vec<f64>, f64) {
        let at = svg
            .split("<text")
            .skip(1)
            .filter(|t| {
                t.split_once('>')
                    .is_some_and(|(_, body)| body.trim_start().starts_with(&format!("{text}\n")))
            })
            .filter_map(|t| t.split("x=\"").nth(1)?.split('"').next()?.parse().ok())
            .collect();
        // The data's lines, not the legend's strokes (two points each).
        let right = svg
            .split("points=\"")
            .skip(1)
            .map(|p| {
                p.split('"')
                    .next()
                    .unwrap_or("")
                    .split_whitespace()
                    .collect::<Vec<_>>()
            })
            .filter(|pts| pts.len() > points)
            .flatten()
            .filter_map(|xy| xy.split(',').next()?.parse::<f64>().ok())
            .fold(0.0, f64::max);
        (at, right)
    }

    fn sample(t: f64) -> EnergySample {
        EnergySample {
            time: t,
            kinetic: t.sin().abs(),
            strain: t.cos().abs(),
            rigid_kinetic: 0.5,
            contact: 0.0,
            budget: 1.5,
            mean_damage: 0.01 * t,
            max_damage: 0.1 * t,
        }
    }

    #[test]
    fn legends_stand_beside_the_data_and_rests_are_shaded() {
        let dir = std::env::temp_dir().join(format!("peri-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let samples: Vec<EnergySample> = (0..50).map(|k| sample(k as f64 * 1e-6)).collect();
        let path = dir.join("history.svg");
        energy(&path, &samples, &[(10e-6, 20e-6)]).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        // (The legend's strokes have two points each.)
        let (legend, right) = layout(&svg, "bond strain", 2);
        assert!(!legend.is_empty(), "no legend entry");
        assert!(
            legend.iter().all(|&x| x > right),
            "legend at {legend:?}, data to {right}"
        );
        assert_eq!(
            layout(&svg, "rest (damped)", 2).0.len(),
            2,
            "one entry a panel"
        );
        assert!(svg.contains("fill=\"#E1E1E1\""), "no shaded rest");

        let records: Vec<ImpactRecord> = (1..=3)
            .map(|k| ImpactRecord {
                index: k,
                peak_acceleration: 1e5 * k as f64,
                rebound_speed: 10.0 / k as f64,
                mean_damage: 0.1 * k as f64,
                max_damage: 0.3 * k as f64,
                ..Default::default()
            })
            .collect();
        let traces: Vec<ImpactTrace> = (1..=3)
            .map(|k| {
                (
                    k,
                    (0..10).map(|j| (j as f64 * 1e-6, (j * k) as f64)).collect(),
                )
            })
            .collect();
        let path = dir.join("impacts.svg");
        impacts(&path, &records, &traces).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        for text in [
            "Rebound speed",
            "Contact force of each impact",
            "impact 1",
            "impact 3",
        ] {
            assert!(svg.contains(&format!("\n{text}\n")), "{text}");
        }
        // The force traces have ten points; the panels above, three.
        let (legend, right) = layout(&svg, "impact 2", 5);
        assert!(legend.iter().all(|&x| x > right) && !legend.is_empty());
        // Ticks at whole impacts only.
        assert!(!svg.contains("\n1.5\n") && svg.contains("\n2\n"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
