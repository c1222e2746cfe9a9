//! The exogenous inputs of a lockstep run, step by step ("the tape"):
//! what the seeded models outside the control code produced, namely the
//! operator's hand force, the network's deliveries, the motion-capture
//! frames handed to the estimator, the sonar readings, and the wind.
//!
//! A live run records them ([`Deck::record`]). `teleop replay` plays them
//! back in the models' place ([`Deck::play`]), so the same scenario code
//! (plants and controllers) runs from the recorded inputs and must
//! reproduce the recording byte for byte: the determinism contract, with
//! the inputs read back rather than regenerated from the seed.

use std::collections::BTreeMap;
use std::fmt;

use nalgebra::{Matrix3, Rotation3, Vector2, Vector3};
use teleop_link::wire::Direction;

use crate::channel::Channel;

/// A motion-capture frame as the estimator took it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TapeFrame {
    /// Capture time \[s\].
    pub t_capture: f64,
    /// Measured position \[m\].
    pub position: [f64; 3],
    /// Measured attitude, the rotation matrix column-major.
    pub attitude: [f64; 9],
}

impl TapeFrame {
    /// The frame's position and attitude as the estimator reads them.
    pub fn pose(&self) -> (Vector3<f64>, Rotation3<f64>) {
        (
            Vector3::from(self.position),
            Rotation3::from_matrix_unchecked(Matrix3::from_column_slice(&self.attitude)),
        )
    }
}

/// The inputs of one lockstep step.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepInputs {
    /// The operator's force on the device \[N\], if the master ticked (a
    /// planar device's third component is 0).
    pub human: Option<[f64; 3]>,
    /// The wind force on the vehicle \[N\], if the plant stepped.
    pub wind: Option<[f64; 3]>,
    /// Sequence numbers of the master → slave packets delivered, in order.
    pub up: Vec<u64>,
    /// Sequence numbers of the slave → master packets delivered, in order.
    pub down: Vec<u64>,
    /// Motion-capture frames handed to the estimator, in order.
    pub frames: Vec<TapeFrame>,
    /// The sonar ranges \[m\], if a reading came this step.
    pub ranges: Option<[f64; 3]>,
}

/// The recorded inputs of a run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Tape {
    /// The lockstep period \[s\] (step `k` is at `k · dt`).
    pub dt: f64,
    /// Each step's inputs, from step 0.
    pub steps: Vec<StepInputs>,
    /// What the summary reports of each channel model that no delivery
    /// shows, master → slave and slave → master.
    pub links: [LinkSummary; 2],
}

/// What a run's summary reports of a channel model beyond its deliveries.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LinkSummary {
    /// Packets the loss model dropped.
    pub lost: u64,
    /// Mean separation of the fresh arrivals \[s\] (exact arrival times,
    /// finer than a step), if there were two.
    pub fresh_separation: Option<f64>,
}

impl LinkSummary {
    /// The summary of `channel`'s statistics.
    pub fn of<P: Copy>(channel: &Channel<P>) -> Self {
        let s = channel.stats();
        Self {
            lost: s.lost,
            fresh_separation: s.fresh_separation.mean(),
        }
    }
}

/// Why recorded inputs cannot be played.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TapeError {
    /// The tape has no inputs for step `step` (it is shorter than the run).
    Ended {
        /// The step.
        step: u64,
    },
    /// Step `step` has no recorded value of `what` where the run needs one.
    Missing {
        /// The step.
        step: u64,
        /// `human` or `wind`.
        what: &'static str,
    },
    /// Step `step` delivers packet `seq`, which the run never sent.
    NeverSent {
        /// The step.
        step: u64,
        /// The packet.
        seq: u64,
    },
    /// The run ended at step `steps` but the tape goes on.
    Longer {
        /// Steps the run took.
        steps: u64,
    },
}

impl fmt::Display for TapeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Ended { step } => write!(f, "the recorded inputs end before step {step}"),
            Self::Missing { step, what } => {
                write!(f, "step {step} of the recorded inputs has no `{what}`")
            }
            Self::NeverSent { step, seq } => {
                write!(
                    f,
                    "recorded step {step} delivers packet {seq}, which the run never sent"
                )
            }
            Self::Longer { steps } => {
                write!(
                    f,
                    "the run ended after {steps} steps, the recorded inputs go on"
                )
            }
        }
    }
}

impl std::error::Error for TapeError {}

/// A three-number input of a step.
#[derive(Clone, Copy)]
enum Slot {
    Human,
    Wind,
    Ranges,
}

impl Slot {
    fn name(self) -> &'static str {
        match self {
            Self::Human => "human",
            Self::Wind => "wind",
            Self::Ranges => "ranges",
        }
    }

    fn get(self, s: &StepInputs) -> Option<[f64; 3]> {
        match self {
            Self::Human => s.human,
            Self::Wind => s.wind,
            Self::Ranges => s.ranges,
        }
    }

    fn of(self, s: &mut StepInputs) -> &mut Option<[f64; 3]> {
        match self {
            Self::Human => &mut s.human,
            Self::Wind => &mut s.wind,
            Self::Ranges => &mut s.ranges,
        }
    }
}

enum Mode<'a> {
    Live,
    Record(Tape),
    Play(&'a Tape),
}

/// Where a run's exogenous inputs come from: the live models (recorded or
/// not) or a [`Tape`]. The scenario calls [`step`](Self::step) at each
/// lockstep step, then asks the deck for each input, giving the live
/// model as a closure that only a live deck calls.
pub struct Deck<'a> {
    mode: Mode<'a>,
    step: u64,
    up: usize,
    down: usize,
    frames: usize,
}

impl<'a> Deck<'a> {
    fn new(mode: Mode<'a>) -> Self {
        Self {
            mode,
            step: 0,
            up: 0,
            down: 0,
            frames: 0,
        }
    }

    /// The live models, nothing recorded.
    pub fn live() -> Self {
        Self::new(Mode::Live)
    }

    /// The live models, each input recorded on a tape of period `dt`.
    pub fn record(dt: f64) -> Self {
        Self::new(Mode::Record(Tape {
            dt,
            ..Tape::default()
        }))
    }

    /// The inputs of `tape` in the models' place.
    pub fn play(tape: &'a Tape) -> Self {
        Self::new(Mode::Play(tape))
    }

    /// True when the inputs come from a tape.
    pub fn playing(&self) -> bool {
        matches!(self.mode, Mode::Play(_))
    }

    /// Start step `step` (0, 1, 2, ...).
    pub fn step(&mut self, step: u64) -> Result<(), TapeError> {
        self.step = step;
        (self.up, self.down, self.frames) = (0, 0, 0);
        match &mut self.mode {
            Mode::Live => Ok(()),
            Mode::Record(t) => {
                t.steps.push(StepInputs::default());
                Ok(())
            }
            Mode::Play(t) if (step as usize) < t.steps.len() => Ok(()),
            Mode::Play(_) => Err(TapeError::Ended { step }),
        }
    }

    fn now(&self) -> Option<&StepInputs> {
        match &self.mode {
            Mode::Play(t) => t.steps.get(self.step as usize),
            _ => None,
        }
    }

    fn recording(&mut self) -> Option<&mut StepInputs> {
        match &mut self.mode {
            Mode::Record(t) => t.steps.last_mut(),
            _ => None,
        }
    }

    /// `slot` this step: `live()`'s (recorded), or the tape's.
    fn slot(&mut self, slot: Slot, live: impl FnOnce() -> Option<[f64; 3]>) -> Option<[f64; 3]> {
        if self.playing() {
            return self.now().and_then(|s| slot.get(s));
        }
        let v = live();
        if let Some(s) = self.recording() {
            *slot.of(s) = v;
        }
        v
    }

    /// A force this step, which a played tape must hold.
    fn force(
        &mut self,
        slot: Slot,
        live: impl FnOnce() -> [f64; 3],
    ) -> Result<[f64; 3], TapeError> {
        let step = self.step;
        self.slot(slot, || Some(live())).ok_or(TapeError::Missing {
            step,
            what: slot.name(),
        })
    }

    /// The operator's force this step: `live()`, or the tape's.
    pub fn human(
        &mut self,
        live: impl FnOnce() -> Vector3<f64>,
    ) -> Result<Vector3<f64>, TapeError> {
        self.force(Slot::Human, || live().into()).map(Vector3::from)
    }

    /// A planar operator's force this step: `live()`, or the tape's.
    pub fn human2(
        &mut self,
        live: impl FnOnce() -> Vector2<f64>,
    ) -> Result<Vector2<f64>, TapeError> {
        self.force(Slot::Human, || {
            let v = live();
            [v.x, v.y, 0.0]
        })
        .map(|a| Vector2::new(a[0], a[1]))
    }

    /// The wind force this step: `live()`, or the tape's.
    pub fn wind(&mut self, live: impl FnOnce() -> Vector3<f64>) -> Result<Vector3<f64>, TapeError> {
        self.force(Slot::Wind, || live().into()).map(Vector3::from)
    }

    /// The sonar ranges this step, if a reading came: `live()`'s, or the
    /// tape's.
    pub fn ranges(&mut self, live: impl FnOnce() -> Option<[f64; 3]>) -> Option<[f64; 3]> {
        self.slot(Slot::Ranges, live)
    }

    /// The next motion-capture frame for the estimator this step:
    /// `live()`, or the tape's next one.
    pub fn frame(&mut self, live: impl FnOnce() -> Option<TapeFrame>) -> Option<TapeFrame> {
        if self.playing() {
            let f = self.now().and_then(|s| s.frames.get(self.frames)).copied();
            self.frames += 1;
            return f;
        }
        let f = live();
        if let (Some(f), Some(s)) = (f, self.recording()) {
            s.frames.push(f);
        }
        f
    }

    /// The next sequence number delivered `way` this step: `live()`'s
    /// (the channel's), or the tape's next one.
    fn delivered(&mut self, way: Direction, live: impl FnOnce() -> Option<u64>) -> Option<u64> {
        if self.playing() {
            let i = match way {
                Direction::Up => &mut self.up,
                Direction::Down => &mut self.down,
            };
            let at = *i;
            *i += 1;
            return self.now().and_then(|s| match way {
                Direction::Up => s.up.get(at).copied(),
                Direction::Down => s.down.get(at).copied(),
            });
        }
        let seq = live();
        if let (Some(seq), Some(s)) = (seq, self.recording()) {
            match way {
                Direction::Up => s.up.push(seq),
                Direction::Down => s.down.push(seq),
            }
        }
        seq
    }

    /// What the summary reports of the channel models, master → slave and
    /// slave → master: `live` (the channels' statistics, recorded), or the
    /// tape's.
    pub fn links(&mut self, live: [LinkSummary; 2]) -> [LinkSummary; 2] {
        match &mut self.mode {
            Mode::Live => live,
            Mode::Record(t) => {
                t.links = live;
                live
            }
            Mode::Play(t) => t.links,
        }
    }

    /// The end of a run of `steps` steps: the recorded tape (recording), or
    /// an error if the tape played is longer than the run.
    pub fn finish(self, steps: u64) -> Result<Option<Tape>, TapeError> {
        match self.mode {
            Mode::Live => Ok(None),
            Mode::Record(t) => Ok(Some(t)),
            Mode::Play(t) if t.steps.len() as u64 > steps => Err(TapeError::Longer { steps }),
            Mode::Play(_) => Ok(None),
        }
    }
}

/// A packet with a sequence number (the tape names deliveries by it).
pub trait Numbered: Copy {
    /// The packet's number.
    fn seq(&self) -> u64;
}

/// A [`Channel`] whose deliveries come from the deck: live, the channel
/// model's; played, the tape's, looked up among the packets sent.
pub struct TapedChannel<P> {
    channel: Channel<P>,
    way: Direction,
    sent: BTreeMap<u64, P>,
}

impl<P: Numbered> TapedChannel<P> {
    /// `channel`, carrying packets `way`.
    pub fn new(channel: Channel<P>, way: Direction) -> Self {
        Self {
            channel,
            way,
            sent: BTreeMap::new(),
        }
    }

    /// The channel model.
    pub fn channel(&self) -> &Channel<P> {
        &self.channel
    }

    /// Offer `packet` at `t`.
    pub fn send(&mut self, deck: &Deck<'_>, t: f64, packet: P) {
        if deck.playing() {
            self.sent.insert(packet.seq(), packet);
        } else {
            self.channel.send(t, packet);
        }
    }

    /// The next packet delivered by `t`, if any.
    pub fn deliver(&mut self, deck: &mut Deck<'_>, t: f64) -> Result<Option<P>, TapeError> {
        if !deck.playing() {
            let mut got = None;
            deck.delivered(self.way, || {
                got = self.channel.deliver(t);
                got.map(|p| p.seq())
            });
            return Ok(got);
        }
        match deck.delivered(self.way, || None) {
            None => Ok(None),
            Some(seq) => self
                .sent
                .get(&seq)
                .copied()
                .map(Some)
                .ok_or(TapeError::NeverSent {
                    step: deck.step,
                    seq,
                }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::channel::ChannelParams;
    use crate::rng::Rng;

    #[derive(Debug, Clone, Copy, PartialEq)]
    struct P(u64);
    impl Numbered for P {
        fn seq(&self) -> u64 {
            self.0
        }
    }

    /// A recorded run of a lossy channel, an operator and a sensor plays
    /// back the same inputs without calling the models; a short or a long
    /// tape is refused.
    #[test]
    fn a_recorded_run_plays_back_the_same_inputs() {
        let params = ChannelParams::default();
        let run = |deck: &mut Deck<'_>| -> Result<Vec<(u64, f64, bool)>, TapeError> {
            let mut ch = TapedChannel::new(
                Channel::new(params.clone(), Rng::new(5)).unwrap(),
                Direction::Up,
            );
            let mut rng = Rng::new(9);
            let mut seen = Vec::new();
            for k in 0..400u64 {
                deck.step(k)?;
                let t = k as f64 * 1e-3;
                let h = deck.human(|| Vector3::new(rng.uniform(), 0.0, 0.0))?;
                let f = deck.frame(|| {
                    (k % 10 == 0).then_some(TapeFrame {
                        t_capture: t,
                        position: [t, 0.0, 0.0],
                        attitude: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                    })
                });
                if k % 5 == 0 {
                    ch.send(deck, t, P(k / 5 + 1));
                }
                while let Some(p) = ch.deliver(deck, t)? {
                    seen.push((p.0, h.x, f.is_some()));
                }
            }
            Ok(seen)
        };
        let mut rec = Deck::record(1e-3);
        let live = run(&mut rec).unwrap();
        let tape = rec.finish(400).unwrap().unwrap();
        assert!(!live.is_empty());
        let mut play = Deck::play(&tape);
        assert_eq!(run(&mut play).unwrap(), live);
        assert_eq!(play.finish(400), Ok(None));
        let mut short = tape.clone();
        short.steps.truncate(100);
        assert_eq!(
            run(&mut Deck::play(&short)),
            Err(TapeError::Ended { step: 100 })
        );
        assert_eq!(
            Deck::play(&tape).finish(399),
            Err(TapeError::Longer { steps: 399 })
        );
    }
}
