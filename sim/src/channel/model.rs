//! The channel itself: one direction of the Internet, packet by packet.

use core::cmp::{Ordering, Reverse};
use std::collections::BinaryHeap;

use teleop_control::ParamError;

use super::delay::DelaySampler;
use super::loss::LossState;
use super::params::ChannelParams;
use super::stats::ChannelStats;
use crate::rng::Rng;
use teleop_roles::SendTimer;

/// A packet copy handed to the receiver, with what the channel knows of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Delivery<P> {
    /// The payload.
    pub packet: P,
    /// 0-based index of the [`Channel::send`] call that sent it.
    pub send_index: u64,
    /// Send time, s.
    pub sent_at: f64,
    /// Arrival time, s (`sent_at` + its own delay).
    pub arrival: f64,
    /// `true` for the extra copy made by duplication.
    pub duplicate: bool,
}

/// What [`Channel::send`] did with a packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SendOutcome {
    /// Dropped by the loss model.
    Lost,
    /// In flight; `copies` is 1, or 2 when duplicated (a copy dropped by
    /// overflow is not counted here).
    InFlight {
        /// Copies now in flight.
        copies: u8,
    },
    /// Not lost, but every copy was dropped because the buffer was full.
    Overflowed,
    /// Refused: the send time was not finite.
    Rejected,
}

/// One copy in flight, ordered by (arrival, scheduling order).
#[derive(Debug, Clone, Copy)]
struct InFlight<P> {
    arrival: f64,
    order: u64,
    delivery: Delivery<P>,
}

impl<P> PartialEq for InFlight<P> {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl<P> Eq for InFlight<P> {}
impl<P> PartialOrd for InFlight<P> {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl<P> Ord for InFlight<P> {
    fn cmp(&self, other: &Self) -> Ordering {
        self.arrival
            .total_cmp(&other.arrival)
            .then(self.order.cmp(&other.order))
    }
}

/// One direction of the master-slave network (thesis 5.1): varying delay,
/// loss, reordering ("data-swapping") and duplication, deterministic for
/// the `Rng` it is given.
///
/// - [`Channel::send`] decides per packet: loss (the [`LossModel`](super::LossModel)
///   (super::LossModel) state advances once per packet), then with
///   `duplicate_probability` a second copy; every copy draws its own delay,
///   so copies sent close together can swap order.
/// - [`Channel::deliver`] (call repeatedly) returns the copies whose arrival
///   time is `<= t`, earliest arrival first; equal arrival times come out in
///   the order they were scheduled.
/// - No sequence-number filtering: the receiver (PSPM's sequence gate in
///   `teleop-control`) must drop stale and repeated packets itself, which is
///   the "no data duplication" assumption of Th. 3.1 / 3.3 (ch. 2-3).
///
/// In-flight copies live in a buffer of `capacity` allocated in
/// [`Channel::new`]; `send` and `deliver` never allocate. A copy sent while
/// the buffer is full is dropped (tail drop) and counted. Send times should
/// be non-decreasing and not earlier than the last `deliver` time.
#[derive(Debug, Clone)]
pub struct Channel<P> {
    params: ChannelParams,
    timer: SendTimer,
    rng: Rng,
    delay: DelaySampler,
    loss: LossState,
    heap: BinaryHeap<Reverse<InFlight<P>>>,
    next_index: u64,
    next_order: u64,
    stats: ChannelStats,
    last_arrival: Option<f64>,
    last_fresh_arrival: Option<f64>,
    max_delivered: Option<u64>,
}

impl<P: Copy> Channel<P> {
    /// A channel with validated `params`, drawing from `rng` (fork it per
    /// direction, e.g. `Rng::fork(seed, "channel.master_to_slave")`).
    pub fn new(params: ChannelParams, rng: Rng) -> Result<Self, ParamError> {
        params.validate()?;
        let timer = SendTimer::from_secs(params.send_period)?;
        let heap = BinaryHeap::with_capacity(params.capacity);
        Ok(Self {
            params,
            timer,
            rng,
            delay: DelaySampler::new(),
            loss: LossState::new(),
            heap,
            next_index: 0,
            next_order: 0,
            stats: ChannelStats::default(),
            last_arrival: None,
            last_fresh_arrival: None,
            max_delivered: None,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &ChannelParams {
        &self.params
    }

    /// A fresh [`SendTimer`] (first due at t = 0) for this channel's
    /// `send_period`.
    pub fn send_timer(&self) -> SendTimer {
        self.timer
    }

    /// Counters and statistics so far.
    pub fn stats(&self) -> &ChannelStats {
        &self.stats
    }

    /// Copies currently in flight.
    pub fn in_flight(&self) -> usize {
        self.heap.len()
    }

    /// Arrival time of the next copy, s, if any is in flight.
    pub fn next_arrival(&self) -> Option<f64> {
        self.heap.peek().map(|Reverse(f)| f.arrival)
    }

    /// Whether a copy has arrived by `t` (false for NaN `t`).
    pub fn due(&self, t: f64) -> bool {
        self.next_arrival().is_some_and(|a| a <= t)
    }

    /// Offers `packet` at time `t` s. A non-finite `t` is refused
    /// ([`SendOutcome::Rejected`], counted in `rejected`, no random draw).
    pub fn send(&mut self, t: f64, packet: P) -> SendOutcome {
        if !t.is_finite() {
            self.stats.rejected += 1;
            return SendOutcome::Rejected;
        }
        let send_index = self.next_index;
        self.next_index += 1;
        self.stats.sent += 1;
        if self.loss.lost(&self.params.loss, &mut self.rng) {
            self.stats.lost += 1;
            return SendOutcome::Lost;
        }
        let mut copies = u8::from(self.schedule(t, send_index, packet, false));
        let p_dup = self.params.duplicate_probability;
        if p_dup > 0.0 && self.rng.bernoulli(p_dup) {
            self.stats.duplicated += 1;
            copies += u8::from(self.schedule(t, send_index, packet, true));
        }
        if copies == 0 {
            SendOutcome::Overflowed
        } else {
            SendOutcome::InFlight { copies }
        }
    }

    fn schedule(&mut self, t: f64, send_index: u64, packet: P, duplicate: bool) -> bool {
        let d = self.delay.sample(&self.params.delay, &mut self.rng);
        if self.heap.len() >= self.params.capacity {
            self.stats.overflowed += 1;
            return false;
        }
        let arrival = t + d;
        let order = self.next_order;
        self.next_order += 1;
        self.heap.push(Reverse(InFlight {
            arrival,
            order,
            delivery: Delivery {
                packet,
                send_index,
                sent_at: t,
                arrival,
                duplicate,
            },
        }));
        true
    }

    /// The next copy that has arrived by `t` s, earliest first; `None` when
    /// none has (always `None` for NaN `t`; `+inf` drains the channel).
    pub fn deliver(&mut self, t: f64) -> Option<P> {
        self.deliver_meta(t).map(|d| d.packet)
    }

    /// [`Channel::deliver`] with the copy's send index and times.
    pub fn deliver_meta(&mut self, t: f64) -> Option<Delivery<P>> {
        if !self.due(t) {
            return None;
        }
        let Reverse(f) = self.heap.pop()?;
        let d = f.delivery;
        let s = &mut self.stats;
        s.delivered += 1;
        s.delay.push(d.arrival - d.sent_at);
        if let Some(prev) = self.last_arrival {
            s.separation.push(d.arrival - prev);
        }
        self.last_arrival = Some(d.arrival);
        match self.max_delivered {
            Some(m) if d.send_index < m => s.reordered += 1,
            Some(m) if d.send_index == m => {}
            _ => {
                s.fresh += 1;
                if let Some(prev) = self.last_fresh_arrival {
                    s.fresh_separation.push(d.arrival - prev);
                }
                self.last_fresh_arrival = Some(d.arrival);
                self.max_delivered = Some(d.send_index);
            }
        }
        Some(d)
    }
}
