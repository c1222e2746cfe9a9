//! The byte form of a core's inputs and outputs, for record and replay:
//! fixed little-endian fields in declaration order, no padding, no
//! allocation (a [`Writer`] fills a caller's buffer), so a loop can
//! record its tick on the hot path and a replay compares outputs byte for
//! byte. Floats are their IEEE-754 bits (`-0.0`, NaN payloads and all).
//!
//! A [`Received`](crate::Received) list is its length, its packets and its
//! overflow count; an `Option` a tag byte (0, 1) and the value; an enum a
//! tag byte and its fields.

use core::fmt;

use nalgebra::{Matrix3, Rotation3, Vector2, Vector3};
use teleop_control::uav::DesiredTrajectory;
use teleop_control::watchdog::LinkState;

/// Why bytes did not decode, or did not fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RecordError {
    /// The buffer ended inside a value (decode), or is full (encode).
    Truncated {
        /// Where.
        at: usize,
    },
    /// A tag byte names no variant.
    BadTag {
        /// Where.
        at: usize,
        /// The byte.
        tag: u8,
    },
    /// A list is longer than its capacity.
    TooLong {
        /// Where.
        at: usize,
    },
    /// Bytes left over after the value.
    Trailing {
        /// How many.
        bytes: usize,
    },
}

impl fmt::Display for RecordError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Truncated { at } => write!(f, "truncated at byte {at}"),
            Self::BadTag { at, tag } => write!(f, "unknown tag {tag} at byte {at}"),
            Self::TooLong { at } => write!(f, "list over its capacity at byte {at}"),
            Self::Trailing { bytes } => write!(f, "{bytes} bytes after the value"),
        }
    }
}

impl std::error::Error for RecordError {}

/// Fills a borrowed buffer.
#[derive(Debug)]
pub struct Writer<'a> {
    buf: &'a mut [u8],
    at: usize,
}

impl<'a> Writer<'a> {
    /// Writing from the start of `buf`.
    pub fn new(buf: &'a mut [u8]) -> Self {
        Self { buf, at: 0 }
    }

    /// Append `bytes`.
    pub fn bytes(&mut self, bytes: &[u8]) -> Result<(), RecordError> {
        let end = self.at + bytes.len();
        let dst = self
            .buf
            .get_mut(self.at..end)
            .ok_or(RecordError::Truncated { at: self.at })?;
        dst.copy_from_slice(bytes);
        self.at = end;
        Ok(())
    }

    /// Bytes written so far.
    pub fn len(&self) -> usize {
        self.at
    }

    /// Nothing written yet.
    pub fn is_empty(&self) -> bool {
        self.at == 0
    }
}

/// Reads a borrowed buffer.
#[derive(Debug)]
pub struct Reader<'a> {
    buf: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    /// Reading from the start of `buf`.
    pub fn new(buf: &'a [u8]) -> Self {
        Self { buf, at: 0 }
    }

    /// The next `n` bytes.
    pub fn bytes(&mut self, n: usize) -> Result<&'a [u8], RecordError> {
        let s = self
            .buf
            .get(self.at..self.at + n)
            .ok_or(RecordError::Truncated { at: self.at })?;
        self.at += n;
        Ok(s)
    }

    /// Where the next byte is.
    pub fn position(&self) -> usize {
        self.at
    }

    /// Bytes not read yet.
    pub fn remaining(&self) -> usize {
        self.buf.len() - self.at
    }
}

/// A value with a byte form.
pub trait Record: Sized {
    /// Append this value's bytes.
    fn put(&self, w: &mut Writer<'_>) -> Result<(), RecordError>;
    /// Read a value.
    fn take(r: &mut Reader<'_>) -> Result<Self, RecordError>;
}

/// `value`'s bytes into `buf`; how many.
pub fn encode<T: Record>(value: &T, buf: &mut [u8]) -> Result<usize, RecordError> {
    let mut w = Writer::new(buf);
    value.put(&mut w)?;
    Ok(w.len())
}

/// The value `bytes` hold, all of them.
pub fn decode<T: Record>(bytes: &[u8]) -> Result<T, RecordError> {
    let mut r = Reader::new(bytes);
    let v = T::take(&mut r)?;
    match r.remaining() {
        0 => Ok(v),
        bytes => Err(RecordError::Trailing { bytes }),
    }
}

macro_rules! number {
    ($($t:ty),*) => {$(
        impl Record for $t {
            fn put(&self, w: &mut Writer<'_>) -> Result<(), RecordError> {
                w.bytes(&self.to_le_bytes())
            }
            fn take(r: &mut Reader<'_>) -> Result<Self, RecordError> {
                let b = r.bytes(core::mem::size_of::<$t>())?;
                Ok(<$t>::from_le_bytes(b.try_into().expect("sized above")))
            }
        }
    )*};
}
number!(u8, u32, u64, f64);

impl Record for bool {
    fn put(&self, w: &mut Writer<'_>) -> Result<(), RecordError> {
        u8::from(*self).put(w)
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, RecordError> {
        let at = r.position();
        match u8::take(r)? {
            0 => Ok(false),
            1 => Ok(true),
            tag => Err(RecordError::BadTag { at, tag }),
        }
    }
}

impl Record for usize {
    fn put(&self, w: &mut Writer<'_>) -> Result<(), RecordError> {
        (*self as u64).put(w)
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, RecordError> {
        let at = r.position();
        usize::try_from(u64::take(r)?).map_err(|_| RecordError::TooLong { at })
    }
}

impl<T: Record + Copy + Default, const N: usize> Record for [T; N] {
    fn put(&self, w: &mut Writer<'_>) -> Result<(), RecordError> {
        self.iter().try_for_each(|v| v.put(w))
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, RecordError> {
        let mut a = [T::default(); N];
        for v in &mut a {
            *v = T::take(r)?;
        }
        Ok(a)
    }
}

impl<T: Record> Record for Option<T> {
    fn put(&self, w: &mut Writer<'_>) -> Result<(), RecordError> {
        match self {
            None => 0u8.put(w),
            Some(v) => {
                1u8.put(w)?;
                v.put(w)
            }
        }
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, RecordError> {
        let at = r.position();
        match u8::take(r)? {
            0 => Ok(None),
            1 => Ok(Some(T::take(r)?)),
            tag => Err(RecordError::BadTag { at, tag }),
        }
    }
}

impl Record for Vector2<f64> {
    fn put(&self, w: &mut Writer<'_>) -> Result<(), RecordError> {
        [self.x, self.y].put(w)
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, RecordError> {
        Ok(Vector2::from(<[f64; 2]>::take(r)?))
    }
}

impl Record for Vector3<f64> {
    fn put(&self, w: &mut Writer<'_>) -> Result<(), RecordError> {
        [self.x, self.y, self.z].put(w)
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, RecordError> {
        Ok(Vector3::from(<[f64; 3]>::take(r)?))
    }
}

impl Record for LinkState {
    fn put(&self, w: &mut Writer<'_>) -> Result<(), RecordError> {
        let tag: u8 = match self {
            LinkState::Engaged => 0,
            LinkState::Holding => 1,
            LinkState::Landing => 2,
            LinkState::AwaitingReengage => 3,
        };
        tag.put(w)
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, RecordError> {
        let at = r.position();
        Ok(match u8::take(r)? {
            0 => LinkState::Engaged,
            1 => LinkState::Holding,
            2 => LinkState::Landing,
            3 => LinkState::AwaitingReengage,
            tag => return Err(RecordError::BadTag { at, tag }),
        })
    }
}

impl Record for Rotation3<f64> {
    /// Its matrix, column by column.
    fn put(&self, w: &mut Writer<'_>) -> Result<(), RecordError> {
        self.matrix().iter().try_for_each(|v| v.put(w))
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, RecordError> {
        let mut m = [0.0; 9];
        for v in &mut m {
            *v = f64::take(r)?;
        }
        Ok(Rotation3::from_matrix_unchecked(
            Matrix3::from_column_slice(&m),
        ))
    }
}

impl Record for DesiredTrajectory {
    fn put(&self, w: &mut Writer<'_>) -> Result<(), RecordError> {
        [self.x, self.v, self.a, self.j]
            .iter()
            .try_for_each(|v| v.put(w))
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, RecordError> {
        Ok(DesiredTrajectory {
            x: Vector3::take(r)?,
            v: Vector3::take(r)?,
            a: Vector3::take(r)?,
            j: Vector3::take(r)?,
        })
    }
}

impl Record for crate::Nanos {
    fn put(&self, w: &mut Writer<'_>) -> Result<(), RecordError> {
        self.0.put(w)
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, RecordError> {
        Ok(crate::Nanos(u64::take(r)?))
    }
}

impl<P: Record + Copy + Default, const N: usize> Record for crate::Received<P, N> {
    fn put(&self, w: &mut Writer<'_>) -> Result<(), RecordError> {
        self.len().put(w)?;
        self.as_slice().iter().try_for_each(|p| p.put(w))?;
        self.overflow().put(w)
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, RecordError> {
        let at = r.position();
        let n = usize::take(r)?;
        if n > N {
            return Err(RecordError::TooLong { at });
        }
        let mut list = Self::new();
        for _ in 0..n {
            list.push(P::take(r)?);
        }
        list.set_overflow(u32::take(r)?);
        Ok(list)
    }
}

/// `Record` for a struct, field by field in the order given.
#[macro_export]
macro_rules! record_struct {
    ($t:ty { $($f:ident),* $(,)? }) => {
        impl $crate::record::Record for $t {
            fn put(
                &self,
                w: &mut $crate::record::Writer<'_>,
            ) -> Result<(), $crate::record::RecordError> {
                $( $crate::record::Record::put(&self.$f, w)?; )*
                Ok(())
            }
            fn take(
                r: &mut $crate::record::Reader<'_>,
            ) -> Result<Self, $crate::record::RecordError> {
                Ok(Self { $( $f: $crate::record::Record::take(r)?, )* })
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Received;

    #[test]
    fn values_round_trip_bit_for_bit_and_bad_bytes_are_named() {
        let mut buf = [0u8; 256];
        let v: (Option<f64>, Received<u32, 4>) =
            (Some(-0.0), [1, 2, 3, 4, 5].into_iter().collect());
        let n = encode(&v.0, &mut buf).unwrap();
        assert_eq!(
            decode::<Option<f64>>(&buf[..n]).unwrap().unwrap().to_bits(),
            (-0.0f64).to_bits()
        );
        let n = encode(&v.1, &mut buf).unwrap();
        let back: Received<u32, 4> = decode(&buf[..n]).unwrap();
        assert_eq!(back, v.1);
        assert_eq!(back.overflow(), 1);
        assert_eq!(
            decode::<Received<u32, 4>>(&buf[..n - 1]),
            Err(RecordError::Truncated { at: n - 4 })
        );
        assert_eq!(
            decode::<Received<u32, 2>>(&buf[..n]),
            Err(RecordError::TooLong { at: 0 })
        );
        assert_eq!(
            decode::<Option<u8>>(&[2, 0]),
            Err(RecordError::BadTag { at: 0, tag: 2 })
        );
        assert_eq!(
            decode::<u8>(&[1, 0]),
            Err(RecordError::Trailing { bytes: 1 })
        );
        assert_eq!(
            encode(&7u64, &mut buf[..4]),
            Err(RecordError::Truncated { at: 0 })
        );
    }
}
