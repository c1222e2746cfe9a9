//! [`Maxbotix`], one sensor on a serial port behind [`RangeFinder`]: the
//! port, the lifecycle, the silence timeout and the range check, on top of
//! [`super::codec`].

use core::fmt;

use serialport::SerialPort;

use super::codec::{Model, ParseError, Parser};
use crate::error::{Error, ErrorKind, ErrorType};
use crate::lifecycle::{Lifecycle, LifecycleState, State, TransitionError};
use crate::serial::{self, LinkError, OpenError};
use crate::traits::{RangeFinder, RangeLimits, RangeSample};
use crate::validate::{self, Invalid, Monotonic};

/// What a MaxBotix operation can fail with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MaxbotixError {
    /// The serial port could not be opened.
    Open(OpenError),
    /// The port failed while reading.
    Link(LinkError),
    /// No valid reading for longer than the silence timeout.
    Silent,
    /// Only broken frames arrived in this cycle.
    Malformed(ParseError),
    /// A reading outside the model's span, or bad cycle arguments.
    Invalid(Invalid),
    /// Read before `configure` or after `finalize`.
    NotActive(State),
    /// A lifecycle transition not allowed from the current state.
    Transition(TransitionError),
}

impl fmt::Display for MaxbotixError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("MaxBotix rangefinder: ")?;
        match self {
            Self::Open(e) => write!(f, "{e}"),
            Self::Link(e) => write!(f, "{e}"),
            Self::Silent => f.write_str("no valid reading within the timeout (sensor silent, wrong port or baud, or TTL polarity?)"),
            Self::Malformed(e) => write!(f, "malformed data: {e}"),
            Self::Invalid(e) => write!(f, "{e}"),
            Self::NotActive(s) => write!(f, "not readable in state {s:?}"),
            Self::Transition(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for MaxbotixError {}

impl Error for MaxbotixError {
    fn kind(&self) -> ErrorKind {
        match self {
            Self::Open(e) => e.kind(),
            Self::Link(e) => e.kind(),
            Self::Silent => ErrorKind::Timeout,
            Self::Malformed(_) => ErrorKind::Malformed,
            Self::Invalid(e) => e.kind(),
            Self::NotActive(_) | Self::Transition(_) => ErrorKind::NotActive,
        }
    }
}

crate::error::lifecycle_and_validation_errors!(MaxbotixError);

/// One MaxBotix sensor on a serial port, behind [`RangeFinder`].
pub struct Maxbotix {
    path: Option<String>,
    port: Option<Box<dyn SerialPort>>,
    model: Model,
    parser: Parser,
    life: LifecycleState,
    silence: f64,
    last_good: Option<f64>,
    sample: [Option<RangeSample>; 1],
    clock: Monotonic,
    broken: u64,
}

impl fmt::Debug for Maxbotix {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Maxbotix")
            .field("path", &self.path)
            .field("model", &self.model)
            .field("state", &self.life.state())
            .finish_non_exhaustive()
    }
}

impl Maxbotix {
    /// The sensor baud rate.
    pub const BAUD: u32 = 9600;

    /// A sensor on the serial device `path`, opened by `configure`;
    /// silent for more than `silence` seconds (of the caller's clock) is
    /// an error.
    pub fn new(path: &str, model: Model, silence: f64) -> Self {
        let mut s = Self::with_port(None, model, silence);
        s.path = Some(path.to_owned());
        s
    }

    /// A sensor on an already open port (a pseudo-terminal in tests).
    pub fn from_port(port: Box<dyn SerialPort>, model: Model, silence: f64) -> Self {
        Self::with_port(Some(port), model, silence)
    }

    fn with_port(port: Option<Box<dyn SerialPort>>, model: Model, silence: f64) -> Self {
        Self {
            path: None,
            port,
            model,
            parser: Parser::new(model.digits),
            life: LifecycleState::new(),
            silence: if silence.is_finite() && silence > 0.0 {
                silence
            } else {
                1.0
            },
            last_good: None,
            sample: [None],
            clock: Monotonic::new(),
            broken: 0,
        }
    }

    /// Frames that were broken or out of range so far.
    pub fn broken_frames(&self) -> u64 {
        self.broken
    }

    /// The serial device path, if opened by path.
    pub fn path(&self) -> Option<&str> {
        self.path.as_deref()
    }

    fn accept(&mut self, value: u16, time: f64) -> Result<(), Invalid> {
        if value < self.model.min || value > self.model.max {
            return Err(Invalid::OutOfRange);
        }
        let range = f64::from(value) * self.model.units.metres();
        self.sample[0] = Some(RangeSample {
            t: time,
            range,
            echo: value < self.model.max,
        });
        Ok(())
    }
}

impl ErrorType for Maxbotix {
    type Error = MaxbotixError;
}

impl Lifecycle for Maxbotix {
    fn state(&self) -> State {
        self.life.state()
    }

    /// Opens the port (if given by path) and forgets stale input.
    fn configure(&mut self) -> Result<(), MaxbotixError> {
        self.life.check(State::Inactive)?;
        if self.port.is_none() {
            let path = self.path.as_deref().unwrap_or("");
            self.port = Some(serial::open(path, Self::BAUD).map_err(MaxbotixError::Open)?);
        }
        if let Some(p) = self.port.as_mut() {
            serial::prepare(p.as_mut()).map_err(MaxbotixError::Link)?;
            let _ = p.clear(serialport::ClearBuffer::Input);
        }
        self.parser = Parser::new(self.model.digits);
        self.last_good = None;
        Ok(self.life.go(State::Inactive)?)
    }

    fn activate(&mut self) -> Result<(), MaxbotixError> {
        Ok(self.life.go(State::Active)?)
    }

    fn deactivate(&mut self) -> Result<(), MaxbotixError> {
        Ok(self.life.go(State::Inactive)?)
    }

    /// Closes the port.
    fn finalize(&mut self) -> Result<(), MaxbotixError> {
        self.life.go(State::Finalized)?;
        self.port = None;
        Ok(())
    }
}

impl RangeFinder for Maxbotix {
    fn limits(&self) -> RangeLimits {
        self.model.limits()
    }

    /// Parses every byte that has arrived; readings get the caller's
    /// `time`. Broken frames are counted; if only broken frames arrived
    /// the cycle is an error. No valid reading for `silence` seconds after
    /// the first read is [`MaxbotixError::Silent`].
    fn read(&mut self, time: f64, period: f64) -> Result<bool, MaxbotixError> {
        if !self.life.is_readable() {
            return Err(MaxbotixError::NotActive(self.life.state()));
        }
        validate::cycle(time, period)?;
        self.clock.check(time)?;
        let since = *self.last_good.get_or_insert(time);
        let mut fresh = false;
        let mut last_err = None;
        let mut buf = [0u8; 256];
        loop {
            let Some(port) = self.port.as_mut() else {
                return Err(MaxbotixError::Link(LinkError::Disconnected));
            };
            let n = serial::drain(port.as_mut(), &mut buf).map_err(MaxbotixError::Link)?;
            for &b in &buf[..n] {
                match self.parser.push(b) {
                    Some(Ok(v)) => match self.accept(v, time) {
                        Ok(()) => fresh = true,
                        Err(e) => {
                            self.broken += 1;
                            last_err = Some(MaxbotixError::Invalid(e));
                        }
                    },
                    Some(Err(e)) => {
                        self.broken += 1;
                        last_err = Some(MaxbotixError::Malformed(e));
                    }
                    None => {}
                }
            }
            if n < buf.len() {
                break;
            }
        }
        if fresh {
            self.last_good = Some(time);
            return Ok(true);
        }
        if let Some(e) = last_err {
            return Err(e);
        }
        if time - since > self.silence {
            return Err(MaxbotixError::Silent);
        }
        Ok(false)
    }

    fn ranges(&self) -> &[Option<RangeSample>] {
        &self.sample
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serialport::TTYPort;
    use std::io::Write;

    fn pty(model: Model) -> (TTYPort, Maxbotix) {
        let (master, slave) = TTYPort::pair().expect("pseudo-terminal pair");
        (master, Maxbotix::from_port(Box::new(slave), model, 0.5))
    }

    #[test]
    fn driver_on_a_pty_reads_validates_and_resynchronises() {
        let (mut sensor, mut d) = pty(Model::HRLV_EZ);
        assert_eq!(d.read(0.0, 0.01).unwrap_err().kind(), ErrorKind::NotActive);
        d.configure().unwrap();
        d.activate().unwrap();
        assert!(!d.read(0.0, 0.01).unwrap());
        sensor.write_all(b"R1234\r").unwrap();
        sensor.flush().unwrap();
        // Bytes cross the pty asynchronously: poll with a bounded number of cycles.
        let mut t = 0.0;
        let mut got = false;
        for _ in 0..200 {
            t += 0.001;
            if d.read(t, 0.001).unwrap() {
                got = true;
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        assert!(got, "reading crossed the pty");
        let s = d.ranges()[0].unwrap();
        assert!((s.range - 1.234).abs() < 1e-12 && s.echo);

        // Corrupted then resynchronising: garbage, out-of-range, then good.
        sensor.write_all(b"\xff\x00R12\rR0100\rR5000\r").unwrap();
        sensor.flush().unwrap();
        let mut seen_max = false;
        for _ in 0..200 {
            t += 0.001;
            let _ = d.read(t, 0.001);
            if d.ranges()[0].is_some_and(|s| !s.echo) {
                seen_max = true;
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        assert!(seen_max, "resynchronised on the next R");
        assert!(d.broken_frames() >= 2, "{} broken", d.broken_frames());

        // Only garbage in a cycle: an error, not a value.
        sensor.write_all(b"R9x9\r").unwrap();
        sensor.flush().unwrap();
        let mut malformed = false;
        for _ in 0..200 {
            t += 0.001;
            if let Err(e) = d.read(t, 0.001) {
                assert_eq!(e.kind(), ErrorKind::Malformed);
                malformed = true;
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        assert!(malformed);

        // Then silence: a named timeout.
        let e = d.read(t + 1.0, 0.001).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Timeout);
        assert!(e.to_string().starts_with("MaxBotix rangefinder"));
        d.finalize().unwrap();
        assert_eq!(
            d.read(t + 2.0, 0.001).unwrap_err().kind(),
            ErrorKind::NotActive
        );
    }

    #[test]
    fn peer_hang_up_is_disconnected() {
        let (sensor, mut d) = pty(Model::LV_EZ);
        d.configure().unwrap();
        assert!(!d.read(0.0, 0.01).unwrap());
        drop(sensor);
        let e = d.read(0.01, 0.01).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Disconnected, "{e}");
        assert!(
            e.to_string()
                .contains("MaxBotix rangefinder: serial device disconnected")
        );
    }

    #[test]
    fn absent_device_is_a_named_open_error() {
        let mut d = Maxbotix::new("/dev/teleop-no-such-maxbotix", Model::LV_EZ, 1.0);
        let e = d.configure().unwrap_err();
        assert_eq!(e, MaxbotixError::Open(OpenError::NotFound));
        assert!(
            e.to_string()
                .contains("MaxBotix rangefinder: no such serial device")
        );
        assert_eq!(d.state(), State::Unconfigured);
    }

    #[test]
    fn opens_a_pty_by_path() {
        let (mut sensor, slave) = TTYPort::pair().unwrap();
        let path = slave.name().unwrap();
        drop(slave);
        let mut d = Maxbotix::new(&path, Model::XL_EZ, 1.0);
        d.configure().unwrap();
        sensor.write_all(b"R765\r").unwrap();
        sensor.flush().unwrap();
        let mut t = 0.0;
        for _ in 0..200 {
            t += 0.001;
            if d.read(t, 0.001).unwrap() {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        let s = d.ranges()[0].unwrap();
        assert!((s.range - 7.65).abs() < 1e-12 && !s.echo);
    }
}
