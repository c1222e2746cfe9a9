//! A scenario's figures ([`FigureSpec`]s) as JSON, kept in a recording's
//! `figures` metadata so `teleop plot` draws exactly the figures the run
//! drew, from the recorded trace.

use serde_json::{Value, json};
use teleop_sim::figure::{Panel, Series, Shape};
use teleop_sim::scenario::FigureSpec;

/// A figure list that is not the JSON [`to_json`] writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BadFigures {
    /// Index of the figure at fault.
    pub index: usize,
    /// The field that is missing or of the wrong type.
    pub field: &'static str,
}

impl core::fmt::Display for BadFigures {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "figure {}: field `{}` missing or malformed",
            self.index, self.field
        )
    }
}

impl std::error::Error for BadFigures {}

/// Numbers as Rust's shortest round-trip text: read back with
/// `str::parse` they are the same `f64`s (serde_json's own float parser
/// may be one ulp off without its `float_roundtrip` feature), so a
/// redrawn figure puts every shape on the same pixels.
fn exact(v: &[f64]) -> Vec<String> {
    v.iter().map(f64::to_string).collect()
}

fn shape_json(s: &Shape) -> Value {
    match *s {
        Shape::Circle { x, y, r } => json!({"circle": exact(&[x, y, r])}),
        Shape::Segment { a, b } => json!({"segment": exact(&[a.0, a.1, b.0, b.1])}),
    }
}

/// The figures as a JSON array.
pub fn to_json(figures: &[FigureSpec]) -> Value {
    Value::Array(
        figures
            .iter()
            .map(|f| match f {
                FigureSpec::TimeSeries {
                    file,
                    title,
                    panels,
                } => json!({
                    "kind": "time_series",
                    "file": file,
                    "title": title,
                    "panels": panels.iter().map(|p| json!({
                        "ylabel": p.ylabel,
                        "series": p.series.iter().map(|s| [&s.column, &s.label]).collect::<Vec<_>>(),
                    })).collect::<Vec<_>>(),
                }),
                FigureSpec::Plane {
                    file,
                    title,
                    axes,
                    paths,
                    shapes,
                } => json!({
                    "kind": "plane",
                    "file": file,
                    "title": title,
                    "axes": [axes.0, axes.1],
                    "paths": paths.iter().map(|(l, x, y)| [l, x, y]).collect::<Vec<_>>(),
                    "shapes": shapes.iter().map(shape_json).collect::<Vec<_>>(),
                }),
            })
            .collect(),
    )
}

fn strings<const N: usize>(v: &Value) -> Option<[String; N]> {
    let a = v.as_array().filter(|a| a.len() == N)?;
    let mut out: [String; N] = core::array::from_fn(|_| String::new());
    for (o, s) in out.iter_mut().zip(a) {
        *o = s.as_str()?.to_owned();
    }
    Some(out)
}

fn numbers<const N: usize>(v: &Value) -> Option<[f64; N]> {
    let a = v.as_array().filter(|a| a.len() == N)?;
    let mut out = [0.0; N];
    for (o, x) in out.iter_mut().zip(a) {
        *o = x.as_str()?.parse().ok()?;
    }
    Some(out)
}

fn shape(v: &Value) -> Option<Shape> {
    if let Some([x, y, r]) = v.get("circle").and_then(numbers::<3>) {
        return Some(Shape::Circle { x, y, r });
    }
    let [ax, ay, bx, by] = v.get("segment").and_then(numbers::<4>)?;
    Some(Shape::Segment {
        a: (ax, ay),
        b: (bx, by),
    })
}

fn panel(v: &Value) -> Option<Panel> {
    Some(Panel {
        ylabel: v.get("ylabel")?.as_str()?.to_owned(),
        series: v
            .get("series")?
            .as_array()?
            .iter()
            .map(|s| strings::<2>(s).map(|[column, label]| Series { column, label }))
            .collect::<Option<_>>()?,
    })
}

fn figure(index: usize, v: &Value) -> Result<FigureSpec, BadFigures> {
    let bad = |field| BadFigures { index, field };
    let text = |k: &'static str| {
        v.get(k)
            .and_then(Value::as_str)
            .map(str::to_owned)
            .ok_or(bad(k))
    };
    let list = |k: &'static str| v.get(k).and_then(Value::as_array).ok_or(bad(k));
    let (file, title) = (text("file")?, text("title")?);
    match v.get("kind").and_then(Value::as_str) {
        Some("time_series") => Ok(FigureSpec::TimeSeries {
            file,
            title,
            panels: list("panels")?
                .iter()
                .map(panel)
                .collect::<Option<_>>()
                .ok_or(bad("panels"))?,
        }),
        Some("plane") => {
            let [a, b] = v.get("axes").and_then(strings::<2>).ok_or(bad("axes"))?;
            Ok(FigureSpec::Plane {
                file,
                title,
                axes: (a, b),
                paths: list("paths")?
                    .iter()
                    .map(|p| strings::<3>(p).map(|[l, x, y]| (l, x, y)))
                    .collect::<Option<_>>()
                    .ok_or(bad("paths"))?,
                shapes: list("shapes")?
                    .iter()
                    .map(shape)
                    .collect::<Option<_>>()
                    .ok_or(bad("shapes"))?,
            })
        }
        _ => Err(bad("kind")),
    }
}

/// The figures of a JSON array written by [`to_json`].
pub fn from_json(v: &Value) -> Result<Vec<FigureSpec>, BadFigures> {
    let a = v.as_array().ok_or(BadFigures {
        index: 0,
        field: "(the list)",
    })?;
    a.iter().enumerate().map(|(i, f)| figure(i, f)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figures_round_trip_through_json() {
        let figs = vec![
            FigureSpec::TimeSeries {
                file: "a.png".into(),
                title: "A".into(),
                panels: vec![Panel::new("q [m]", &[("q1", "q₁"), ("q2", "q₂")])],
            },
            FigureSpec::Plane {
                file: "b.png".into(),
                title: "B".into(),
                axes: ("x".into(), "y".into()),
                paths: vec![("WMR".into(), "x".into(), "y".into())],
                shapes: vec![
                    Shape::Circle {
                        x: 0.1,
                        y: -2.0,
                        r: 0.3,
                    },
                    Shape::Segment {
                        a: (1.0, 2.0),
                        b: (3.0, 4.5),
                    },
                ],
            },
        ];
        let text = to_json(&figs).to_string();
        let back = from_json(&serde_json::from_str(&text).unwrap()).unwrap();
        assert_eq!(format!("{figs:?}"), format!("{back:?}"));
    }

    #[test]
    fn a_malformed_figure_names_its_field() {
        let v = json!([{"kind": "plane", "file": "p.png", "title": "t", "axes": ["x"]}]);
        let e = from_json(&v).unwrap_err();
        assert_eq!(e.field, "axes");
        assert!(e.to_string().contains("figure 0"));
    }
}
