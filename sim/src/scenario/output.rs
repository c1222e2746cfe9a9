//! What a scenario run produces, and writing it to a directory.

use std::path::Path;

use crate::figure::{self, Panel, Shape};
use crate::summary::Summary;
use crate::trace::Trace;

/// A figure to draw from the run's trace.
#[derive(Debug, Clone)]
pub enum FigureSpec {
    /// Stacked time-series panels.
    TimeSeries {
        /// File name (`.png`).
        file: String,
        /// Title.
        title: String,
        /// Panels from top to bottom.
        panels: Vec<Panel>,
    },
    /// Paths in a plane with obstacles.
    Plane {
        /// File name (`.png`).
        file: String,
        /// Title.
        title: String,
        /// Axis labels.
        axes: (String, String),
        /// `(label, x column, y column)` per path.
        paths: Vec<(String, String, String)>,
        /// Obstacles, walls.
        shapes: Vec<Shape>,
    },
}

/// The result of one scenario run.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The recorded time series.
    pub trace: Trace,
    /// Checked properties and key figures.
    pub summary: Summary,
    /// Figures to draw.
    pub figures: Vec<FigureSpec>,
    /// The run's exogenous inputs, if the scenario records them (see
    /// [`crate::tape`]).
    pub tape: Option<crate::tape::Tape>,
    /// Each role core's ticks, inputs and outputs, when `[run]
    /// record_cores` is set and the scenario runs its roles as cores
    /// ([`teleop_roles::tape`]).
    pub cores: Vec<teleop_roles::tape::CoreTape>,
}

impl Outcome {
    /// Write `trace.csv`, `summary.json` and every figure into `dir`
    /// (created if missing). Returns the paths written.
    pub fn write(&self, dir: &Path) -> std::io::Result<Vec<std::path::PathBuf>> {
        std::fs::create_dir_all(dir)?;
        let mut written = Vec::new();
        let csv = dir.join("trace.csv");
        self.trace.write_csv(&csv)?;
        written.push(csv);
        let json = dir.join("summary.json");
        std::fs::write(&json, self.summary.to_json())?;
        written.push(json);
        for f in &self.figures {
            written.push(draw(&self.trace, f, dir)?);
        }
        Ok(written)
    }
}

/// Draw one figure of `trace` into `dir`.
pub fn draw(trace: &Trace, f: &FigureSpec, dir: &Path) -> std::io::Result<std::path::PathBuf> {
    match f {
        FigureSpec::TimeSeries {
            file,
            title,
            panels,
        } => {
            let p = dir.join(file);
            figure::time_series(&p, title, trace, panels)?;
            Ok(p)
        }
        FigureSpec::Plane {
            file,
            title,
            axes,
            paths,
            shapes,
        } => {
            let p = dir.join(file);
            let data: Vec<(&str, Vec<f64>, Vec<f64>)> = paths
                .iter()
                .map(|(l, x, y)| {
                    (
                        l.as_str(),
                        trace.column(x).unwrap_or_default(),
                        trace.column(y).unwrap_or_default(),
                    )
                })
                .collect();
            figure::plane(&p, title, (&axes.0, &axes.1), &data, shapes)?;
            Ok(p)
        }
    }
}
