//! SVG line and scatter charts (plotters' SVG backend only: no system fonts or C libraries).
//!
//! The legend is drawn in a strip below the plotting area, never over a trace. A chart can
//! carry marks (vertical lines, horizontal bands, shaded time spans: a stop, a tolerance
//! band, a scoring window), each with its legend entry, and a fixed y range (a zoomed
//! view: the traces are clipped to it, not squashed onto its edge).

use std::path::Path;

use plotters::prelude::*;
use thiserror::Error;

/// A chart could not be drawn or written.
#[derive(Debug, Error)]
#[error("cannot write plot {path}: {reason}")]
pub struct PlotError {
    pub path: String,
    pub reason: String,
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    Line,
    /// A dashed line: a trace that may run on top of another stays readable.
    Dashed,
    Points,
}

/// One named series of (x, y) points.
#[derive(Debug, Clone)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub style: Style,
    /// Line width [px] (lines) or radius (points).
    pub width: u32,
    /// `None`: the palette colour of the series' position.
    pub color: Option<(u8, u8, u8)>,
}

impl Series {
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: Style::Line,
            width: 2,
            color: None,
        }
    }
    pub fn dashed(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            style: Style::Dashed,
            ..Self::line(label, points)
        }
    }
    pub fn points(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: Style::Points,
            width: 4,
            color: None,
        }
    }
    /// The same series drawn `width` px wide.
    #[must_use]
    pub fn width(mut self, width: u32) -> Self {
        self.width = width.max(1);
        self
    }
    /// The same series in a fixed colour.
    #[must_use]
    pub fn color(mut self, rgb: (u8, u8, u8)) -> Self {
        self.color = Some(rgb);
        self
    }
}

/// A mark on the chart, with its legend entry. `series` takes the colour of that series
/// (by position); `None` is grey.
#[derive(Debug, Clone, PartialEq)]
pub enum Mark {
    /// A dashed vertical line at `x`.
    VLine {
        x: f64,
        series: Option<usize>,
        label: String,
    },
    /// A shaded horizontal band `y0..y1` over the whole x range.
    HBand { y0: f64, y1: f64, label: String },
    /// A shaded vertical span `x0..x1` over the whole y range.
    XSpan {
        x0: f64,
        x1: f64,
        series: Option<usize>,
        label: String,
    },
}

/// Axis labels and title of a chart.
#[derive(Debug, Clone, Copy)]
pub struct Chart<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
}

/// What a chart shows beyond its series.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Extras {
    pub marks: Vec<Mark>,
    /// A fixed y range (a zoomed view); `None`: from the data and the marks.
    pub y_range: Option<(f64, f64)>,
}

/// Chart width [px].
const WIDTH: u32 = 900;
/// Height of the plotting part (caption, axes, traces) [px].
const PLOT_HEIGHT: u32 = 500;
/// Height of one legend row [px]; the legend has two entries a row.
const LEGEND_ROW: u32 = 22;
const GREY: RGBColor = RGBColor(110, 110, 110);

/// The series colours, in order: the Okabe-Ito set (told apart also with the common colour
/// vision deficiencies), darkest first; then they repeat.
const PALETTE: [(u8, u8, u8); 7] = [
    (213, 94, 0),    // vermillion
    (0, 114, 178),   // blue
    (0, 158, 115),   // bluish green
    (230, 159, 0),   // orange
    (204, 121, 167), // reddish purple
    (86, 180, 233),  // sky blue
    (120, 120, 40),  // olive (the set's yellow is too light on white)
];

/// The palette colour series `i` gets when it has none of its own (so a chart that leaves a
/// series out can keep the others' colours).
pub fn palette(i: usize) -> (u8, u8, u8) {
    PALETTE[i % PALETTE.len()]
}

fn bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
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
        0.5 * lo.abs().max(1.0)
    };
    (lo - pad, hi + pad)
}

/// The pieces of a polyline inside `y0..=y1`, cut where it crosses a bound (points with a
/// non-finite coordinate end a piece).
pub fn clip_to_y(points: &[(f64, f64)], y0: f64, y1: f64) -> Vec<Vec<(f64, f64)>> {
    let inside = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite() && p.1 >= y0 && p.1 <= y1;
    let cross = |a: (f64, f64), b: (f64, f64), y: f64| -> (f64, f64) {
        let f = (y - a.1) / (b.1 - a.1);
        (a.0 + f * (b.0 - a.0), y)
    };
    let mut pieces: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    let mut prev: Option<(f64, f64)> = None;
    for &p in points {
        let finite = p.0.is_finite() && p.1.is_finite();
        if !finite {
            if current.len() > 1 {
                pieces.push(std::mem::take(&mut current));
            }
            current.clear();
            prev = None;
            continue;
        }
        if let Some(q) = prev {
            match (inside(&q), inside(&p)) {
                (true, true) => current.push(p),
                (true, false) => {
                    current.push(cross(q, p, if p.1 > y1 { y1 } else { y0 }));
                    if current.len() > 1 {
                        pieces.push(std::mem::take(&mut current));
                    }
                    current.clear();
                }
                (false, true) => {
                    current.push(cross(q, p, if q.1 > y1 { y1 } else { y0 }));
                    current.push(p);
                }
                (false, false) => {
                    // Jumping over the whole range between two samples.
                    if (q.1 > y1 && p.1 < y0) || (q.1 < y0 && p.1 > y1) {
                        let (a, b) = if q.1 > y1 { (y1, y0) } else { (y0, y1) };
                        pieces.push(vec![cross(q, p, a), cross(q, p, b)]);
                    }
                }
            }
        } else if inside(&p) {
            current.push(p);
        }
        prev = Some(p);
    }
    if current.len() > 1 {
        pieces.push(current);
    }
    pieces
}

/// Draws `series` into an SVG file at `path`, legend below the traces.
pub fn write_svg(path: &Path, chart: Chart<'_>, series: &[Series]) -> Result<(), PlotError> {
    write_svg_with(path, chart, series, &Extras::default())
}

/// One legend entry: how its swatch looks.
enum Swatch {
    Line(RGBAColor, u32),
    Dashed(RGBAColor, u32),
    Dot(RGBAColor),
    Fill(RGBAColor),
}

/// Draws `series` and `extras` into an SVG file at `path` (900 px wide), legend below.
pub fn write_svg_with(
    path: &Path,
    chart: Chart<'_>,
    series: &[Series],
    extras: &Extras,
) -> Result<(), PlotError> {
    let err = |reason: String| PlotError {
        path: path.display().to_string(),
        reason,
    };
    let color_of = |i: usize| -> RGBAColor {
        match series.get(i).and_then(|s| s.color) {
            Some((r, g, b)) => RGBColor(r, g, b).to_rgba(),
            None => {
                let (r, g, b) = palette(i);
                RGBColor(r, g, b).to_rgba()
            }
        }
    };
    let mark_color = |s: &Option<usize>| s.map_or(GREY.to_rgba(), color_of);
    let mut legend: Vec<(Swatch, String)> = Vec::new();
    for (i, s) in series.iter().enumerate() {
        let c = color_of(i);
        legend.push((
            match s.style {
                Style::Line => Swatch::Line(c, s.width),
                Style::Dashed => Swatch::Dashed(c, s.width),
                Style::Points => Swatch::Dot(c),
            },
            s.label.clone(),
        ));
    }
    for m in &extras.marks {
        legend.push(match m {
            Mark::VLine { series, label, .. } => {
                (Swatch::Dashed(mark_color(series), 1), label.clone())
            }
            Mark::HBand { label, .. } => (Swatch::Fill(GREY.mix(0.25)), label.clone()),
            Mark::XSpan { series, label, .. } => {
                (Swatch::Fill(mark_color(series).mix(0.15)), label.clone())
            }
        });
    }
    let rows = legend.len().div_ceil(2) as u32;
    let height = PLOT_HEIGHT + rows * LEGEND_ROW + 10;
    let root = SVGBackend::new(path, (WIDTH, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let (upper, lower) = root.split_vertically(PLOT_HEIGHT);

    let marks_x = extras.marks.iter().flat_map(|m| match m {
        Mark::VLine { x, .. } => vec![*x],
        Mark::XSpan { x0, x1, .. } => vec![*x0, *x1],
        Mark::HBand { .. } => vec![],
    });
    let (x0, x1) = bounds(
        series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.0))
            .chain(marks_x),
    );
    let (y0, y1) = match extras.y_range {
        Some((a, b)) if a.is_finite() && b.is_finite() && b > a => (a, b),
        _ => bounds(
            series
                .iter()
                .flat_map(|s| s.points.iter().map(|p| p.1))
                .chain(extras.marks.iter().flat_map(|m| match m {
                    Mark::HBand { y0, y1, .. } => vec![*y0, *y1],
                    _ => vec![],
                })),
        ),
    };
    let mut ctx = ChartBuilder::on(&upper)
        .caption(chart.title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| err(e.to_string()))?;
    ctx.configure_mesh()
        .x_desc(chart.x_label)
        .y_desc(chart.y_label)
        .draw()
        .map_err(|e| err(e.to_string()))?;
    // Shaded marks first, under the traces.
    for m in &extras.marks {
        let rect = match m {
            Mark::HBand { y0: a, y1: b, .. } => {
                let (a, b) = (a.clamp(y0, y1), b.clamp(y0, y1));
                Some(Rectangle::new([(x0, a), (x1, b)], GREY.mix(0.25).filled()))
            }
            Mark::XSpan {
                x0: a,
                x1: b,
                series,
                ..
            } => Some(Rectangle::new(
                [(a.clamp(x0, x1), y0), (b.clamp(x0, x1), y1)],
                mark_color(series).mix(0.15).filled(),
            )),
            Mark::VLine { .. } => None,
        };
        if let Some(r) = rect {
            ctx.draw_series(std::iter::once(r))
                .map_err(|e| err(e.to_string()))?;
        }
    }
    for (i, s) in series.iter().enumerate() {
        let color = color_of(i);
        let style = color.stroke_width(s.width);
        let pieces = clip_to_y(&s.points, y0, y1);
        match s.style {
            Style::Line => {
                for piece in pieces {
                    ctx.draw_series(LineSeries::new(piece, style))
                        .map_err(|e| err(e.to_string()))?;
                }
            }
            Style::Dashed => {
                for piece in pieces {
                    ctx.draw_series(DashedLineSeries::new(piece, 9, 6, style))
                        .map_err(|e| err(e.to_string()))?;
                }
            }
            Style::Points => {
                let pts = s
                    .points
                    .iter()
                    .copied()
                    .filter(|p| p.0.is_finite() && p.1 >= y0 && p.1 <= y1);
                ctx.draw_series(pts.map(|p| Circle::new(p, s.width, color.filled())))
                    .map_err(|e| err(e.to_string()))?;
            }
        }
    }
    for m in &extras.marks {
        if let Mark::VLine { x, series, .. } = m {
            let style = mark_color(series).stroke_width(1);
            ctx.draw_series(DashedLineSeries::new(vec![(*x, y0), (*x, y1)], 6, 4, style))
                .map_err(|e| err(e.to_string()))?;
        }
    }
    draw_legend(&lower, &legend).map_err(|e| err(e.to_string()))?;
    root.present().map_err(|e| err(e.to_string()))?;
    Ok(())
}

fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    entries: &[(Swatch, String)],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let column = (WIDTH as i32 - 40) / 2;
    for (i, (swatch, label)) in entries.iter().enumerate() {
        let x = 40 + (i as i32 % 2) * column;
        let y = 8 + (i as i32 / 2) * LEGEND_ROW as i32 + LEGEND_ROW as i32 / 2;
        match swatch {
            Swatch::Line(c, w) => area.draw(&PathElement::new(
                vec![(x, y), (x + 30, y)],
                c.stroke_width(*w),
            ))?,
            Swatch::Dashed(c, w) => {
                for k in 0..3 {
                    let a = x + k * 11;
                    area.draw(&PathElement::new(
                        vec![(a, y), (a + 7, y)],
                        c.stroke_width(*w),
                    ))?;
                }
            }
            Swatch::Dot(c) => area.draw(&Circle::new((x + 15, y), 4, c.filled()))?,
            Swatch::Fill(c) => {
                area.draw(&Rectangle::new([(x, y - 6), (x + 30, y + 6)], c.filled()))?
            }
        }
        area.draw(&Text::new(
            label.clone(),
            (x + 38, y - 7),
            ("sans-serif", 14).into_font().color(&BLACK),
        ))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("antisway-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    /// The y coordinate of the `<text>` element holding exactly `label`.
    fn text_y(svg: &str, label: &str) -> Option<f64> {
        svg.split("<text").skip(1).find_map(|el| {
            let (tag, rest) = el.split_once('>')?;
            let content = rest.split("</text>").next()?.trim();
            if content != label {
                return None;
            }
            tag.split(" y=\"").nth(1)?.split('"').next()?.parse().ok()
        })
    }

    #[test]
    fn writes_an_svg_with_the_labels() {
        let path = tmp("t.svg");
        let s = vec![
            Series::line(
                "sin",
                (0..100)
                    .map(|i| (i as f64, (i as f64 / 10.0).sin()))
                    .collect(),
            ),
            Series::points("pts", vec![(1.0, 0.5), (50.0, -0.5)]),
        ];
        write_svg(
            &path,
            Chart {
                title: "test",
                x_label: "t [s]",
                y_label: "y",
            },
            &s,
        )
        .unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("<svg") && text.contains("t [s]") && text.contains("sin"));
    }

    #[test]
    fn the_legend_lies_below_the_plotting_area_and_marks_have_entries() {
        let path = tmp("legend.svg");
        let s = vec![
            Series::line("first trace", vec![(0.0, 1.0), (10.0, -1.0)]).width(4),
            Series::dashed("second trace", vec![(0.0, 1.0), (10.0, -1.0)]).color((0, 0, 0)),
        ];
        let extras = Extras {
            marks: vec![
                Mark::VLine {
                    x: 5.0,
                    series: Some(0),
                    label: "stop".into(),
                },
                Mark::HBand {
                    y0: -0.05,
                    y1: 0.05,
                    label: "band".into(),
                },
                Mark::XSpan {
                    x0: 6.0,
                    x1: 8.0,
                    series: Some(1),
                    label: "window".into(),
                },
            ],
            y_range: None,
        };
        write_svg_with(
            &path,
            Chart {
                title: "legend",
                x_label: "x",
                y_label: "y",
            },
            &s,
            &extras,
        )
        .unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        for label in ["first trace", "second trace", "stop", "band", "window"] {
            let y = text_y(&svg, label).unwrap_or_else(|| panic!("no {label} in the SVG"));
            // Below the 500 px plotting part, so no legend entry covers a trace.
            assert!(y >= PLOT_HEIGHT as f64, "{label} at y = {y}");
        }
        // The dashed trace is many short 2 px segments in black (the axes and ticks are
        // 1 px), the wide one 4 px.
        let dashes = svg.matches("stroke=\"#000000\" stroke-width=\"2\"").count();
        assert!(dashes >= 10, "{dashes} black 2 px segments");
        assert!(svg.contains("stroke-width=\"4\""));
    }

    #[test]
    fn a_fixed_y_range_clips_the_traces_at_its_edges() {
        let pts = vec![(0.0, 0.0), (1.0, 2.0), (2.0, 0.0), (3.0, -3.0), (4.0, 3.0)];
        let pieces = clip_to_y(&pts, -1.0, 1.0);
        assert_eq!(
            pieces,
            vec![
                vec![(0.0, 0.0), (0.5, 1.0)],
                vec![(1.5, 1.0), (2.0, 0.0), (2.0 + 1.0 / 3.0, -1.0)],
                vec![(3.0 + 2.0 / 6.0, -1.0), (3.0 + 4.0 / 6.0, 1.0)],
            ]
        );
        assert!(clip_to_y(&[(0.0, 5.0), (1.0, 6.0)], -1.0, 1.0).is_empty());
        assert_eq!(
            clip_to_y(
                &[(0.0, 0.0), (1.0, f64::NAN), (2.0, 0.0), (3.0, 0.5)],
                -1.0,
                1.0
            ),
            vec![vec![(2.0, 0.0), (3.0, 0.5)]]
        );
    }
}
