//! The number tokens of a flat-ish JSON object, by top-level key, as
//! text: serde_json (without its `float_roundtrip` feature) may parse an
//! `f64` one ulp off, `str::parse` gives back the very value written.

use std::collections::BTreeMap;

/// For each top-level key of the JSON object `text`, the number tokens
/// (and `null`s) of its value in order, nested arrays and objects
/// flattened (keys inside nested objects are skipped). `None` if `text`
/// is not an object or a string holds an escape.
pub fn tokens(text: &str) -> Option<BTreeMap<&str, Vec<&str>>> {
    let b = text.trim().as_bytes();
    if b.first() != Some(&b'{') || b.last() != Some(&b'}') {
        return None;
    }
    let text = text.trim();
    let mut out: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
    let mut key: Option<&str> = None;
    let mut depth = 0usize;
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        match c {
            b'{' | b'[' => {
                depth += 1;
                i += 1;
            }
            b'}' | b']' => {
                depth = depth.checked_sub(1)?;
                i += 1;
            }
            b'"' => {
                let end = i + 1 + text[i + 1..].find('"')?;
                let s = &text[i + 1..end];
                if s.contains('\\') {
                    return None;
                }
                if depth == 1 {
                    key = Some(s);
                    out.entry(s).or_default();
                }
                i = end + 1;
            }
            b'-' | b'0'..=b'9' | b'n' => {
                let start = i;
                while i < b.len() && !matches!(b[i], b',' | b']' | b'}' | b' ') {
                    i += 1;
                }
                out.get_mut(key?)?.push(&text[start..i]);
            }
            _ => i += 1,
        }
    }
    Some(out)
}

/// Token `tok` as an `f64` (`null` is NaN).
pub fn f64_of(tok: &str) -> Option<f64> {
    if tok == "null" {
        Some(f64::NAN)
    } else {
        tok.parse().ok()
    }
}

/// The session every packet of a recording made before sessions is
/// replayed in (its peer never restarted in a way the loops could see).
pub const UNRECORDED_SESSION: u64 = 1;

/// The fields of a recorded message read back exactly: [`tokens`] by
/// key, each accessor `None` if the field is missing or malformed.
pub struct Fields<'a>(BTreeMap<&'a str, Vec<&'a str>>);

impl<'a> Fields<'a> {
    /// The fields of the JSON object `text` (see [`tokens`]).
    pub fn parse(text: &'a str) -> Option<Self> {
        tokens(text).map(Self)
    }

    fn tok(&self, key: &str, i: usize) -> Option<&'a str> {
        self.0.get(key)?.get(i).copied()
    }

    /// How many numbers `key` holds (nested arrays flattened).
    pub fn count(&self, key: &str) -> Option<usize> {
        self.0.get(key).map(Vec::len)
    }

    /// The `i`-th number of `key` as an `f64`.
    pub fn f64_at(&self, key: &str, i: usize) -> Option<f64> {
        f64_of(self.tok(key, i)?)
    }

    /// The number `key` as an `f64`.
    pub fn f64(&self, key: &str) -> Option<f64> {
        self.f64_at(key, 0)
    }

    /// The `i`-th number of `key` as a `u64`.
    pub fn u64_at(&self, key: &str, i: usize) -> Option<u64> {
        self.tok(key, i)?.parse().ok()
    }

    /// The number `key` as a `u64`.
    pub fn u64(&self, key: &str) -> Option<u64> {
        self.u64_at(key, 0)
    }

    /// The number `key` as a `u32`.
    pub fn u32(&self, key: &str) -> Option<u32> {
        self.tok(key, 0)?.parse().ok()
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
    fn tokens_by_key_flatten_nested_values() {
        let t = tokens(r#"{"a":[[1,2.5],[null,-3e-7]],"h":{"seq":4,"t_ns":5},"z":0.1}"#).unwrap();
        assert_eq!(t["a"], ["1", "2.5", "null", "-3e-7"]);
        assert_eq!(t["h"], ["4", "5"]);
        assert_eq!(t["z"], ["0.1"]);
        assert!(tokens("[1]").is_none());
        assert!(f64_of("null").unwrap().is_nan());
        assert_eq!(f64_of("0.1"), Some(0.1));
        let f = Fields::parse(r#"{"header":{"seq":7,"t_ns":1},"p":[0.5,2,3]}"#).unwrap();
        assert_eq!(f.seq(), Some(7));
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
