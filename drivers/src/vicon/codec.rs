//! The Tracker UDP object stream alone: [`parse`] turns one datagram into
//! the frame number and the tracked bodies (unknown items skipped by size,
//! untracked objects dropped, every pose checked), [`encode_object`] writes
//! one object item. Pure: no I/O, no allocation when parsing.

use core::fmt;

use nalgebra::{Rotation3, Vector3};

use crate::traits::{BodyName, BodyPose};

/// Item id of an object.
pub const ITEM_OBJECT: u8 = 0;
/// Data size of an object item, bytes.
pub const OBJECT_SIZE: usize = 72;
/// Largest number of bodies a frame may carry.
pub const MAX_BODIES: usize = 32;
/// Largest |translation| accepted, mm (a lab is smaller than 1 km).
pub const MAX_TRANSLATION_MM: f64 = 1.0e6;

/// Why a datagram is not a valid frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParseError {
    /// Shorter than its header or its items say.
    Truncated,
    /// An object item whose size is not 72.
    BadObjectSize(u16),
    /// An object name that is empty or not UTF-8.
    BadName,
    /// A NaN or infinite translation or rotation.
    NonFinite,
    /// A translation beyond [`MAX_TRANSLATION_MM`] or an angle beyond ±2π.
    OutOfRange,
    /// More than [`MAX_BODIES`] objects.
    TooManyBodies,
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Truncated => f.write_str("datagram truncated"),
            Self::BadObjectSize(n) => write!(f, "object item of {n} bytes (72 expected)"),
            Self::BadName => f.write_str("object name empty or not UTF-8"),
            Self::NonFinite => f.write_str("non-finite pose"),
            Self::OutOfRange => f.write_str("pose out of range"),
            Self::TooManyBodies => write!(f, "more than {MAX_BODIES} objects"),
        }
    }
}

fn f64_at(d: &[u8], at: usize) -> Result<f64, ParseError> {
    let b = d.get(at..at + 8).ok_or(ParseError::Truncated)?;
    let mut a = [0u8; 8];
    a.copy_from_slice(b);
    Ok(f64::from_le_bytes(a))
}

/// Parse one datagram into `out`: the frame number and the number of
/// tracked bodies written. Never panics.
pub fn parse(d: &[u8], out: &mut [BodyPose; MAX_BODIES]) -> Result<(u32, usize), ParseError> {
    let head = d.get(0..5).ok_or(ParseError::Truncated)?;
    let frame = u32::from_le_bytes([head[0], head[1], head[2], head[3]]);
    let items = head[4];
    let mut at = 5usize;
    let mut n = 0usize;
    for _ in 0..items {
        let h = d.get(at..at + 3).ok_or(ParseError::Truncated)?;
        let (id, size) = (h[0], u16::from_le_bytes([h[1], h[2]]));
        at += 3;
        let data = d
            .get(at..at + usize::from(size))
            .ok_or(ParseError::Truncated)?;
        at += usize::from(size);
        if id != ITEM_OBJECT {
            continue;
        }
        if usize::from(size) != OBJECT_SIZE {
            return Err(ParseError::BadObjectSize(size));
        }
        let name = BodyName::from_bytes(&data[..24]).ok_or(ParseError::BadName)?;
        let mut v = [0.0; 6];
        for (i, x) in v.iter_mut().enumerate() {
            *x = f64_at(data, 24 + 8 * i)?;
        }
        if !v.iter().all(|x| x.is_finite()) {
            return Err(ParseError::NonFinite);
        }
        if v[..3].iter().any(|x| x.abs() > MAX_TRANSLATION_MM)
            || v[3..].iter().any(|x| x.abs() > core::f64::consts::TAU)
        {
            return Err(ParseError::OutOfRange);
        }
        if v.iter().all(|&x| x == 0.0) {
            continue; // not tracked in this frame
        }
        let slot = out.get_mut(n).ok_or(ParseError::TooManyBodies)?;
        *slot = BodyPose {
            name,
            position: Vector3::new(v[0], v[1], v[2]) * 1e-3,
            attitude: Rotation3::from_euler_angles(v[3], v[4], v[5]),
        };
        n += 1;
    }
    Ok((frame, n))
}

/// Encode one object item (for fake peers and tests).
pub fn encode_object(out: &mut Vec<u8>, name: &str, translation_mm: [f64; 3], rotation: [f64; 3]) {
    out.push(ITEM_OBJECT);
    out.extend_from_slice(&(OBJECT_SIZE as u16).to_le_bytes());
    let mut n = [0u8; 24];
    let len = name.len().min(24);
    n[..len].copy_from_slice(&name.as_bytes()[..len]);
    out.extend_from_slice(&n);
    for x in translation_mm.iter().chain(rotation.iter()) {
        out.extend_from_slice(&x.to_le_bytes());
    }
}

#[cfg(test)]
pub(in crate::vicon) mod tests {
    use super::*;
    use crate::testutil::SplitMix;

    /// A datagram of `items` (name, translation mm, rotation rad), after an
    /// unknown 5-byte item if `unknown`.
    pub(in crate::vicon) fn datagram(
        frame: u32,
        items: &[(&str, [f64; 3], [f64; 3])],
        unknown: bool,
    ) -> Vec<u8> {
        let mut d = frame.to_le_bytes().to_vec();
        d.push((items.len() + usize::from(unknown)) as u8);
        if unknown {
            d.push(7);
            d.extend_from_slice(&5u16.to_le_bytes());
            d.extend_from_slice(b"zzzzz");
        }
        for (name, t, r) in items {
            encode_object(&mut d, name, *t, *r);
        }
        d
    }

    fn scratch() -> [BodyPose; MAX_BODIES] {
        [BodyPose {
            name: BodyName::default(),
            position: Vector3::zeros(),
            attitude: Rotation3::identity(),
        }; MAX_BODIES]
    }

    #[test]
    fn parses_objects_and_skips_unknown_items() {
        let d = datagram(
            42,
            &[
                ("uav", [1000.0, -500.0, 250.0], [0.0, 0.0, 0.5]),
                ("wmr", [0.0, 2000.0, 0.0], [0.0; 3]),
            ],
            true,
        );
        let mut out = scratch();
        assert_eq!(parse(&d, &mut out), Ok((42, 2)));
        assert_eq!(out[0].name.as_str(), "uav");
        assert!((out[0].position - Vector3::new(1.0, -0.5, 0.25)).norm() < 1e-12);
        assert!((out[0].attitude.euler_angles().2 - 0.5).abs() < 1e-12);
        assert_eq!(out[1].name.as_str(), "wmr");
        let occluded = datagram(43, &[("uav", [0.0; 3], [0.0; 3])], false);
        assert_eq!(parse(&occluded, &mut out), Ok((43, 0)));
    }

    #[test]
    fn malformed_datagrams_are_errors() {
        let mut out = scratch();
        let good = datagram(1, &[("uav", [1.0, 2.0, 3.0], [0.1, 0.2, 0.3])], false);
        assert_eq!(parse(&good[..4], &mut out), Err(ParseError::Truncated));
        assert_eq!(
            parse(&good[..good.len() - 1], &mut out),
            Err(ParseError::Truncated)
        );
        let mut bad_size = good.clone();
        bad_size[6] = 71;
        assert_eq!(
            parse(&bad_size, &mut out).unwrap_err(),
            ParseError::BadObjectSize(71)
        );
        let nan = datagram(1, &[("uav", [f64::NAN, 2.0, 3.0], [0.0; 3])], false);
        assert_eq!(parse(&nan, &mut out), Err(ParseError::NonFinite));
        let far = datagram(1, &[("uav", [1e9, 2.0, 3.0], [0.0; 3])], false);
        assert_eq!(parse(&far, &mut out), Err(ParseError::OutOfRange));
        let unnamed = datagram(1, &[("", [1.0, 2.0, 3.0], [0.0; 3])], false);
        assert_eq!(parse(&unnamed, &mut out), Err(ParseError::BadName));
    }

    #[test]
    fn parser_never_panics_on_random_bytes() {
        let mut rng = SplitMix(0x5649_434f);
        let mut out = scratch();
        let template = datagram(9, &[("uav", [1.0, 2.0, 3.0], [0.1, 0.2, 0.3])], true);
        for _ in 0..5000 {
            let len = rng.below(200) as usize;
            let mut d = rng.bytes(len, &[0, 1, 2, 72, 0xff]);
            let _ = parse(&d, &mut out);
            // Mutations of a valid datagram reach deeper states.
            d.clone_from(&template);
            for _ in 0..=rng.below(4) {
                let i = rng.below(d.len() as u64) as usize;
                d[i] = rng.next_u64() as u8;
            }
            d.truncate(rng.below(d.len() as u64 + 1) as usize);
            if let Ok((_, n)) = parse(&d, &mut out) {
                assert!(n <= MAX_BODIES);
            }
        }
    }
}
