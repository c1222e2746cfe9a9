//! The JSON form of each recorded topic's samples and the JSON Schema that
//! describes it, both derived from one field list per type so they agree.

use serde_json::{Map, Value, json};
use teleop_sim::trace::Trace;
use teleop_topics::{
    FlightInputs, HapticState, Header, LoopDiag, LoopName, MasterInputs, MasterState,
    UavEstimateSample, UavTruth, VpInputs, VpState, WmrMasterBooks, WmrSlaveBooks, WmrTruth,
    streams,
};

/// A field of a recorded sample: its JSON Schema and its JSON value.
trait Field {
    fn schema() -> Value;
    fn value(&self) -> Value;
}

impl Field for f64 {
    fn schema() -> Value {
        // A plain type (Foxglove's schema parser takes no type unions);
        // serde_json writes a non-finite number as `null`, which Foxglove
        // shows as a missing value.
        json!({"type": "number"})
    }
    fn value(&self) -> Value {
        Value::from(*self)
    }
}

impl Field for u64 {
    fn schema() -> Value {
        json!({"type": "integer", "minimum": 0})
    }
    fn value(&self) -> Value {
        Value::from(*self)
    }
}

impl Field for u32 {
    fn schema() -> Value {
        json!({"type": "integer", "minimum": 0})
    }
    fn value(&self) -> Value {
        Value::from(*self)
    }
}

impl<T: Field, const N: usize> Field for [T; N] {
    fn schema() -> Value {
        json!({"type": "array", "items": T::schema(), "minItems": N, "maxItems": N})
    }
    fn value(&self) -> Value {
        Value::Array(self.iter().map(Field::value).collect())
    }
}

impl Field for LoopName {
    fn schema() -> Value {
        json!({"type": "string"})
    }
    fn value(&self) -> Value {
        Value::from(self.as_str())
    }
}

impl Field for Header {
    fn schema() -> Value {
        json!({
            "type": "object",
            "properties": {
                "seq": u64::schema(),
                "t_ns": u64::schema(),
            },
            "required": ["seq", "t_ns"],
        })
    }
    fn value(&self) -> Value {
        json!({"seq": self.seq, "t_ns": self.t_ns})
    }
}

/// A sample recorded as JSON on its own channel.
pub trait JsonMessage {
    /// The topic (the iceoryx2 stream's name, e.g. `haptic/state`).
    const TOPIC: &'static str;
    /// The schema's name, e.g. `teleop.HapticState`.
    const SCHEMA_NAME: &'static str;
    /// The JSON Schema of [`JsonMessage::to_json`]'s objects.
    fn schema() -> Value;
    /// The sample as a JSON object (every field, names as in the type).
    fn to_json(&self) -> Value;
    /// The sample's own timestamp \[ns\].
    fn t_ns(&self) -> u64;
    /// The sample's sequence number.
    fn seq(&self) -> u64;
}

/// The bytes of a type's fields that its JSON lists or deliberately
/// skips: equal to its size unless a field was added to the type and not
/// here (tested).
#[cfg(test)]
trait Covered {
    fn covered_bytes() -> usize;
}

macro_rules! json_message {
    ($t:ty, $topic:expr, $schema:literal, [$($f:ident),* $(,)?] $(, skip [$($s:ident),*])?) => {
        #[cfg(test)]
        impl Covered for $t {
            fn covered_bytes() -> usize {
                let d = <$t>::default();
                size_of_val(&d.header)
                    $(+ size_of_val(&d.$f))*
                    $($(+ size_of_val(&d.$s))*)?
            }
        }
        impl JsonMessage for $t {
            const TOPIC: &'static str = $topic.name;
            const SCHEMA_NAME: &'static str = $schema;
            fn schema() -> Value {
                let mut props = Map::new();
                props.insert("header".into(), Header::schema());
                $(props.insert(stringify!($f).into(), field_schema(&self_type::<$t>().$f));)*
                let required: Vec<Value> = props.keys().map(|k| Value::from(k.as_str())).collect();
                json!({
                    "title": $schema,
                    "type": "object",
                    "properties": props,
                    "required": required,
                })
            }
            fn to_json(&self) -> Value {
                let mut m = Map::new();
                m.insert("header".into(), self.header.value());
                $(m.insert(stringify!($f).into(), self.$f.value());)*
                Value::Object(m)
            }
            fn t_ns(&self) -> u64 {
                self.header.t_ns
            }
            fn seq(&self) -> u64 {
                self.header.seq
            }
        }
    };
}

/// A default value of `T`, only to name its fields' types in
/// [`json_message`] (the schema of a field is found from its type).
fn self_type<T: Default>() -> T {
    T::default()
}

fn field_schema<F: Field>(_: &F) -> Value {
    F::schema()
}

json_message!(
    HapticState,
    streams::HAPTIC_STATE,
    "teleop.HapticState",
    [
        position,
        velocity,
        human_force,
        port_energy,
        min_port_energy,
        device_energy,
        buttons,
        applied_force_seq,
        zero_force_since_ns,
        zero_force_position,
        actuator_work_reported,
        actuator_work,
    ]
);

json_message!(
    MasterState,
    streams::MASTER_STATE,
    "teleop.MasterState",
    [
        q,
        tau,
        ybar,
        energy,
        spring_energy,
        pending_dissipation,
        deficit,
        accepted,
        modulated,
        rejected,
        bad_readings,
        reading_t_ns,
        link_state,
    ],
    skip[reserved]
);

json_message!(
    MasterInputs,
    streams::MASTER_INPUTS,
    "teleop.MasterInputs",
    [
        t,
        dt,
        t0,
        force_limit,
        reading_t,
        position,
        velocity,
        packet_session,
        packet_seq,
        packet_sample,
        reading_ok,
        buttons,
        n_packets,
        released,
        released_position,
        actuator_work_reported,
        actuator_work,
    ],
    skip[reserved]
);

json_message!(
    UavTruth,
    streams::UAV_TRUTH,
    "teleop.UavTruth",
    [
        position,
        velocity,
        quaternion,
        accel_norm,
        disturbance,
        rejected_commands,
    ]
);

json_message!(
    VpState,
    streams::VP_STATE,
    "teleop.VpState",
    [
        x,
        v,
        a,
        j,
        p,
        p_dot,
        gradient,
        feedback,
        link_state,
        landed,
        placed,
        up_received,
        up_accepted,
        up_rejected,
        bad_inputs,
        origin_t_ns,
    ],
    skip[reserved]
);

json_message!(
    VpInputs,
    streams::VP_INPUTS,
    "teleop.VpInputs",
    [
        t,
        t0,
        estimate_t_ns,
        estimate_position,
        estimate_velocity,
        packet_session,
        packet_seq,
        packet_origin_t_ns,
        packet_sample,
        packet_flags,
        estimate_read,
        estimate_valid,
        n_packets,
        start_held,
    ]
);

json_message!(
    UavEstimateSample,
    streams::UAV_ESTIMATE,
    "teleop.UavEstimate",
    [
        position,
        velocity,
        valid,
        saturated,
        thrust,
        rates,
        bad_inputs,
        origin_t_ns,
    ]
);

json_message!(
    FlightInputs,
    streams::FLIGHT_INPUTS,
    "teleop.FlightInputs",
    [
        t,
        dt,
        t0,
        frame_t,
        frame_position,
        frame_attitude,
        desired_t_ns,
        desired_origin_t_ns,
        desired,
        n_frames,
        mocap_end,
        desired_read,
        desired_landed,
        desired_placed,
    ],
    skip[reserved]
);

json_message!(
    LoopDiag,
    streams::DIAG_LOOPS,
    "teleop.LoopDiag",
    [
        name,
        period_ns,
        cycles,
        missed,
        lateness_ns,
        compute_ns,
        steal_fraction,
    ]
);

json_message!(
    WmrTruth,
    streams::WMR_TRUTH,
    "teleop.WmrTruth",
    [
        q,
        q_dot,
        human,
        work,
        kinetic,
        max_abs_q,
        pose,
        accel,
        distance,
        min_distance,
        route_finished_ns,
        engaged,
        refused_steps,
    ]
);

json_message!(
    WmrMasterBooks,
    streams::WMR_MASTER,
    "teleop.WmrMasterBooks",
    [
        reading_t_ns,
        force,
        ybar,
        energy,
        spring,
        energy_in,
        energy_out,
        pending,
        deficit,
        modulated,
        saturations,
        bad_readings,
        link_state,
        reading_ok,
    ]
);

json_message!(
    WmrSlaveBooks,
    streams::WMR_SLAVE,
    "teleop.WmrSlaveBooks",
    [
        reading_t_ns,
        delta,
        command,
        set_position,
        storage,
        energy,
        pending,
        deficit,
        env_work,
        modulated,
        bad_readings,
        link_state,
        stopped,
    ]
);

/// The topic of a recording's trace rows.
pub const TRACE_TOPIC: &str = "trace";

/// The trace's columns in order as JSON (`[[name, unit], …]`), kept in
/// the `trace` metadata: a row object's keys come out sorted.
pub fn trace_columns(trace: &Trace) -> String {
    let cols: Vec<[&str; 2]> = trace
        .columns()
        .iter()
        .map(|c| [c.name.as_str(), c.unit.as_str()])
        .collect();
    serde_json::to_string(&cols).unwrap_or_default()
}

/// One row (`values` in the order of `names`) as a JSON object written
/// into `buf` (cleared first).
pub fn write_row(names: &[String], values: &[f64], buf: &mut Vec<u8>) {
    let m: Map<String, Value> = names
        .iter()
        .zip(values)
        .map(|(n, v)| (n.clone(), Value::from(*v)))
        .collect();
    buf.clear();
    // Writing a Value into a Vec cannot fail.
    let _ = serde_json::to_writer(buf, &m);
}

/// The JSON Schema of a trace's rows: one number per column, its unit in
/// the description.
pub fn trace_schema(trace: &Trace) -> Value {
    let mut props = Map::new();
    for c in trace.columns() {
        props.insert(
            c.name.clone(),
            json!({"type": "number", "description": format!("[{}]", c.unit)}),
        );
    }
    json!({"title": "teleop.TraceRow", "type": "object", "properties": props})
}

/// The trace's rows as JSON objects (`{column: value}`), in order.
pub fn trace_rows(trace: &Trace) -> Vec<Map<String, Value>> {
    let cols: Vec<Vec<f64>> = trace
        .columns()
        .iter()
        .map(|c| trace.column(&c.name).unwrap_or_default())
        .collect();
    (0..trace.len())
        .map(|i| {
            trace
                .columns()
                .iter()
                .zip(&cols)
                .map(|(c, v)| {
                    (
                        c.name.clone(),
                        Value::from(v.get(i).copied().unwrap_or(f64::NAN)),
                    )
                })
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check<T: JsonMessage + Default + Covered>() {
        assert_eq!(
            T::covered_bytes(),
            size_of::<T>(),
            "{}: a field is neither in its JSON nor skipped",
            T::SCHEMA_NAME
        );
        let s = T::schema();
        let v = T::default().to_json();
        let props = s["properties"].as_object().unwrap();
        let obj = v.as_object().unwrap();
        let mut a: Vec<&String> = props.keys().collect();
        let mut b: Vec<&String> = obj.keys().collect();
        a.sort();
        b.sort();
        assert_eq!(a, b, "{}", T::SCHEMA_NAME);
        assert!(obj.contains_key("header"));
    }

    #[test]
    fn schemas_name_every_field_of_the_json() {
        check::<HapticState>();
        check::<MasterState>();
        check::<MasterInputs>();
        check::<UavTruth>();
        check::<VpState>();
        check::<VpInputs>();
        check::<UavEstimateSample>();
        check::<FlightInputs>();
        check::<LoopDiag>();
        check::<WmrTruth>();
        check::<WmrMasterBooks>();
        check::<WmrSlaveBooks>();
        assert_eq!(
            HapticState::schema()["properties"]["position"]["maxItems"],
            3
        );
    }

    #[test]
    fn trace_rows_keep_columns_and_order() {
        let mut t = Trace::new(&[("t", "s"), ("q1", "m")]);
        t.push(&[0.0, 0.5]);
        t.push(&[0.1, -1.0]);
        let rows = trace_rows(&t);
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[1]["t"], 0.1);
        assert_eq!(rows[1]["q1"], -1.0);
        assert_eq!(trace_schema(&t)["properties"]["q1"]["description"], "[m]");
    }
}
