//! PNG figures laid out like the thesis's: stacked time-series panels, and
//! paths in the plane with the obstacles drawn.

use std::path::Path;
use std::sync::Once;

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};

use crate::trace::Trace;

static FONT: Once = Once::new();

/// Register the bundled DejaVu Sans once (plotters' `ab_glyph` backend needs
/// a font and the machine may have none; the TTF and its licence are in
/// `sim/assets/`).
fn ensure_font() {
    FONT.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../assets/DejaVuSans.ttf");
        // The bundled file is a valid TTF; a failure here would only mean
        // figures without text.
        let _ = register_font("sans-serif", FontStyle::Normal, bytes);
    });
}

/// One signal in a panel: trace column and legend label.
#[derive(Debug, Clone)]
pub struct Series {
    /// Trace column name.
    pub column: String,
    /// Legend label.
    pub label: String,
}

/// One panel of a time-series figure.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Y-axis label.
    pub ylabel: String,
    /// Signals drawn against the trace's `t` column.
    pub series: Vec<Series>,
}

impl Panel {
    /// A panel with `ylabel` showing `(column, label)` pairs.
    pub fn new(ylabel: &str, series: &[(&str, &str)]) -> Self {
        Self {
            ylabel: ylabel.into(),
            series: series
                .iter()
                .map(|(c, l)| Series {
                    column: (*c).into(),
                    label: (*l).into(),
                })
                .collect(),
        }
    }
}

/// A shape drawn in a plane figure.
#[derive(Debug, Clone, Copy)]
pub enum Shape {
    /// Circle of radius `r` at `(x, y)`.
    Circle {
        /// Centre x.
        x: f64,
        /// Centre y.
        y: f64,
        /// Radius.
        r: f64,
    },
    /// Segment from `a` to `b`.
    Segment {
        /// Start point.
        a: (f64, f64),
        /// End point.
        b: (f64, f64),
    },
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(90, 90, 90),
];

fn range_of(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    if hi - lo <= 1e-12 * hi.abs().max(1.0) {
        // A flat signal: centre it in a unit band so the axis labels stay
        // readable instead of repeating one rounded value.
        return (lo - 1.0, hi + 1.0);
    }
    let pad = (hi - lo) * 0.05;
    (lo - pad, hi + pad)
}

/// The runs of consecutive points of `pts` with both coordinates finite
/// (at least one run, maybe empty, so every series gets its legend): a
/// line breaks where a value is missing (NaN, a stream the real-time
/// recorder found silent) instead of joining the two sides of the gap.
fn finite_runs(pts: impl Iterator<Item = (f64, f64)>) -> Vec<Vec<(f64, f64)>> {
    let mut runs = vec![Vec::new()];
    for (a, b) in pts {
        if a.is_finite() && b.is_finite() {
            if let Some(run) = runs.last_mut() {
                run.push((a, b));
            }
        } else if runs.last().is_some_and(|r| !r.is_empty()) {
            runs.push(Vec::new());
        }
    }
    if runs.len() > 1 && runs.last().is_some_and(Vec::is_empty) {
        runs.pop();
    }
    runs
}

/// `pts` as a line in `color` labelled `label` in the legend, broken
/// where a value is missing (see [`finite_runs`]).
fn draw_line(
    chart: &mut ChartContext<'_, BitMapBackend<'_>, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    pts: impl Iterator<Item = (f64, f64)>,
    color: RGBColor,
    label: &str,
) -> std::io::Result<()> {
    for (k, run) in finite_runs(pts).into_iter().enumerate() {
        let drawn = chart
            .draw_series(LineSeries::new(run, color.stroke_width(2)))
            .map_err(err)?;
        if k == 0 {
            drawn.label(label).legend(move |(x, y)| {
                PathElement::new([(x, y), (x + 18, y)], color.stroke_width(2))
            });
        }
    }
    Ok(())
}

fn err<E: std::fmt::Display>(e: E) -> std::io::Error {
    std::io::Error::other(e.to_string())
}

/// Draw stacked panels of `trace` against its `t` column into `path`.
pub fn time_series(
    path: &Path,
    title: &str,
    trace: &Trace,
    panels: &[Panel],
) -> std::io::Result<()> {
    ensure_font();
    let t = trace
        .column("t")
        .ok_or_else(|| err("trace has no t column"))?;
    let height = 220 * panels.len() as u32 + 40;
    let root = BitMapBackend::new(path, (900, height)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, ("sans-serif", 20)).map_err(err)?;
    let areas = root.split_evenly((panels.len(), 1));
    let (t0, t1) = (
        t.first().copied().unwrap_or(0.0),
        t.last().copied().unwrap_or(1.0).max(1e-9),
    );
    for (panel, area) in panels.iter().zip(areas.iter()) {
        let cols: Vec<Vec<f64>> = panel
            .series
            .iter()
            .map(|s| trace.column(&s.column).unwrap_or_default())
            .collect();
        let (lo, hi) = range_of(cols.iter().flatten().copied());
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(70)
            .build_cartesian_2d(t0..t1, lo..hi)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("t [s]")
            .y_desc(panel.ylabel.as_str())
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(err)?;
        for (i, (s, c)) in panel.series.iter().zip(cols.iter()).enumerate() {
            let color = COLORS[i % COLORS.len()];
            let pts = t.iter().copied().zip(c.iter().copied());
            draw_line(&mut chart, pts, color, &s.label)?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(err)?;
    }
    root.present().map_err(err)
}

/// Draw paths `(label, xs, ys)` in the plane with `shapes` (obstacles, walls)
/// into `path`, with equal axis scales.
pub fn plane(
    path: &Path,
    title: &str,
    axes: (&str, &str),
    paths: &[(&str, Vec<f64>, Vec<f64>)],
    shapes: &[Shape],
) -> std::io::Result<()> {
    ensure_font();
    let mut xs: Vec<f64> = paths.iter().flat_map(|p| p.1.iter().copied()).collect();
    let mut ys: Vec<f64> = paths.iter().flat_map(|p| p.2.iter().copied()).collect();
    for s in shapes {
        match *s {
            Shape::Circle { x, y, r } => {
                xs.extend([x - r, x + r]);
                ys.extend([y - r, y + r]);
            }
            Shape::Segment { a, b } => {
                xs.extend([a.0, b.0]);
                ys.extend([a.1, b.1]);
            }
        }
    }
    let (mut x0, mut x1) = range_of(xs.into_iter());
    let (mut y0, mut y1) = range_of(ys.into_iter());
    // Equal scales: widen the narrower axis.
    let (w, h) = (x1 - x0, y1 - y0);
    if w > h {
        let c = 0.5 * (y0 + y1);
        y0 = c - w / 2.0;
        y1 = c + w / 2.0;
    } else {
        let c = 0.5 * (x0 + x1);
        x0 = c - h / 2.0;
        x1 = c + h / 2.0;
    }
    let root = BitMapBackend::new(path, (760, 760)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(55)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(axes.0)
        .y_desc(axes.1)
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(err)?;
    for s in shapes {
        match *s {
            Shape::Circle { x, y, r } => {
                let pts: Vec<(f64, f64)> = (0..=72)
                    .map(|i| {
                        let a = i as f64 * std::f64::consts::TAU / 72.0;
                        (x + r * a.cos(), y + r * a.sin())
                    })
                    .collect();
                chart
                    .draw_series(std::iter::once(Polygon::new(
                        pts,
                        RGBColor(120, 120, 120).mix(0.5).filled(),
                    )))
                    .map_err(err)?;
            }
            Shape::Segment { a, b } => {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        [a, b],
                        BLACK.stroke_width(3),
                    )))
                    .map_err(err)?;
            }
        }
    }
    for (i, (label, px, py)) in paths.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        let pts = px.iter().copied().zip(py.iter().copied());
        draw_line(&mut chart, pts, color, label)?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(err)?;
    root.present().map_err(err)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_break_at_missing_values() {
        let nan = f64::NAN;
        let pts = [(0.0, 1.0), (1.0, nan), (2.0, 2.0), (3.0, 3.0), (4.0, nan)];
        assert_eq!(
            finite_runs(pts.into_iter()),
            vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 3.0)]]
        );
        assert_eq!(finite_runs([(0.0, nan)].into_iter()), vec![Vec::new()]);
    }

    #[test]
    fn draws_pngs() {
        let dir = std::env::temp_dir().join(format!("teleop-figure-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut t = Trace::new(&[("t", "s"), ("a", "m"), ("b", "m")]);
        for i in 0..100 {
            let x = i as f64 * 0.01;
            t.push(&[x, x.sin(), x.cos()]);
        }
        let p = dir.join("ts.png");
        time_series(
            &p,
            "test",
            &t,
            &[Panel::new("a [m]", &[("a", "a"), ("b", "b")])],
        )
        .unwrap();
        assert!(std::fs::metadata(&p).unwrap().len() > 1000);
        let q = dir.join("plane.png");
        plane(
            &q,
            "plane",
            ("x [m]", "y [m]"),
            &[("path", vec![0.0, 1.0], vec![0.0, 1.0])],
            &[Shape::Circle {
                x: 0.5,
                y: 0.5,
                r: 0.1,
            }],
        )
        .unwrap();
        assert!(std::fs::metadata(&q).unwrap().len() > 1000);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
