//! The simulated device's amplifier: it applies the newest force command
//! and lets go of it (zero force) when no newer one comes within its hold,
//! as a real amplifier's watchdog does when the servo stops. It says since
//! when and where it has pushed nothing (`haptic/state`
//! `zero_force_since_ns`, `zero_force_position`), so the master books that
//! stretch as zero force and PSPM's `D_min` counts only the work the
//! device really did (errata item 8): a force the books believe applied
//! but the device did not apply is energy the books invent.

use nalgebra::Vector3;

/// Servo periods a force command is held without a newer one. The
/// master's next command is due one period after the last; half a period
/// more covers its scheduling jitter (p99.9 lateness 0.3 ms at 1 kHz on a
/// loaded 2-core host, `deadlines.md`), and a real Phantom amplifier
/// zeroes a stale force within a few servo periods. A longer hold would
/// be booked exactly too (the master's books assume a held force), but
/// it pushes on the hand of an operator whose servo has hung.
pub const HOLD_PERIODS: f64 = 2.5;

/// The amplifier of a device stepped every `period` seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Amplifier {
    hold: f64,
    force: Vector3<f64>,
    seq: u64,
    taken_at: f64,
    zero_since: Option<(f64, Vector3<f64>)>,
    stale_steps: u64,
    silent: bool,
}

impl Amplifier {
    /// An amplifier holding each command [`HOLD_PERIODS`] × `period`.
    pub fn new(period: f64) -> Self {
        Self {
            hold: HOLD_PERIODS * period,
            force: Vector3::zeros(),
            seq: 0,
            taken_at: f64::NEG_INFINITY,
            zero_since: None,
            stale_steps: 0,
            silent: false,
        }
    }

    /// Fault injection (`[faults] silent_amplifier`): the same amplifier,
    /// but it says nothing of what it applied (as a real amplifier's
    /// watchdog does not): [`reported_zero`](Self::reported_zero) is
    /// always "pushing" and [`reported_work`](Self::reported_work) `None`.
    pub fn with_silent(mut self, silent: bool) -> Self {
        self.silent = silent;
        self
    }

    /// The command `seq` taken at `t` (seconds): its force if the device
    /// accepted it, `None` if it refused it (then it pushes nothing).
    pub fn take(&mut self, t: f64, seq: u64, force: Option<Vector3<f64>>) {
        self.seq = seq;
        self.force = force.unwrap_or_else(Vector3::zeros);
        self.taken_at = t;
    }

    /// The force over the device step that starts at `t` with the tip at
    /// `q` (its encoder position): the command while it is within its
    /// hold, else zero. The first step of a stretch without force records
    /// when and where it began.
    pub fn force_at(&mut self, t: f64, q: &Vector3<f64>) -> Vector3<f64> {
        let f = if t - self.taken_at <= self.hold {
            self.force
        } else {
            self.stale_steps += 1;
            Vector3::zeros()
        };
        if f == Vector3::zeros() {
            self.zero_since.get_or_insert((t, *q));
        } else {
            self.zero_since = None;
        }
        f
    }

    /// Since when (seconds) and from where the device has pushed nothing
    /// (`None` while it applies a force).
    pub fn zero_since(&self) -> Option<(f64, Vector3<f64>)> {
        self.zero_since
    }

    /// What `haptic/state` says of it: `(zero_force_since_ns,
    /// zero_force_position)`, `(0, 0)` while it pushes (or if it is
    /// [silent](Self::with_silent)); the time is at least 1 ns otherwise.
    pub fn reported_zero(&self) -> (u64, [f64; 3]) {
        match self.zero_since {
            Some((since, at)) if !self.silent => (
                teleop_roles::Nanos::from_secs(since).0.max(1),
                [at.x, at.y, at.z],
            ),
            _ => (0, [0.0; 3]),
        }
    }

    /// The device's booked actuator work `work` as its state reports it:
    /// `None` from a silent amplifier (it says nothing of what it applied).
    pub fn reported_work(&self, work: f64) -> Option<f64> {
        (!self.silent).then_some(work)
    }

    /// The sequence number of the newest command taken.
    pub fn seq(&self) -> u64 {
        self.seq
    }

    /// Device steps with no command within its hold (zero force).
    pub fn stale_steps(&self) -> u64 {
        self.stale_steps
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: f64 = 1e-3;

    fn q(x: f64) -> Vector3<f64> {
        Vector3::new(x, 0.0, 0.0)
    }

    #[test]
    fn holds_a_command_two_and_a_half_periods_then_lets_go_where_the_tip_is() {
        let mut a = Amplifier::new(T);
        assert_eq!(a.force_at(0.0, &q(0.0)), Vector3::zeros());
        assert_eq!(a.zero_since(), Some((0.0, q(0.0))), "nothing yet");
        let f = Vector3::new(1.0, -2.0, 0.5);
        a.take(1.0, 7, Some(f));
        for k in 0..=2 {
            assert_eq!(a.force_at(1.0 + k as f64 * T, &q(0.01)), f, "step {k}");
        }
        assert_eq!(a.zero_since(), None);
        assert_eq!(a.force_at(1.0 + 3.0 * T, &q(0.02)), Vector3::zeros());
        assert_eq!(a.force_at(1.0 + 4.0 * T, &q(0.03)), Vector3::zeros());
        assert_eq!(
            a.zero_since(),
            Some((1.0 + 3.0 * T, q(0.02))),
            "the first zero step"
        );
        // The step before any command counts too.
        assert_eq!(a.stale_steps(), 3);
        // A newer command: applied, the stretch without force is over.
        a.take(1.0 + 5.0 * T, 8, Some(f));
        assert_eq!(a.force_at(1.0 + 5.0 * T, &q(0.03)), f);
        assert_eq!(a.zero_since(), None);
        assert_eq!(a.seq(), 8);
    }

    #[test]
    fn a_refused_or_zero_command_pushes_nothing_from_where_it_was_taken() {
        let mut a = Amplifier::new(T);
        a.take(1.0, 3, Some(q(1.0)));
        assert_eq!(a.force_at(1.0, &q(0.0)), q(1.0));
        a.take(1.0 + T, 4, None);
        assert_eq!(a.force_at(1.0 + T, &q(0.01)), Vector3::zeros());
        a.take(1.0 + 2.0 * T, 5, Some(Vector3::zeros()));
        assert_eq!(a.force_at(1.0 + 2.0 * T, &q(0.02)), Vector3::zeros());
        assert_eq!(a.zero_since(), Some((1.0 + T, q(0.01))), "one stretch");
        assert_eq!(a.stale_steps(), 0);
    }
}
