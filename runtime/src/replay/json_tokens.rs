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
    }
}
