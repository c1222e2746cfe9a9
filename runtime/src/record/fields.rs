//! The fields of a recorded JSON message, read back exactly: serde_json
//! with its `float_roundtrip` feature parses every `f64` as the very
//! value written.

use std::collections::BTreeMap;

use serde_json::{Map, Value};

/// The session every packet of a recording made before sessions is
/// replayed in (its peer never restarted in a way the loops could see).
pub const UNRECORDED_SESSION: u64 = 1;

/// A recorded message's numbers by top-level key: each key's numbers
/// (and `null`s) in order, nested arrays flattened, a nested object's
/// values in key order (`header`: `seq`, `t_ns`). Each accessor is `None`
/// if the field is missing or malformed.
pub struct Fields(BTreeMap<String, Vec<Value>>);

fn flatten(v: Value, out: &mut Vec<Value>) {
    match v {
        Value::Array(a) => a.into_iter().for_each(|x| flatten(x, out)),
        Value::Object(o) => o.into_iter().for_each(|(_, x)| flatten(x, out)),
        x => out.push(x),
    }
}

impl Fields {
    /// The fields of the JSON object `text`; `None` if it is not one.
    pub fn parse(text: &str) -> Option<Self> {
        let m: Map<String, Value> = serde_json::from_str(text).ok()?;
        Some(Self(
            m.into_iter()
                .map(|(k, v)| {
                    let mut out = Vec::new();
                    flatten(v, &mut out);
                    (k, out)
                })
                .collect(),
        ))
    }

    fn at(&self, key: &str, i: usize) -> Option<&Value> {
        self.0.get(key)?.get(i)
    }

    /// How many numbers `key` holds (nested arrays flattened).
    pub fn count(&self, key: &str) -> Option<usize> {
        self.0.get(key).map(Vec::len)
    }

    /// The `i`-th number of `key` as an `f64` (`null` is NaN).
    pub fn f64_at(&self, key: &str, i: usize) -> Option<f64> {
        match self.at(key, i)? {
            Value::Null => Some(f64::NAN),
            v => v.as_f64(),
        }
    }

    /// The number `key` as an `f64`.
    pub fn f64(&self, key: &str) -> Option<f64> {
        self.f64_at(key, 0)
    }

    /// The `i`-th number of `key` as a `u64`.
    pub fn u64_at(&self, key: &str, i: usize) -> Option<u64> {
        self.at(key, i)?.as_u64()
    }

    /// The number `key` as a `u64`.
    pub fn u64(&self, key: &str) -> Option<u64> {
        self.u64_at(key, 0)
    }

    /// The number `key` as a `u32`.
    pub fn u32(&self, key: &str) -> Option<u32> {
        self.u64(key)?.try_into().ok()
    }

    /// `N` numbers of `key` from the `at`-th, as `f64`s.
    pub fn f64s<const N: usize>(&self, key: &str, at: usize) -> Option<[f64; N]> {
        let mut out = [0.0; N];
        for (i, v) in out.iter_mut().enumerate() {
            *v = self.f64_at(key, at + i)?;
        }
        Some(out)
    }

    /// The session of recorded packet `i` (`packet_session`), or the one
    /// session [`UNRECORDED_SESSION`] of a recording made before sessions
    /// (wire format v1), which has no such field.
    pub fn packet_session(&self, i: usize) -> Option<u64> {
        match self.count("packet_session") {
            None => Some(UNRECORDED_SESSION),
            Some(_) => self.u64_at("packet_session", i),
        }
    }

    /// The header's sequence number.
    pub fn seq(&self) -> Option<u64> {
        self.u64_at("header", 0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_by_key_flatten_nested_values_exactly() {
        // 1.0715660391465826e-75 parses one ulp off without serde_json's
        // float_roundtrip.
        let f = Fields::parse(
            r#"{"a":[[1,2.5],[null,1.0715660391465826e-75]],"header":{"seq":4,"t_ns":5},"z":0.1}"#,
        )
        .unwrap();
        assert_eq!(f.count("a"), Some(4));
        assert_eq!(f.f64_at("a", 1), Some(2.5));
        assert!(f.f64_at("a", 2).unwrap().is_nan());
        assert_eq!(
            f.f64_at("a", 3).map(f64::to_bits),
            Some(1.0715660391465826e-75_f64.to_bits())
        );
        assert_eq!(f.seq(), Some(4));
        assert_eq!(f.u64_at("header", 1), Some(5));
        assert_eq!(f.f64("z"), Some(0.1));
        assert!(Fields::parse("[1]").is_none());
        let f = Fields::parse(r#"{"header":{"seq":7,"t_ns":1},"p":[0.5,2,3]}"#).unwrap();
        assert_eq!(f.f64s::<2>("p", 1), Some([2.0, 3.0]));
        assert_eq!(f.f64s::<3>("p", 1), None);
        assert_eq!(f.u32("missing"), None);
    }

    #[test]
    fn a_recording_from_before_sessions_replays_in_one_session() {
        let old = Fields::parse(r#"{"packet_seq":[4,5]}"#).unwrap();
        assert_eq!(old.packet_session(1), Some(UNRECORDED_SESSION));
        let new = Fields::parse(r#"{"packet_session":[9,11],"packet_seq":[4,5]}"#).unwrap();
        assert_eq!(new.packet_session(1), Some(11));
        assert_eq!(new.packet_session(2), None, "malformed: too few");
    }
}
