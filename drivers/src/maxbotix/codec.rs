//! The MaxBotix serial format alone: the sensor models ([`Model`]: digits,
//! unit, span) and [`Parser`], which turns bytes into readings one byte at
//! a time and resynchronises on the next `R`. Pure: no I/O, no allocation.

use core::fmt;

use crate::traits::RangeLimits;

/// The unit of the digits a model sends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Units {
    /// Inches (LV-MaxSonar).
    Inches,
    /// Centimetres (XL-MaxSonar).
    Centimetres,
    /// Millimetres (HRLV-MaxSonar and other high-resolution models).
    Millimetres,
}

impl Units {
    /// Metres per unit.
    pub fn metres(self) -> f64 {
        match self {
            Self::Inches => 0.0254,
            Self::Centimetres => 0.01,
            Self::Millimetres => 0.001,
        }
    }
}

/// A sensor model: digits per reading, unit, the span it reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Model {
    /// Decimal digits after `R` (3 or 4).
    pub digits: u8,
    /// Unit of the digits.
    pub units: Units,
    /// Smallest value the sensor reports, in `units`.
    pub min: u16,
    /// Largest value the sensor reports, in `units`; it also means "no
    /// echo within range".
    pub max: u16,
}

impl Model {
    /// LV-MaxSonar-EZ: `R` + 3 digits, inches, 6-254.
    pub const LV_EZ: Self = Self {
        digits: 3,
        units: Units::Inches,
        min: 6,
        max: 254,
    };
    /// XL-MaxSonar-EZ: `R` + 3 digits, centimetres, 20-765.
    pub const XL_EZ: Self = Self {
        digits: 3,
        units: Units::Centimetres,
        min: 20,
        max: 765,
    };
    /// HRLV-MaxSonar-EZ: `R` + 4 digits, millimetres, 300-5000.
    pub const HRLV_EZ: Self = Self {
        digits: 4,
        units: Units::Millimetres,
        min: 300,
        max: 5000,
    };

    /// The span in metres.
    pub fn limits(&self) -> RangeLimits {
        RangeLimits {
            min: f64::from(self.min) * self.units.metres(),
            max: f64::from(self.max) * self.units.metres(),
        }
    }
}

/// Why bytes did not form a reading.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParseError {
    /// A byte that cannot come where it came (not `R`, digit or CR in place).
    UnexpectedByte(u8),
    /// CR after fewer digits than the model sends.
    TooFewDigits,
    /// More digits than the model sends.
    TooManyDigits,
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::UnexpectedByte(b) => write!(f, "unexpected byte 0x{b:02x}"),
            Self::TooFewDigits => f.write_str("too few digits before CR"),
            Self::TooManyDigits => f.write_str("too many digits"),
        }
    }
}

/// The byte-at-a-time parser.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Parser {
    digits: u8,
    in_frame: bool,
    got: u8,
    value: u16,
}

impl Parser {
    /// A parser for `digits`-digit readings, waiting for `R`.
    pub fn new(digits: u8) -> Self {
        Self {
            digits: digits.clamp(1, 4),
            in_frame: false,
            got: 0,
            value: 0,
        }
    }

    /// Feed one byte: `Some(Ok(value))` at the end of a reading,
    /// `Some(Err(_))` when a frame broke (the parser then waits for the
    /// next `R`; a stray byte outside a frame is not reported), `None` otherwise.
    pub fn push(&mut self, b: u8) -> Option<Result<u16, ParseError>> {
        if b == b'R' {
            let broke = self.in_frame;
            self.in_frame = true;
            self.got = 0;
            self.value = 0;
            return broke.then_some(Err(ParseError::TooFewDigits));
        }
        if !self.in_frame {
            return None;
        }
        match b {
            b'0'..=b'9' if self.got < self.digits => {
                self.value = self.value * 10 + u16::from(b - b'0');
                self.got += 1;
                None
            }
            b'0'..=b'9' => {
                self.in_frame = false;
                Some(Err(ParseError::TooManyDigits))
            }
            b'\r' => {
                self.in_frame = false;
                if self.got == self.digits {
                    Some(Ok(self.value))
                } else {
                    Some(Err(ParseError::TooFewDigits))
                }
            }
            other => {
                self.in_frame = false;
                Some(Err(ParseError::UnexpectedByte(other)))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::SplitMix;

    fn parse_all(p: &mut Parser, bytes: &[u8]) -> (Vec<u16>, usize) {
        let mut ok = Vec::new();
        let mut bad = 0;
        for &b in bytes {
            match p.push(b) {
                Some(Ok(v)) => ok.push(v),
                Some(Err(_)) => bad += 1,
                None => {}
            }
        }
        (ok, bad)
    }

    #[test]
    fn parser_reads_good_corrupted_and_resynchronising_streams() {
        let mut p = Parser::new(3);
        assert_eq!(
            parse_all(&mut p, b"R123\rR006\rR254\r"),
            (vec![123, 6, 254], 0)
        );
        // Starting mid-frame, garbage, a truncated frame, an extra digit.
        let (ok, bad) = parse_all(&mut p, b"45\r\x00\xffR12R077\rR1x3\rR1234\rR100\r");
        assert_eq!(ok, vec![77, 100]);
        assert_eq!(bad, 3);
        let mut p4 = Parser::new(4);
        assert_eq!(
            parse_all(&mut p4, b"R0300\rR5000\rR123\r"),
            (vec![300, 5000], 1)
        );
    }

    #[test]
    fn parser_never_panics_on_random_bytes() {
        let mut rng = SplitMix(0x4d41_5842);
        for digits in [3, 4] {
            let mut p = Parser::new(digits);
            for _ in 0..2000 {
                let len = rng.below(64) as usize;
                for b in rng.bytes(len, b"R0123456789\r") {
                    if let Some(Ok(v)) = p.push(b) {
                        assert!(v < 10_000);
                    }
                }
            }
        }
    }
}
