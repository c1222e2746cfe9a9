//! One direction of a UAV run's lockstep link as the roles see it: the
//! sender numbers each packet a role's tick offers (wire format v2's
//! sequence, the gates' Algorithm 1 numbers), a scripted cut drops it, the
//! channel model (or a tape) delivers it, and the receiver's next tick
//! takes what arrived, at most as many as its inputs hold.

use teleop_roles::received::Received;

use crate::tape::{Deck, Numbered, TapeError, TapedChannel};

/// A taped channel with its sender's numbering and counts.
pub struct Wire<P> {
    channel: TapedChannel<P>,
    seq: u64,
    sent: u64,
}

impl<P: Numbered> Wire<P> {
    /// Over `channel`, numbering from 1.
    pub fn new(channel: TapedChannel<P>) -> Self {
        Self {
            channel,
            seq: 0,
            sent: 0,
        }
    }

    /// The channel (its model's statistics).
    pub fn channel(&self) -> &TapedChannel<P> {
        &self.channel
    }

    /// Packets sent (cut ones included).
    pub fn sent(&self) -> u64 {
        self.sent
    }

    /// `n` packets offered at `t`, the `k`-th numbered `seq` made by
    /// `packet(seq)`; while `cut`, each is dropped and counted in
    /// `dropped`.
    pub fn offer(
        &mut self,
        deck: &Deck<'_>,
        t: f64,
        n: u64,
        cut: bool,
        dropped: &mut u64,
        packet: impl Fn(u64) -> P,
    ) {
        for _ in 0..n {
            self.seq += 1;
            self.sent += 1;
            if cut {
                *dropped += 1;
            } else {
                self.channel.send(deck, t, packet(self.seq));
            }
        }
    }

    /// The packets delivered by `t` into `into`, until it is full (the
    /// rest wait for the next tick).
    pub fn deliver<const N: usize>(
        &mut self,
        deck: &mut Deck<'_>,
        t: f64,
        into: &mut Received<P, N>,
    ) -> Result<(), TapeError>
    where
        P: Default,
    {
        while into.len() < N {
            let Some(p) = self.channel.deliver(deck, t)? else {
                break;
            };
            into.push(p);
        }
        Ok(())
    }
}
