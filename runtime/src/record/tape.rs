//! The MCAP form of a `teleop sim` run's recorded inputs (its
//! [`Tape`]): channel `sim/inputs`, one JSON message per lockstep step
//! (the operator's force, the wind, the packets delivered each way by
//! number, the motion-capture frames the estimator took, the sonar
//! ranges), and metadata `tape` (the step period, and per channel model
//! the packets it lost and the mean separation of fresh arrivals).
//! `teleop replay` reads it back exactly and plays it in the models'
//! place.

use std::collections::BTreeMap;

use serde_json::{Value, json};
use teleop_sim::tape::{LinkSummary, StepInputs, Tape, TapeFrame};

use super::fields::Fields;

/// The channel of the recorded inputs.
pub const TAPE_TOPIC: &str = "sim/inputs";
/// Its schema's name.
pub const TAPE_SCHEMA: &str = "teleop.SimInputs";
/// The metadata record of the tape's other fields.
pub const TAPE_METADATA: &str = "tape";

/// The JSON Schema of a `sim/inputs` message.
pub fn schema() -> Value {
    let num = json!({"type": "number"});
    let int = json!({"type": "integer", "minimum": 0});
    let vec = |n: usize| json!({"type": "array", "items": num, "minItems": n, "maxItems": n});
    let opt3 = json!({"type": "array", "items": num, "maxItems": 3,
        "description": "[x, y, z], or [] when not sampled this step"});
    json!({
        "title": TAPE_SCHEMA,
        "type": "object",
        "properties": {
            "step": int,
            "human": opt3,
            "wind": opt3,
            "up": {"type": "array", "items": int, "description": "master → slave packets delivered"},
            "down": {"type": "array", "items": int, "description": "slave → master packets delivered"},
            "frame_t": {"type": "array", "items": num},
            "frame_position": {"type": "array", "items": vec(3)},
            "frame_attitude": {"type": "array", "items": vec(9),
                "description": "rotation matrix, column-major"},
            "ranges": opt3,
        },
        "required": ["step", "human", "wind", "up", "down", "frame_t", "frame_position",
            "frame_attitude", "ranges"],
    })
}

/// Step `k`'s inputs as a `sim/inputs` message.
pub fn step_json(k: u64, s: &StepInputs) -> Value {
    let opt = |v: Option<[f64; 3]>| v.map_or_else(Vec::new, |a| a.to_vec());
    json!({
        "step": k,
        "human": opt(s.human),
        "wind": opt(s.wind),
        "up": s.up,
        "down": s.down,
        "frame_t": s.frames.iter().map(|f| f.t_capture).collect::<Vec<_>>(),
        "frame_position": s.frames.iter().map(|f| f.position).collect::<Vec<_>>(),
        "frame_attitude": s.frames.iter().map(|f| f.attitude.to_vec()).collect::<Vec<_>>(),
        "ranges": opt(s.ranges),
    })
}

/// The `tape` metadata of `t`.
pub fn metadata(t: &Tape) -> BTreeMap<String, String> {
    let mut m = BTreeMap::from([("dt".to_owned(), format!("{:?}", t.dt))]);
    for (way, l) in ["up", "down"].iter().zip(&t.links) {
        m.insert(format!("lost_{way}"), l.lost.to_string());
        // `{:?}` writes the shortest text that parses back to the value.
        let sep = l
            .fresh_separation
            .map_or_else(|| "none".to_owned(), |v| format!("{v:?}"));
        m.insert(format!("fresh_separation_{way}"), sep);
    }
    m
}

/// A `sim/inputs` message read back exactly: (step, inputs).
pub fn parse_step(text: &str) -> Option<(u64, StepInputs)> {
    let f = Fields::parse(text)?;
    let opt = |k: &str| -> Option<Option<[f64; 3]>> {
        match f.count(k)? {
            0 => Some(None),
            3 => f.f64s(k, 0).map(Some),
            _ => None,
        }
    };
    let ints = |k: &str| -> Option<Vec<u64>> { (0..f.count(k)?).map(|i| f.u64_at(k, i)).collect() };
    let n = f.count("frame_t")?;
    if f.count("frame_position")? != 3 * n || f.count("frame_attitude")? != 9 * n {
        return None;
    }
    let frames = (0..n)
        .map(|i| {
            Some(TapeFrame {
                t_capture: f.f64_at("frame_t", i)?,
                position: f.f64s("frame_position", 3 * i)?,
                attitude: f.f64s("frame_attitude", 9 * i)?,
            })
        })
        .collect::<Option<Vec<_>>>()?;
    Some((
        f.u64("step")?,
        StepInputs {
            human: opt("human")?,
            wind: opt("wind")?,
            up: ints("up")?,
            down: ints("down")?,
            frames,
            ranges: opt("ranges")?,
        },
    ))
}

/// The tape of `meta` (the `tape` record) and `messages` (the
/// `sim/inputs` messages in order), or what is wrong with them.
pub fn read(meta: &BTreeMap<String, String>, messages: &[Vec<u8>]) -> Result<Tape, String> {
    let get = |k: &str| {
        meta.get(k)
            .ok_or_else(|| format!("no `{TAPE_METADATA}.{k}` metadata"))
    };
    let dt: f64 = get("dt")?
        .parse()
        .map_err(|_| format!("`{TAPE_METADATA}.dt` is not a number"))?;
    let link = |way: &str| -> Result<LinkSummary, String> {
        let bad = |k: &str, what: &str| format!("`{TAPE_METADATA}.{k}_{way}` is not {what}");
        let sep = get(&format!("fresh_separation_{way}"))?;
        Ok(LinkSummary {
            lost: get(&format!("lost_{way}"))?
                .parse()
                .map_err(|_| bad("lost", "a count"))?,
            fresh_separation: match sep.as_str() {
                "none" => None,
                v => Some(v.parse().map_err(|_| bad("fresh_separation", "a number"))?),
            },
        })
    };
    let mut steps = Vec::with_capacity(messages.len());
    for (i, m) in messages.iter().enumerate() {
        let text = std::str::from_utf8(m).unwrap_or("");
        match parse_step(text) {
            Some((k, s)) if k == i as u64 => steps.push(s),
            Some((k, _)) => return Err(format!("{TAPE_TOPIC} #{i} is step {k}, expected {i}")),
            None => {
                let shown: String = text.chars().take(120).collect();
                return Err(format!("{TAPE_TOPIC} #{i} is malformed: `{shown}`"));
            }
        }
    }
    Ok(Tape {
        dt,
        steps,
        links: [link("up")?, link("down")?],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_reads_back_exactly() {
        let s = StepInputs {
            human: Some([0.1, -2.0e-7, 1.0 / 3.0]),
            wind: None,
            up: vec![4, 4],
            down: vec![],
            frames: vec![TapeFrame {
                t_capture: 0.30000000000000004,
                position: [1.0, 2.0, -1.5],
                attitude: [0.6, 0.8, 0.0, -0.8, 0.6, 0.0, 0.0, 0.0, 1.0],
            }],
            ranges: Some([0.5, 4.0, 1.25]),
        };
        let text = serde_json::to_string(&step_json(17, &s)).unwrap();
        assert_eq!(parse_step(&text), Some((17, s)));
        let t = Tape {
            dt: 1e-3,
            steps: vec![StepInputs::default()],
            links: [
                LinkSummary {
                    lost: 3,
                    fresh_separation: Some(0.1 + 0.2),
                },
                LinkSummary {
                    lost: 4,
                    fresh_separation: None,
                },
            ],
        };
        let msgs = vec![serde_json::to_vec(&step_json(0, &t.steps[0])).unwrap()];
        assert_eq!(read(&metadata(&t), &msgs), Ok(t.clone()));
        let wrong = vec![serde_json::to_vec(&step_json(1, &t.steps[0])).unwrap()];
        assert!(
            read(&metadata(&t), &wrong)
                .unwrap_err()
                .contains("is step 1")
        );
    }
}
