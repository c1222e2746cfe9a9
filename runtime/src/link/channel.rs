//! The simulator's channel model as a [`Transport`]: in lockstep when fed
//! simulated time, the one-host emulator when the relay feeds it
//! `CLOCK_MONOTONIC`.

use teleop_sim::channel::{Channel, ChannelParams, SendOutcome};
use teleop_sim::rng::Rng;
use teleop_topics::WireFrame;

use super::{SendError, Transport, TransportStats};

/// One direction of the network, modelled: delay distributions, Bernoulli
/// and burst loss, duplication, reordering, trace-driven delay (the
/// scenario's `[link.*]` sections). A frame sent is delivered (or not)
/// to the same object's [`receive`](Transport::receive).
#[derive(Debug, Clone)]
pub struct ChannelTransport {
    channel: Channel<WireFrame>,
    stats: TransportStats,
}

impl ChannelTransport {
    /// The model `params` drawing from `rng` (fork it with
    /// `teleop_sim::channel::Direction::rng`, so sim and rt agree). The
    /// channel preallocates its capacity: nothing allocates afterwards.
    pub fn new(params: ChannelParams, rng: Rng) -> Result<Self, teleop_control::ParamError> {
        Ok(Self {
            channel: Channel::new(params, rng)?,
            stats: TransportStats::default(),
        })
    }

    /// The channel model's statistics (delays, separations, reordering).
    pub fn channel_stats(&self) -> &teleop_sim::channel::ChannelStats {
        self.channel.stats()
    }
}

impl Transport for ChannelTransport {
    fn send(&mut self, t_sent: f64, bytes: &[u8]) -> Result<(), SendError> {
        let frame = WireFrame::from_bytes(bytes).ok_or(SendError::TooLong)?;
        match self.channel.send(t_sent, frame) {
            SendOutcome::InFlight { copies } => {
                self.stats.duplicated += u64::from(copies.saturating_sub(1));
                Ok(())
            }
            // The network lost it: that is the model working, not an error.
            SendOutcome::Lost | SendOutcome::Overflowed => {
                self.stats.lost += 1;
                Ok(())
            }
            SendOutcome::Rejected => Err(SendError::Refused),
        }
    }

    fn receive(&mut self, t: f64) -> Option<WireFrame> {
        self.channel.deliver(t)
    }

    fn stats(&self) -> TransportStats {
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use teleop_link::wire::Direction;
    use teleop_sim::channel::LinkStream;

    fn params(toml: &str) -> ChannelParams {
        toml::from_str(toml).unwrap()
    }

    #[test]
    fn a_lossless_constant_delay_channel_delivers_each_frame_once_after_its_delay() {
        let p = params(
            "send_period = 0.01\ncapacity = 16\ndelay = { kind = \"constant\", delay = 0.1 }\nloss = { kind = \"none\" }\nduplicate_probability = 0.0",
        );
        let mut t = ChannelTransport::new(p, Direction::Up.rng(1)).unwrap();
        t.send(1.0, &[7; 72]).unwrap();
        assert!(t.receive(1.099).is_none());
        let f = t.receive(1.1).unwrap();
        assert_eq!(f.as_bytes(), &[7; 72]);
        assert!(t.receive(10.0).is_none());
        assert_eq!(t.send(1.0, &[0; 200]), Err(SendError::TooLong));
        assert_eq!(t.send(f64::NAN, &[0; 72]), Err(SendError::Refused));
    }
}
