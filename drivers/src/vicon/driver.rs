//! [`Vicon`], a Tracker object-stream receiver behind [`MotionCapture`]:
//! the UDP socket, the lifecycle, the newest-frame rule (UDP reorders) and
//! the silence timeout, on top of [`super::codec`].

use core::fmt;
use std::io;
use std::net::{SocketAddr, UdpSocket};

use nalgebra::{Rotation3, Vector3};

use super::codec::{MAX_BODIES, ParseError, parse};
use crate::error::{Error, ErrorKind, ErrorType};
use crate::lifecycle::{Lifecycle, LifecycleState, State, TransitionError};
use crate::traits::{BodyName, BodyPose, MocapFrameInfo, MotionCapture};
use crate::validate::{self, Invalid, Monotonic};

/// What a Vicon operation can fail with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ViconError {
    /// The UDP socket could not be bound (address in use, not local).
    Bind(io::ErrorKind),
    /// Receiving failed.
    Io(io::ErrorKind),
    /// No valid frame for longer than the silence timeout.
    Silent,
    /// Only malformed datagrams arrived in this cycle.
    Malformed(ParseError),
    /// Bad cycle arguments or time.
    Invalid(Invalid),
    /// Read before `configure` or after `finalize`.
    NotActive(State),
    /// A lifecycle transition not allowed from the current state.
    Transition(TransitionError),
}

impl fmt::Display for ViconError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("Vicon Tracker UDP stream: ")?;
        match self {
            Self::Bind(k) => write!(f, "cannot bind the UDP socket: {k}"),
            Self::Io(k) => write!(f, "receive failed: {k}"),
            Self::Silent => f.write_str("no valid frame within the timeout (Tracker not streaming, wrong port or destination address?)"),
            Self::Malformed(e) => write!(f, "malformed datagram: {e}"),
            Self::Invalid(e) => write!(f, "{e}"),
            Self::NotActive(s) => write!(f, "not readable in state {s:?}"),
            Self::Transition(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for ViconError {}

impl Error for ViconError {
    fn kind(&self) -> ErrorKind {
        match self {
            Self::Bind(_) | Self::Io(_) => ErrorKind::Io,
            Self::Silent => ErrorKind::Timeout,
            Self::Malformed(_) => ErrorKind::Malformed,
            Self::Invalid(e) => e.kind(),
            Self::NotActive(_) | Self::Transition(_) => ErrorKind::NotActive,
        }
    }
}

crate::error::lifecycle_and_validation_errors!(ViconError);

/// A Vicon Tracker object-stream receiver behind [`MotionCapture`].
#[derive(Debug)]
pub struct Vicon {
    bind: SocketAddr,
    socket: Option<UdpSocket>,
    life: LifecycleState,
    silence: f64,
    last_good: Option<f64>,
    last_frame: Option<u32>,
    bodies: [BodyPose; MAX_BODIES],
    count: usize,
    clock: Monotonic,
    malformed: u64,
    stale: u64,
}

impl Vicon {
    /// Tracker's default destination port.
    pub const DEFAULT_PORT: u16 = 51001;
    /// Silence timeout used when the given one is not positive, s.
    pub const DEFAULT_SILENCE: f64 = 1.0;

    /// A receiver that binds `bind` on `configure`; silent for more than
    /// `silence` seconds (of the caller's clock) is an error.
    pub fn new(bind: SocketAddr, silence: f64) -> Self {
        let none = BodyPose {
            name: BodyName::default(),
            position: Vector3::zeros(),
            attitude: Rotation3::identity(),
        };
        Self {
            bind,
            socket: None,
            life: LifecycleState::new(),
            silence: if silence.is_finite() && silence > 0.0 {
                silence
            } else {
                Self::DEFAULT_SILENCE
            },
            last_good: None,
            last_frame: None,
            bodies: [none; MAX_BODIES],
            count: 0,
            clock: Monotonic::new(),
            malformed: 0,
            stale: 0,
        }
    }

    /// The bound address (after `configure`).
    pub fn local_addr(&self) -> Option<SocketAddr> {
        self.socket.as_ref().and_then(|s| s.local_addr().ok())
    }

    /// Malformed datagrams so far.
    pub fn malformed_datagrams(&self) -> u64 {
        self.malformed
    }

    /// Datagrams dropped because their frame was not newer (reordered or duplicated).
    pub fn stale_datagrams(&self) -> u64 {
        self.stale
    }
}

impl ErrorType for Vicon {
    type Error = ViconError;
}

impl Lifecycle for Vicon {
    fn state(&self) -> State {
        self.life.state()
    }

    /// Binds the socket, non-blocking.
    fn configure(&mut self) -> Result<(), ViconError> {
        self.life.check(State::Inactive)?;
        let s = UdpSocket::bind(self.bind).map_err(|e| ViconError::Bind(e.kind()))?;
        s.set_nonblocking(true)
            .map_err(|e| ViconError::Bind(e.kind()))?;
        self.socket = Some(s);
        self.last_good = None;
        Ok(self.life.go(State::Inactive)?)
    }

    fn activate(&mut self) -> Result<(), ViconError> {
        Ok(self.life.go(State::Active)?)
    }

    fn deactivate(&mut self) -> Result<(), ViconError> {
        Ok(self.life.go(State::Inactive)?)
    }

    /// Closes the socket.
    fn finalize(&mut self) -> Result<(), ViconError> {
        self.life.go(State::Finalized)?;
        self.socket = None;
        Ok(())
    }
}

impl MotionCapture for Vicon {
    /// Drains every datagram that has arrived and keeps the newest valid
    /// frame; older or repeated frame numbers are dropped (UDP reorders).
    fn read(&mut self, time: f64, period: f64) -> Result<Option<MocapFrameInfo>, ViconError> {
        if !self.life.is_readable() {
            return Err(ViconError::NotActive(self.life.state()));
        }
        validate::cycle(time, period)?;
        self.clock.check(time)?;
        let since = *self.last_good.get_or_insert(time);
        let Some(socket) = self.socket.as_ref() else {
            return Err(ViconError::NotActive(self.life.state()));
        };
        let mut buf = [0u8; 2048];
        let mut scratch = self.bodies;
        let mut fresh = None;
        let mut last_err = None;
        loop {
            let n = match socket.recv(&mut buf) {
                Ok(n) => n,
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => break,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(ViconError::Io(e.kind())),
            };
            match parse(&buf[..n], &mut scratch) {
                Ok((frame, count)) => {
                    if self.last_frame.is_some_and(|last| frame <= last) {
                        self.stale += 1;
                        continue;
                    }
                    self.last_frame = Some(frame);
                    self.bodies[..count].copy_from_slice(&scratch[..count]);
                    self.count = count;
                    fresh = Some(MocapFrameInfo {
                        frame: u64::from(frame),
                        t: time,
                        bodies: count,
                    });
                }
                Err(e) => {
                    self.malformed += 1;
                    last_err = Some(e);
                }
            }
        }
        if fresh.is_some() {
            self.last_good = Some(time);
            return Ok(fresh);
        }
        if let Some(e) = last_err {
            return Err(ViconError::Malformed(e));
        }
        if time - since > self.silence {
            return Err(ViconError::Silent);
        }
        Ok(None)
    }

    fn bodies(&self) -> &[BodyPose] {
        &self.bodies[..self.count]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vicon::codec::tests::datagram;

    fn wait_frame(v: &mut Vicon, t: &mut f64) -> Result<Option<MocapFrameInfo>, ViconError> {
        for _ in 0..500 {
            *t += 0.001;
            match v.read(*t, 0.001) {
                Ok(None) => std::thread::sleep(std::time::Duration::from_millis(1)),
                other => return other,
            }
        }
        Ok(None)
    }

    #[test]
    fn receives_a_fake_tracker_on_loopback() {
        let mut v = Vicon::new("127.0.0.1:0".parse().unwrap(), 0.5);
        assert_eq!(v.read(0.0, 0.01).unwrap_err().kind(), ErrorKind::NotActive);
        v.configure().unwrap();
        v.activate().unwrap();
        let to = v.local_addr().unwrap();
        let tracker = UdpSocket::bind("127.0.0.1:0").unwrap();
        let mut t = 0.0;
        tracker
            .send_to(
                &datagram(10, &[("uav", [100.0, 0.0, -1000.0], [0.0; 3])], true),
                to,
            )
            .unwrap();
        let info = wait_frame(&mut v, &mut t).unwrap().expect("frame arrived");
        assert_eq!((info.frame, info.bodies), (10, 1));
        assert!((v.body("uav").unwrap().position.z + 1.0).abs() < 1e-12);

        // An older frame (reordered) is dropped; a newer one replaces it.
        tracker
            .send_to(
                &datagram(9, &[("uav", [0.0, 0.0, 1.0], [0.0; 3])], false),
                to,
            )
            .unwrap();
        tracker
            .send_to(
                &datagram(11, &[("uav", [200.0, 0.0, -1000.0], [0.0; 3])], false),
                to,
            )
            .unwrap();
        let mut newest = None;
        for _ in 0..500 {
            t += 0.001;
            if let Some(i) = v.read(t, 0.001).unwrap() {
                newest = Some(i.frame);
            }
            if newest == Some(11) && v.stale_datagrams() == 1 {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        assert_eq!(newest, Some(11));
        assert_eq!(v.stale_datagrams(), 1);

        // Malformed only: an error naming the stream.
        tracker.send_to(&[1, 2, 3], to).unwrap();
        let e = wait_frame(&mut v, &mut t).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Malformed);
        assert!(e.to_string().starts_with("Vicon Tracker UDP stream"));

        // Silence: a timeout.
        let e = v.read(t + 1.0, 0.001).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Timeout);
        v.finalize().unwrap();
    }

    #[test]
    fn bind_failure_is_named() {
        let taken = UdpSocket::bind("127.0.0.1:0").unwrap();
        let mut v = Vicon::new(taken.local_addr().unwrap(), 1.0);
        let e = v.configure().unwrap_err();
        assert_eq!(e, ViconError::Bind(io::ErrorKind::AddrInUse));
        assert!(e.to_string().contains("cannot bind"));
        assert_eq!(v.state(), State::Unconfigured);
    }
}
